//! `labyrinth train`: runs along the level's path on the simulated board, a line per run.

use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, ValueEnum};
use labyrinth::StepTicks;
use labyrinth::control::Mapping;
use labyrinth::runs::{Directions, Outcome, RunLog, RunRules, RunSetup, SensingMode, runs_app};

use super::board::{BoardArgs, ModelArgs};
use super::recording;
use labyrinth::level::{Level, find_level};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Controller {
    /// The paper's dual PID.
    Pid,
    /// LWPR per axis from (v, v⁺) to u, learning online, the PID where it is not confident.
    Lwpr2,
    /// LWPR per axis from (v, p_outer, p_inner, v⁺) to u, likewise.
    Lwpr4,
    /// A discrete LQR per axis on the identified model (the model-based baseline).
    Lqr,
}

impl std::fmt::Display for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Controller::Pid => "PID",
            Controller::Lwpr2 => "LWPR-2",
            Controller::Lwpr4 => "LWPR-4",
            Controller::Lqr => "LQR",
        })
    }
}

impl Controller {
    /// The LQR's weights when it is the one chosen.
    pub fn lqr(self) -> Option<labyrinth::control::LqrWeights> {
        (self == Controller::Lqr).then(labyrinth::control::LqrWeights::default)
    }

    /// The learner's mapping; `None` for the PID or the LQR alone.
    pub fn mapping(self) -> Option<Mapping> {
        match self {
            Controller::Pid | Controller::Lqr => None,
            Controller::Lwpr2 => Some(Mapping::Lwpr2),
            Controller::Lwpr4 => Some(Mapping::Lwpr4),
        }
    }
}

/// Whether the traditional controller follows the estimator's sign map.
#[derive(Args, Debug, Clone, Copy)]
pub struct SignMapArg {
    /// The PID or LQR pushes each axis the way the estimator's sign map found the command
    /// acting where the ball is, as beside LWPR-4 (default: the paper's, sign-blind). Not with
    /// a learner: LWPR-4 follows the map already, LWPR-2 is the paper's and does not.
    #[arg(long)]
    pub follow_sign_map: bool,
}

impl SignMapArg {
    /// The flag for `controller`, refused with a learner.
    pub fn for_controller(self, controller: Controller) -> anyhow::Result<bool> {
        if self.follow_sign_map && controller.mapping().is_some() {
            anyhow::bail!(
                "--follow-sign-map is for --controller pid or lqr: {controller} decides its own \
                 sign (LWPR-4 follows the map, LWPR-2 does not)"
            );
        }
        Ok(self.follow_sign_map)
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
    let follow_sign_map = sign_map.for_controller(controller)?;
    let learner = learner.learner(controller.mapping(), level)?;
    let (model, line) = model.estimator(board, level, seed, SensingMode::Sim)?;
    eprintln!("{line}");
    Ok(RunSetup {
        sim: board.sim(seed, level),
        sensing: board.sensing(seed),
        model,
        learner,
        lqr: controller.lqr(),
        follow_sign_map,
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
    let setup = RunSetup {
        rules: RunRules {
            directions: args.directions,
            ..RunRules::default()
        },
        ..base
    };
    let mut app = runs_app(&level, setup).context("building the simulated board")?;
    if let Some(path) = &args.record {
        let controller = format!("{:?}", args.controller).to_lowercase();
        recording::record_session(
            &mut app,
            path,
            &level,
            "-",
            &controller,
            args.force,
            args.runs,
        )?;
    }
    println!("run,direction,rmsoe_mm,finished,duration_s,learner_share");
    let mut printed = 0;
    let mut ticks = 0u64;
    while printed < args.runs {
        app.step_ticks(50);
        ticks += 50;
        let log = app.world().resource::<RunLog>();
        for r in log.runs.iter().skip(printed).take(args.runs - printed) {
            printed += 1;
            println!(
                "{printed},{:?},{:.3},{},{:.2},{:.3}",
                r.direction,
                r.score.rmsoe_mm,
                r.score.outcome == Outcome::Finished,
                r.score.duration_s,
                r.learner_share
            );
        }
        if ticks > 50 * 3600 * 24 {
            anyhow::bail!("no run ended in a simulated day");
        }
    }
    recording::end_session(&mut app, args.learner.save_model.as_deref())?;
    Ok(ExitCode::SUCCESS)
}
