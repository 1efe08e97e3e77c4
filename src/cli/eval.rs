//! `labyrinth eval`: the paper's protocol on the simulated board — a scenario, a controller, N
//! alternating runs — scored by RMSOE over the last 30 runs (171–200 for N = 200), with the
//! paper's two figures; `--table` runs every scenario × controller in parallel.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use labyrinth::eval::protocol::LoadedProtocol;
use labyrinth::eval::{EvalOptions, Evaluation, Scenario, Taught, parse_seeds, pooled};
use labyrinth::runs::SensingMode;

mod cells;
mod one;
mod table;

use one::one_seed;

use super::board::{BoardArgs, ModelArgs};
use super::train::{Controller, SignMapArg};
use labyrinth::estimation::EstimatorModel;

/// What `eval --cell` and `--merge` refuse beside them: a cell's line says all of these.
const CELL_SETS: [&str; 19] = [
    "report",
    "scenario",
    "controller",
    "follow_sign_map",
    "table",
    "plan",
    "runs",
    "seed",
    "seeds",
    "board",
    "model",
    "sensing",
    "teacher",
    "teacher_runs",
    "explore",
    "protocol",
    "load_model",
    "pretrain",
    "record",
];

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[arg(long, value_enum, required_unless_present_any = ["table", "plan", "cell", "merge"])]
    scenario: Option<Scenario>,
    #[arg(long, value_enum, required_unless_present_any = ["table", "plan", "cell", "merge"])]
    controller: Option<Controller>,
    /// Run every scenario with every controller (in parallel) and print the paper's table.
    #[arg(long)]
    table: bool,
    /// With `--table`: write its cells to FILE, one a line, instead of playing them; each line
    /// is played by `eval --cell LINE` (anywhere, in any order) and pooled by `--merge`.
    #[arg(long, value_name = "FILE", requires = "table")]
    plan: Option<PathBuf>,
    /// With `--table`: play it twice, no controller following the estimator's sign map and
    /// then every one, and write the results page to FILE (both tables, the command, commit,
    /// protocol, machine and wall time, the paper's findings judged by their intervals);
    /// refused from a tree with uncommitted changes.
    #[arg(long, value_name = "FILE", requires = "table", conflicts_with = "plan")]
    report: Option<PathBuf>,
    /// Play one line of a `--plan` file; its result goes to `--out` as `cell_*.ron`.
    #[arg(
        long,
        value_name = "LINE",
        allow_hyphen_values = true,
        conflicts_with_all = CELL_SETS,
        conflicts_with = "merge"
    )]
    cell: Option<String>,
    /// Pool the cells played into these folders into the table, CSV and lines `--table` writes
    /// (in `--out`); refused while a cell is missing, twice, or of another table.
    #[arg(
        long,
        value_name = "DIR",
        num_args = 1..,
        conflicts_with_all = CELL_SETS,
        conflicts_with = "save_model"
    )]
    merge: Vec<PathBuf>,
    /// With `--merge`: pool the cells played so far, a missing one reading "—" (a table still
    /// being played on a cluster).
    #[arg(long, requires = "merge")]
    partial: bool,
    #[command(flatten)]
    settings: Settings,
    /// Seed of the board (its drawn imperfections) and of the sensor's noise (and the
    /// camera's, with `--sensing vision`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Several seeds, each its own board and noise: `1,2,3`, `1-5` or a mix. One scenario writes
    /// each seed's runs and figures to `DIR/seedS` and ends with the late runs pooled; the table
    /// pools them per cell, and `table.csv` has a row per seed.
    #[arg(long, value_name = "LIST", conflicts_with = "seed")]
    seeds: Option<String>,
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
    /// Folder for runs.csv, learning_curve.png and trajectories.png (with `--table` or
    /// `--merge`: every job's runs and table.csv; with `--cell`: the cell's result).
    #[arg(long, required_unless_present = "plan")]
    out: Option<PathBuf>,
}

/// How every cell of a table is played (a `--plan` line writes them all).
#[derive(Args, Debug, Clone)]
pub struct Settings {
    #[command(flatten)]
    sign_map: SignMapArg,
    #[arg(long, default_value_t = 200)]
    runs: usize,
    #[command(flatten)]
    board: BoardArgs,
    #[command(flatten)]
    model: ModelArgs,
    /// Ball positions from the simulator, or from rendered camera frames through the vision
    /// pipeline (slower).
    #[arg(long, value_enum, default_value_t = SensingMode::Sim)]
    sensing: SensingMode,
    /// Who plays the first `--teacher-runs` runs instead of the PID and the learner (default:
    /// the scenario's; in 2b the reversal-aware teacher, elsewhere none). Not with `--table`,
    /// whose rows play 2b three ways.
    #[arg(long, value_enum)]
    teacher: Option<Taught>,
    /// Runs the teacher plays (default: the protocol's, 40).
    #[arg(long)]
    teacher_runs: Option<usize>,
    /// Random exploration added to the learner's commands, radians, held over the learner's
    /// horizon (default: the protocol's, none).
    #[arg(long)]
    explore: Option<f64>,
    /// The protocol to play by: PID gains, LQR weights, learner, planner, run rules, teacher
    /// runs, identification, the estimator's chosen settings (default: the built-in
    /// protocols/paper.ron). Its hash is printed
    /// beside the results.
    #[arg(long, value_name = "FILE")]
    protocol: Option<PathBuf>,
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

impl EvalArgs {
    /// The folder `--out` (clap requires it unless only a plan is written).
    fn out(&self) -> &Path {
        self.out.as_deref().expect("clap requires --out")
    }

