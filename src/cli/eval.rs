//! `labyrinth eval`: the paper's protocol on the simulated board — a scenario, a controller, N
//! alternating runs — scored by RMSOE over the last 30 runs (171–200 for N = 200), with the
//! paper's two figures; `--table` runs every scenario × controller in parallel.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use labyrinth::control::exploration::LEARNER_EXPLORATION;
use labyrinth::control::{Policy, Signs, Teacher, TeacherKind};
use labyrinth::eval::plots;
use labyrinth::eval::{EvalOptions, Evaluation, Scenario, evaluate, parse_seeds, pooled};
use labyrinth::runs::SensingMode;

mod table;

use super::board::{BoardArgs, ModelArgs};
use super::recording;
use super::train::{Controller, SignMapArg};
use labyrinth::estimation::EstimatorModel;
use labyrinth::level::find_level;

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[arg(long, value_enum, required_unless_present = "table")]
    scenario: Option<Scenario>,
    #[arg(long, value_enum, required_unless_present = "table")]
    controller: Option<Controller>,
    #[command(flatten)]
    sign_map: SignMapArg,
    /// Run every scenario with every controller (in parallel) and print the paper's table.
    #[arg(long)]
    table: bool,
    #[arg(long, default_value_t = 200)]
    runs: usize,
    /// Seed of the board (its drawn imperfections) and of the sensor's noise (and the
    /// camera's, with `--sensing vision`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Several seeds, each its own board and noise: `1,2,3`, `1-5` or a mix. One scenario writes
    /// each seed's runs and figures to `DIR/seedS` and ends with the late runs pooled; the table
    /// pools them per cell, and `table.csv` has a row per seed.
    #[arg(long, value_name = "LIST", conflicts_with = "seed")]
    seeds: Option<String>,
    #[command(flatten)]
    board: BoardArgs,
    #[command(flatten)]
    model: ModelArgs,
    /// Ball positions from the simulator, or from rendered camera frames through the vision
    /// pipeline (slower).
    #[arg(long, value_enum, default_value_t = SensingMode::Sim)]
    sensing: SensingMode,
    /// Who plays the first `--teacher-runs` runs instead of the PID and the learner (default:
    /// the scenario's; in 2b the reversal-aware teacher, elsewhere none).
    #[arg(long, value_enum)]
    teacher: Option<TeacherArg>,
    /// Runs the teacher plays.
    #[arg(long, default_value_t = 40)]
    teacher_runs: usize,
    /// Random exploration added to the learner's commands, radians, held over the learner's
    /// horizon (default: the learners' one setting, none).
    #[arg(long)]
    explore: Option<f64>,
    /// Start from a learner saved by `--save-model` (not with `--table`).
    #[arg(long, value_name = "FILE")]
    load_model: Option<PathBuf>,
    /// Save the learner as it ended (with `--table`: a folder, one file per job).
    #[arg(long, value_name = "PATH")]
    save_model: Option<PathBuf>,
    /// Teach the learner from these recordings first (then the scenario's teacher stays off
    /// unless `--teacher` is given).
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pretrain: Vec<PathBuf>,
    /// Use recordings of another level or loop rate for pretraining.
    #[arg(long)]
    pretrain_force: bool,
    /// Record every tick of the session (not with `--table`).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Replace an existing recording.
    #[arg(long)]
    force: bool,
    /// Folder for runs.csv, learning_curve.png and trajectories.png (with `--table`: every
    /// job's runs and table.csv).
    #[arg(long)]
    out: PathBuf,
}

