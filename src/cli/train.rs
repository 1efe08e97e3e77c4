//! `labyrinth train`: runs along the level's path on the simulated board, a line per run.

use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use labyrinth::StepTicks;
use labyrinth::app::PlayConfig;
pub use labyrinth::control::ControllerKind as Controller;
use labyrinth::control::{Policy, Signs};
use labyrinth::runs::{Directions, RUN_COLUMNS, RunLog, RunRules, RunSetup, SensingMode, runs_app};

use super::board::{BoardArgs, ModelArgs};
use super::recording;
use labyrinth::level::{Level, find_level};

/// Whether the controllers follow the estimator's sign map.
#[derive(Args, Debug, Clone, Copy)]
pub struct SignMapArg {
    /// Every controller (the learner and the PID or LQR beside it, or either alone) pushes each
    /// axis the way the estimator's sign map found the command acting where the ball is, a
    /// learner learning each command as it acted (default: the paper's, sign-blind).
    #[arg(long)]
    pub follow_sign_map: bool,
}

impl SignMapArg {
    pub fn signs(self) -> Signs {
        if self.follow_sign_map {
            Signs::SignMap
        } else {
            Signs::Paper
        }
    }

    /// Who plays: `controller`, with `learner` (fresh when `None`) if it learns, all
    /// following the map as the flag says.
    pub fn policy(
        self,
        controller: Controller,
        learner: Option<labyrinth::control::Learner>,
    ) -> anyhow::Result<Policy> {
        Ok(controller.policy(self.signs(), learner)?)
    }
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    #[arg(long, default_value = "flat-sine")]
    level: String,
    #[arg(long, value_enum, default_value_t = Controller::Pid)]
    controller: Controller,
    #[command(flatten)]
    sign_map: SignMapArg,
    #[arg(long, default_value_t = 10)]
    runs: usize,
    /// Seed of the board (its drawn imperfections) and of the sensor's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    board: BoardArgs,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    learner: recording::LearnerArgs,
    /// Which way runs go (default: forward only on a maze with holes, as a person plays it;
    /// alternating on a flat board, as the paper's protocol).
    #[arg(long, value_enum)]
    directions: Option<Directions>,
    /// Record every tick of the session.
    #[arg(long, value_name = "FILE")]
    record: Option<std::path::PathBuf>,
    /// Replace an existing recording.
    #[arg(long)]
    force: bool,
}

/// A headless session on the simulated board of `seed` with `controller`: the board, its
/// sensing, the estimator (identified first unless a model file is given; the line saying which
/// goes to stderr, stdout being the runs' lines) and the learner the flags ask for. `train` and
/// `race` add their rules.
pub fn session_setup(
    level: &Level,
    controller: Controller,
    sign_map: SignMapArg,
    seed: u64,
    board: &BoardArgs,
    model: &ModelArgs,
    learner: &recording::LearnerArgs,
) -> anyhow::Result<RunSetup> {
    // The loop's settings are the built-in protocol's, as `eval` plays by.
    let protocol = labyrinth::eval::protocol::LoadedProtocol::built_in().protocol;
    let learner = learner.learner(
        controller.mapping(),
        level,
        protocol.learner,
        sign_map.signs(),
    )?;
    let policy = sign_map.policy(controller, learner)?;
    let (model, line) = model.estimator(board, level, seed, SensingMode::Sim)?;
    eprintln!("{line}");
    Ok(RunSetup {
        sim: board.sim(seed, level),
        sensing: board.sensing(seed),
        model,
        play: PlayConfig {
            planner: protocol.planner,
            gains: protocol.pid,
            traditional: protocol.traditional(controller),
            policy,
            exploration: protocol.exploration,
            rules: protocol.rules,
            teacher: None,
            hole: protocol.hole_handover,
        },
        ..RunSetup::default()
    })
}

pub fn run(args: TrainArgs) -> anyhow::Result<ExitCode> {
    let level = find_level(&args.level)?;
    let base = session_setup(
        &level,
        args.controller,
        args.sign_map,
        args.seed,
        &args.board,
        &args.model,
        &args.learner,
    )?;
    let mut setup = base;
    setup.play.rules = RunRules {
        directions: args.directions,
        ..RunRules::default()
    };
    let mut app = runs_app(&level, setup).context("building the simulated board")?;
    if let Some(path) = &args.record {
        let controller = args.controller.name();
        recording::record_session(
            &mut app, path, &level, "-", controller, args.force, args.runs,
        )?;
    }
    println!("{RUN_COLUMNS}");
    let mut printed = 0;
    let mut ticks = 0u64;
    while printed < args.runs {
        app.step_ticks(50);
        ticks += 50;
        let log = app.world().resource::<RunLog>();
        for r in log.runs.iter().skip(printed).take(args.runs - printed) {
            printed += 1;
            println!("{}", r.line(printed));
        }
        if ticks > 50 * 3600 * 24 {
            anyhow::bail!("no run ended in a simulated day");
        }
    }
    recording::end_session(&mut app, args.learner.save_model.as_deref())?;
    Ok(ExitCode::SUCCESS)
}
