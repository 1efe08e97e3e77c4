//! Subcommands. Each lives in its own file and only does argument handling and printing.

mod board;
#[cfg(feature = "servo")]
mod board_sim;
#[cfg(feature = "servo")]
mod calibrate;
#[cfg(feature = "servo")]
mod calibrate_markers;
mod cameras;
#[cfg(feature = "servo")]
mod devices;
mod eval;
#[cfg(feature = "servo")]
mod hardware;
mod levels;
mod lwpr;
mod play;
mod race;
mod recording;
mod replay;
mod sim;
mod sysid;
mod train;
mod vision;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "labyrinth",
    version,
    about = "Plays the BRIO labyrinth by vision, estimation and learning control",
    after_help = "With no command, `labyrinth` opens the game window. Headless (no display \
                  needed): train, eval, race, sim bench, sysid, vision, lwpr, levels. Read \
                  README.md and docs/cli.md in the source tree for more."
)]
pub struct Cli {
    /// Folder with the level files (default: $LABYRINTH_LEVELS, ./levels, or the built-in one).
    #[arg(long, global = true, value_name = "DIR")]
    pub levels_dir: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Open the game window: play, or watch the learners (the default command).
    #[command(after_help = see_docs("play"))]
    Play(play::PlayArgs),
    /// List the levels, or check level files.
    #[command(after_help = see_docs("levels"))]
    Levels(levels::LevelsArgs),
    /// Locally weighted projection regression on your own data.
    #[command(after_help = see_docs("lwpr"))]
    Lwpr(lwpr::LwprArgs),
    /// The simulated board, headless (`sim bench`: its speed).
    #[command(after_help = see_docs("sim"))]
    Sim(sim::SimArgs),
    /// Identify the estimator's ball + servo model (from the simulated board or a recording).
    #[command(after_help = see_docs("sysid"))]
    Sysid(sysid::SysidArgs),
    /// Synthetic camera frames and the vision pipeline.
    #[command(after_help = see_docs("vision"))]
    Vision(vision::VisionArgs),
    /// Runs along the level's path on the simulated board with a controller, a line per run.
    #[command(after_help = see_docs("train"))]
    Train(train::TrainArgs),
    /// The paper's evaluation on the simulated board (scenario × controller, RMSOE).
    #[command(after_help = see_docs("eval"))]
    Eval(eval::EvalArgs),
    /// Start to goal against the clock: the top speed rises after finished runs, falls after
    /// falls, the learner training all along.
    #[command(after_help = see_docs("race"))]
    Race(race::RaceArgs),
    /// Replay recordings in the window (the others as ghosts), or print their runs (`--summary`).
    #[command(after_help = see_docs("replay"))]
    Replay(replay::ReplayArgs),
    /// List the webcams and the modes they offer.
    #[command(after_help = see_docs("cameras"))]
    Cameras,
    /// The whole loop on a real board: webcam, vision, control, learning, servos.
    #[cfg(feature = "servo")]
    #[command(after_help = see_docs("hardware"))]
    Hardware(hardware::HardwareArgs),
    /// Calibrate the real board's servos and check its markers (window, or --check); or the
    /// camera from checkerboard pictures (`calibrate camera`).
    #[cfg(feature = "servo")]
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    #[command(after_help = see_docs("calibrate"))]
    Calibrate(calibrate::CalibrateArgs),
    /// The simulated board behind the real interfaces: servos on a pseudo-terminal, a camera
    /// over HTTP, in real time (a dry rehearsal for `hardware`).
    #[cfg(feature = "servo")]
    #[command(after_help = see_docs("board-sim"))]
    BoardSim(board_sim::BoardSimArgs),
}

/// The line under each command's help that points to its page.
fn see_docs(anchor: &str) -> String {
    format!("Every flag, with examples: docs/cli.md#{anchor} (in the source tree).")
}

/// Stops a command that opens a window where no display answers, with one line that says so and
/// names what runs without one (winit would panic in Bevy's depths instead). `instead`: the
/// command's own way without a window, if it has one.
#[cfg(feature = "render")]
pub fn require_display(what: &str, instead: Option<&str>) -> anyhow::Result<()> {
    labyrinth::game::display::check_display().map_err(|e| {
        let instead = instead.map_or_else(
            || {
                "the headless commands need none (`labyrinth train`, `eval`, `race`, \
                 `sim bench`, …: see `labyrinth --help`)"
                    .to_string()
            },
            |flag| format!("`{flag}` needs none"),
        );
        anyhow::anyhow!(
            "{what} needs a display, and there is none here ({e}); {instead}, or run it under \
             `xvfb-run -a`"
        )
    })
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    // Every command finds its levels by name in this folder, not only `levels`.
    if let Some(dir) = &cli.levels_dir {
        labyrinth::level::choose_levels_dir(dir.clone());
    }
    let dir = cli
        .levels_dir
        .unwrap_or_else(labyrinth::level::default_levels_dir);
    match cli.command {
        Some(Command::Levels(args)) => levels::run(args, &dir),
        Some(Command::Lwpr(args)) => lwpr::run(args),
        Some(Command::Sim(args)) => sim::run(args),
        Some(Command::Sysid(args)) => sysid::run(args),
        Some(Command::Vision(args)) => vision::run(args),
        Some(Command::Train(args)) => train::run(args),
        Some(Command::Eval(args)) => eval::run(args),
        Some(Command::Race(args)) => race::run(args),
        Some(Command::Replay(args)) => replay::run(args),
        Some(Command::Cameras) => cameras::run(),
        #[cfg(feature = "servo")]
        Some(Command::Hardware(args)) => hardware::run(args),
        #[cfg(feature = "servo")]
        Some(Command::Calibrate(args)) => calibrate::run(args),
        #[cfg(feature = "servo")]
        Some(Command::BoardSim(args)) => board_sim::run(args),
        Some(Command::Play(args)) => play::run(args),
        None => play::run(play::PlayArgs::default()),
    }
}
