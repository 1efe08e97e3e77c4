//! `labyrinth race`: runs from start to goal on the simulated board, the learner training run
//! after run, the planner's top speed rising after finished runs and falling after failed ones;
//! a line per run and the best time.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use labyrinth::StepTicks;
use labyrinth::level::find_level;
use labyrinth::planning::{Planner, PlannerConfig, Race, TopSpeed};
use labyrinth::runs::{Directions, Outcome, RunLog, RunRules, runs_app};

use super::board::{BoardArgs, ModelArgs};
use super::recording;
use super::train::{Controller, SignMapArg, session_setup};

#[derive(Args, Debug)]
pub struct RaceArgs {
    #[arg(long, default_value = "brio-easy")]
    level: String,
    #[arg(long, value_enum, default_value_t = Controller::Lwpr4)]
    controller: Controller,
    #[command(flatten)]
    sign_map: SignMapArg,
    #[arg(long, default_value_t = 100)]
    runs: usize,
    /// Seed of the board (its drawn imperfections) and of the sensor's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The first run's top speed, m/s (default: the planner's usual speed).
    #[arg(long, value_name = "M/S")]
    speed: Option<f64>,
    #[command(flatten)]
    board: BoardArgs,
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    learner: recording::LearnerArgs,
    /// Record every tick of the session.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Replace an existing recording.
    #[arg(long)]
    force: bool,
    /// Write the figures here: the time of every run (race_times.png) and the best run over
    /// the board (best_run.png; the last run when none finished).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

pub fn run(args: RaceArgs) -> anyhow::Result<ExitCode> {
    if args.runs == 0 {
        anyhow::bail!("--runs must be at least 1");
    }
    let planner = PlannerConfig::default();
    let first = args.speed.unwrap_or(planner.speed);
    if !(first.is_finite() && (0.02..=0.5).contains(&first)) {
        anyhow::bail!("--speed must be between 0.02 and 0.5 m/s, got {first}");
    }
    let mut race = Race::new(TopSpeed::starting_at(first));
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
    setup.play.planner = PlannerConfig {
        speed: race.top.speed,
        ..planner
    };
    // A race goes from start to goal, whatever the board.
    setup.play.rules = RunRules {
        directions: Some(Directions::Forward),
        ..RunRules::default()
    };
    let mut app = runs_app(&level, setup).context("building the simulated board")?;
    if let Some(path) = &args.record {
        recording::record_session(
            &mut app,
            path,
            &level,
            "race",
            args.controller.name(),
            args.force,
            args.runs,
        )?;
    }
    println!("run,seconds,finished,top_speed_mps,rmsoe_mm");
    let period_s = labyrinth::LoopConfig::default().period_s();
    let mut ticks = 0u64;
    while race.runs < args.runs {
        app.step_ticks(25);
        ticks += 25;
        let ended = app.world().resource::<RunLog>().runs.len().min(args.runs);
        for k in race.runs..ended {
            let r = &app.world().resource::<RunLog>().runs[k];
            let finished = r.score.outcome == Outcome::Finished;
            let (seconds, rmsoe) = (r.score.duration_s, r.score.rmsoe_mm);
            println!(
                "{},{seconds:.2},{finished},{:.3},{rmsoe:.3}",
                k + 1,
                race.top.speed
            );
            let end = r.score.outcome.into();
            let next = race.after_run(end, seconds, r.direction, &r.truth, period_s);
            app.world_mut()
                .resource_mut::<Planner>()
                .follower
                .config
                .speed = next;
        }
        if ticks > 50 * 3600 * 24 {
            anyhow::bail!("no run ended in a simulated day");
        }
    }
    println!("{}", race.summary());
    let best = race.best.as_ref().map(|b| (b.seconds, b.run));
    if let Some(dir) = &args.out {
        let runs = &app.world().resource::<RunLog>().runs;
        let route = app.world().resource::<Planner>().follower.path();
        figures(dir, &level, route, &runs[..runs.len().min(args.runs)], best)?;
    }
    recording::end_session(&mut app, args.learner.save_model.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

fn figures(
    dir: &std::path::Path,
    level: &labyrinth::level::Level,
    route: &[[f64; 2]],
    runs: &[labyrinth::runs::RunRecord],
    best: Option<(f64, usize)>,
) -> anyhow::Result<()> {
    use labyrinth::eval::race_plots::{race_times, run_over_board};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    race_times(
        &dir.join("race_times.png"),
        &format!("{}: time per run", level.name),
        runs,
    )?;
    let (k, title) = match best {
        Some((seconds, k)) => (k, format!("{}: best run {k}, {seconds:.2} s", level.name)),
        None => (
            runs.len(),
            format!("{}: run {} (none finished)", level.name, runs.len()),
        ),
    };
    run_over_board(
        &dir.join("best_run.png"),
        &title,
        level,
        route,
        &runs[k - 1],
    )?;
    // On stderr: the best time stays the last line of the output.
    eprintln!("wrote race_times.png and best_run.png to {}", dir.display());
    Ok(())
}