impl EvalArgs {
    /// `--seeds`, or the one `--seed`.
    fn seed_list(&self) -> anyhow::Result<Vec<u64>> {
        match &self.seeds {
            Some(list) => parse_seeds(list).map_err(|e| anyhow::anyhow!("--seeds: {e}")),
            None => Ok(vec![self.seed]),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TeacherArg {
    /// Nobody: the PID and the learner from the first run.
    None,
    /// The PID with the outer axis negated in the bottom half (knows scenario 2b's reversal).
    ReversalAware,
}

impl EvalArgs {
    /// The protocol for `scenario`: its own, with what the flags change, and the estimator
    /// `model` (identified on the scenario's board without its perturbation).
    fn options(
        &self,
        scenario: Scenario,
        controller: Controller,
        seed: u64,
        model: &EstimatorModel,
    ) -> anyhow::Result<EvalOptions> {
        if self.runs == 0 {
            bail!("--runs must be at least 1");
        }
        let mut options = EvalOptions::for_scenario(scenario, self.runs, seed);
        options.sensing = self.sensing;
        options.board = self.board.board;
        options.model = Some(model.clone());
        options.traditional = controller.traditional();
        // Recordings take the place of the scenario's teacher.
        if !self.pretrain.is_empty() {
            options.teacher = None;
        }
        if let Some(t) = self.teacher {
            options.teacher = match t {
                TeacherArg::None => None,
                TeacherArg::ReversalAware => Some(Teacher {
                    kind: TeacherKind::ReversalAware,
                    runs: self.teacher_runs,
                }),
            };
        }
        if let Some(teacher) = &mut options.teacher {
            teacher.runs = self.teacher_runs;
        }
        options.exploration = match self.explore {
            Some(e) if e.is_finite() && (0.0..=0.1).contains(&e) => e,
            Some(_) => bail!("--explore must be between 0 and 0.1 rad"),
            None => LEARNER_EXPLORATION,
        };
        Ok(options)
    }
}

fn write_runs(path: &Path, result: &Evaluation) -> anyhow::Result<()> {
    std::fs::write(path, result.runs_csv()).with_context(|| format!("writing {}", path.display()))
}

fn bar(total: usize) -> ProgressBar {
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed} (eta {eta})")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

/// The two figures of one evaluation.
fn figures(out: &Path, title: &str, result: &Evaluation, pid: Option<f64>) -> anyhow::Result<()> {
    plots::learning_curve(
        &out.join("learning_curve.png"),
        title,
        &result.runs,
        pid.map(|level| ("PID, last 30 runs", level)),
    )?;
    let n = result.runs.len();
    let early = 1..=n.min(4);
    let late = n.saturating_sub(3).max(1)..=n;
    plots::trajectories(
        &out.join("trajectories.png"),
        title,
        &result.level.path,
        [result.level.surface[0], result.level.surface[1]],
        &result.runs,
        early,
        late,
    )?;
    Ok(())
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if args.table {
        return table::table(&args);
    }
    let (scenario, controller) = (
        args.scenario.expect("clap requires it"),
        args.controller.expect("clap requires it"),
    );
    // Refused before a board is identified.
    args.sign_map.policy(controller, None)?;
    let seeds = args.seed_list()?;
    if let [seed] = seeds[..] {
        one_seed(&args, scenario, controller, seed, &args.out)?;
        return Ok(ExitCode::SUCCESS);
    }
    for (flag, given) in [
        ("--record", args.record.is_some()),
        ("--save-model", args.save_model.is_some()),
    ] {
        if given {
            bail!("{flag} is for one seed; give one with --seed");
        }
    }
    // Each seed its own board, identification and folder; the late runs pooled as in the table.
    let mut evaluations = Vec::new();
    for &seed in &seeds {
        let dir = args.out.join(format!("seed{seed}"));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        println!("seed {seed}:");
        evaluations.push(one_seed(&args, scenario, controller, seed, &dir)?);
    }
    let s = pooled(&evaluations.iter().collect::<Vec<_>>());
    let list: Vec<String> = seeds.iter().map(u64::to_string).collect();
    println!(
        "RMSOE runs {}-{} over seeds {}: {:.2} ({:.2}) mm, finished {}/{}",
        s.first,
        s.last,
        list.join(","),
        s.mean_mm,
        s.sd_mm,
        s.finished,
        s.of
    );
    Ok(ExitCode::SUCCESS)
}

/// One evaluation on the board of `seed`, its runs and figures written to `out`.
fn one_seed(
    args: &EvalArgs,
    scenario: Scenario,
    controller: Controller,
    seed: u64,
    out: &Path,
) -> anyhow::Result<Evaluation> {
    let level = find_level(scenario.level_name())?;
    let (model, line) = args
        .model
        .estimator(&args.board, &level, seed, args.sensing)?;
    println!("{line}");
    let options = args.options(scenario, controller, seed, &model)?;
    let learner = recording::learner_from_flags(
        recording::LearnerFlags {
            mapping: controller.mapping(),
            load_model: args.load_model.as_deref(),
            save_model: args.save_model.is_some(),
            pretrain: &args.pretrain,
            pretrain_force: args.pretrain_force,
        },
        &level,
    )?;
    let policy = args.sign_map.policy(controller, learner)?;
    let record = match &args.record {
        Some(path) => Some(recording::start(
            path,
            &level,
            scenario.name(),
            &format!("{:?}", options.sensing).to_lowercase(),
            controller.name(),
            args.force,
        )?),
        None => None,
    };
    let progress = bar(options.runs);
    progress.set_message(format!("scenario {} {controller}", scenario.name()));
    // A learner's curve is drawn against the PID's level, played on the other core meanwhile.
    let (result, pid, follows) = std::thread::scope(|scope| {
        let pid = policy.learner().is_some().then(|| {
            scope.spawn(|| evaluate(scenario, Policy::default(), &options, None, &|_| {}))
        });
        let follows = policy.signs_alone() == Signs::SignMap;
        let result = evaluate(scenario, policy, &options, record, &|done| {
            progress.set_position(done as u64)
        });
        let pid = pid.map(|h| h.join().expect("the PID's evaluation does not panic"));
        (result, pid, follows)
    });
    progress.finish_and_clear();
    let result = result?;
    let pid = pid.transpose()?.map(|p| p.summary());
    // A PID that does not finish has no level to draw.
    let pid_level = pid.filter(|p| !p.dnf()).map(|p| p.mean_mm);
    write_runs(&out.join("runs.csv"), &result)?;
    let follows = if follows {
        " following the sign map"
    } else {
        ""
    };
    let title = format!("scenario {}, {controller}{follows}", scenario.name());
    figures(out, &title, &result, pid_level)?;
    if let (Some(path), Some(learner)) = (&args.save_model, &result.learner) {
        learner.save(path)?;
        println!("saved the learner to {}", path.display());
    }
    println!(
        "wrote runs.csv, learning_curve.png, trajectories.png to {}",
        out.display()
    );
    if let (Some(path), Some(rows)) = (&args.record, result.recorded_rows) {
        println!("recorded {rows} ticks to {}", path.display());
    }
    if let Some(e) = result.camera_error.as_ref().and_then(|log| log.summary()) {
        println!("{e}");
    }
    if let Some(p) = pid {
        println!(
            "PID over the same runs: {:.2} mm, finished {}/{}",
            p.mean_mm, p.finished, p.of
        );
    }
    let s = result.summary();
    println!(
        "RMSOE runs {}-{}: {:.2} ({:.2}) mm, finished {}/{}",
        s.first, s.last, s.mean_mm, s.sd_mm, s.finished, s.of
    );
    Ok(result)
}