    /// The protocol for `scenario` (see [`Settings::options`]), without its teacher when the
    /// learner is pretrained.
    fn options(
        &self,
        scenario: Scenario,
        controller: Controller,
        seed: u64,
        model: &EstimatorModel,
    ) -> anyhow::Result<EvalOptions> {
        self.settings.options(
            scenario,
            controller,
            seed,
            model,
            !self.pretrain.is_empty(),
            None,
        )
    }
}

impl Settings {
    /// The protocol for `scenario`: its own, with what the flags change, and the estimator
    /// `model` (identified on the scenario's board without its perturbation); recordings
    /// (`pretrained`) take the place of the scenario's teacher, and a table's `row` names its
    /// own.
    fn options(
        &self,
        scenario: Scenario,
        controller: Controller,
        seed: u64,
        model: &EstimatorModel,
        pretrained: bool,
        row: Option<Taught>,
    ) -> anyhow::Result<EvalOptions> {
        if self.runs == 0 {
            bail!("--runs must be at least 1");
        }
        let protocol = self.protocol()?.protocol;
        let mut options = EvalOptions::by_protocol(scenario, self.runs, seed, protocol);
        options.sensing = self.sensing;
        options.board = self.board.board;
        options.model = Some(model.clone());
        options.traditional = options.protocol.traditional(controller);
        options.signs = self.sign_map.signs();
        if pretrained {
            options.teacher = None;
        }
        if let Some(t) = row.or(self.teacher) {
            options.teacher = t.teacher(options.protocol.teacher_runs, seed);
        }
        if let (Some(teacher), Some(runs)) = (&mut options.teacher, self.teacher_runs) {
            teacher.runs = runs;
        }
        options.exploration = match self.explore {
            Some(e) if e.is_finite() && (0.0..=0.1).contains(&e) => e,
            Some(_) => bail!("--explore must be between 0 and 0.1 rad"),
            None => options.protocol.exploration,
        };
        Ok(options)
    }

    /// `--protocol`, or the built-in one.
    fn protocol(&self) -> anyhow::Result<LoadedProtocol> {
        Ok(match &self.protocol {
            Some(path) => LoadedProtocol::read(path)?,
            None => LoadedProtocol::built_in(),
        })
    }

    /// The board's estimator as the protocol identifies it (or `--model`'s).
    fn estimator(
        &self,
        level: &labyrinth::level::Level,
        seed: u64,
    ) -> anyhow::Result<(EstimatorModel, String)> {
        let seconds = self.protocol()?.protocol.identification_s;
        self.model
            .estimator_for(&self.board, level, seed, self.sensing, seconds)
    }
}

/// The commit the tables are played at, as `git` in the working directory sees it, and whether
/// tracked files differ from it.
fn commit_line() -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(commit) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_none_or(|changes| !changes.is_empty());
            let state = if dirty {
                "with uncommitted changes"
            } else {
                "clean"
            };
            format!("commit: {commit} ({state})")
        }
        None => "commit: unknown (not in a git checkout)".to_string(),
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

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    if let Some(path) = &args.plan {
        return cells::plan(&args, path);
    }
    let out = args.out();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if let Some(line) = &args.cell {
        return cells::cell(&args, line);
    }
    if !args.merge.is_empty() {
        return cells::merge(&args);
    }
    if args.table {
        return table::table(&args);
    }
    let (scenario, controller) = (
        args.scenario.expect("clap requires it"),
        args.controller.expect("clap requires it"),
    );
    // Refused before a board is identified.
    args.settings.sign_map.policy(controller, None)?;
    println!("{}", args.settings.protocol()?.line());
    let seeds = args.seed_list()?;
    if let [seed] = seeds[..] {
        one_seed(&args, scenario, controller, seed, out)?;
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
        let dir = out.join(format!("seed{seed}"));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        println!("seed {seed}:");
        evaluations.push(one_seed(&args, scenario, controller, seed, &dir)?);
    }
    let s = pooled(&evaluations.iter().collect::<Vec<_>>());
    let list: Vec<String> = seeds.iter().map(u64::to_string).collect();
    println!(
        "RMSOE runs {}-{} over seeds {}: {:.2} ({:.2}) mm, finished {}/{}; all {} runs {:.2} mm",
        s.first,
        s.last,
        list.join(","),
        s.mean_mm,
        s.sd_mm,
        s.finished,
        s.of,
        s.of,
        s.all_mean_mm
    );
    Ok(ExitCode::SUCCESS)
}
