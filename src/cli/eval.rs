//! `labyrinth eval`: the paper's protocol on the simulated board — a scenario, a controller, N
//! alternating runs — scored by RMSOE over the last 30 runs (171–200 for N = 200).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use labyrinth::StepTicks;
use labyrinth::control::Mapping;
use labyrinth::eval::{Outcome, RunLog, RunSetup, runs_app};
use labyrinth::level::{Perturbation, find_level};
use labyrinth::planning::Direction;
use labyrinth::sim::{SensingConfig, SimConfig};

use super::train::Controller;

/// The paper's scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Scenario {
    /// Flat board, sine path.
    #[value(name = "1")]
    S1,
    /// Sine path, a servo offset in the bottom half.
    #[value(name = "2a")]
    S2a,
    /// Sine path, the outer servo reversed in the bottom half.
    #[value(name = "2b")]
    S2b,
    /// Flat board, the path of a real maze.
    #[value(name = "3")]
    S3,
}

impl Scenario {
    const ALL: [Scenario; 4] = [Scenario::S1, Scenario::S2a, Scenario::S2b, Scenario::S3];

    fn name(self) -> &'static str {
        match self {
            Scenario::S1 => "1",
            Scenario::S2a => "2a",
            Scenario::S2b => "2b",
            Scenario::S3 => "3",
        }
    }

    fn setup(self) -> (&'static str, Perturbation) {
        match self {
            Scenario::S1 => ("flat-sine", Perturbation::None),
            // About 1.1° on the outer axis while the ball is in the bottom half.
            Scenario::S2a => ("flat-sine", Perturbation::Offset(0.02)),
            Scenario::S2b => ("flat-sine", Perturbation::Reversal),
            Scenario::S3 => ("flat-maze-path", Perturbation::None),
        }
    }
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    #[arg(long, value_enum, required_unless_present = "table")]
    scenario: Option<Scenario>,
    #[arg(long, value_enum, required_unless_present = "table")]
    controller: Option<Controller>,
    /// Run every scenario with every controller (in parallel) and print the paper's table.
    #[arg(long)]
    table: bool,
    #[arg(long, default_value_t = 200)]
    runs: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Folder for runs.csv (and table.csv).
    #[arg(long)]
    out: PathBuf,
}

/// One scenario × controller.
struct Result {
    runs: Vec<(Direction, f64, bool, f64, f64)>,
}

impl Result {
    /// (mean, SD) of RMSOE over the finished runs among the last 30 (over all of them when none
    /// finished), and how many finished.
    fn summary(&self) -> (f64, f64, usize, usize) {
        let last: Vec<_> = self.runs.iter().rev().take(30).collect();
        let finished: Vec<f64> = last.iter().filter(|r| r.2).map(|r| r.1).collect();
        let scored: Vec<f64> = if finished.is_empty() {
            last.iter().map(|r| r.1).filter(|v| v.is_finite()).collect()
        } else {
            finished.clone()
        };
        let n = scored.len().max(1) as f64;
        let mean = scored.iter().sum::<f64>() / n;
        let sd = (scored.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        (mean, sd, finished.len(), last.len())
    }

    fn first_last(&self) -> (usize, usize) {
        let n = self.runs.len();
        (n.saturating_sub(30) + 1, n)
    }
}

fn evaluate(
    scenario: Scenario,
    controller: Controller,
    runs: usize,
    seed: u64,
) -> anyhow::Result<Result> {
    let (level_name, perturbation) = scenario.setup();
    let level = find_level(level_name)?;
    let learner = match controller {
        Controller::Pid => None,
        Controller::Lwpr2 => Some(Mapping::Lwpr2),
        Controller::Lwpr4 => Some(Mapping::Lwpr4),
    };
    let setup = RunSetup {
        sim: SimConfig {
            perturbation: Some(perturbation),
            ..SimConfig::default()
        },
        sensing: SensingConfig {
            seed,
            ..SensingConfig::default()
        },
        learner,
        ..RunSetup::default()
    };
    let mut app = runs_app(&level, setup).context("building the simulated board")?;
    let mut ticks = 0u64;
    while app.world().resource::<RunLog>().runs.len() < runs {
        app.step_ticks(250);
        ticks += 250;
        if ticks > 50 * 3600 * 24 * 7 {
            bail!("fewer than {runs} runs in a simulated week");
        }
    }
    let log = app.world().resource::<RunLog>();
    let runs = log
        .runs
        .iter()
        .take(runs)
        .map(|(d, s, share)| {
            (
                *d,
                s.rmsoe_mm,
                s.outcome == Outcome::Finished,
                s.duration_s,
                *share,
            )
        })
        .collect();
    Ok(Result { runs })
}

fn write_runs(path: &Path, result: &Result) -> anyhow::Result<()> {
    let mut text = String::from("run,direction,rmsoe_mm,finished,duration_s,learner_share\n");
    for (k, (d, rmsoe, finished, duration, share)) in result.runs.iter().enumerate() {
        writeln!(
            text,
            "{},{d:?},{rmsoe:.4},{finished},{duration:.3},{share:.4}",
            k + 1
        )?;
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

fn cell(result: &Result) -> String {
    let (mean, sd, finished, total) = result.summary();
    if finished * 2 <= total {
        "DNF".to_string()
    } else {
        format!("{mean:.1} ({sd:.1})")
    }
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if !args.table {
        let (scenario, controller) = (
            args.scenario.expect("clap requires it"),
            args.controller.expect("clap requires it"),
        );
        let result = evaluate(scenario, controller, args.runs, args.seed)?;
        write_runs(&args.out.join("runs.csv"), &result)?;
        let (mean, sd, finished, total) = result.summary();
        let (first, last) = result.first_last();
        println!("wrote {}", args.out.join("runs.csv").display());
        println!("RMSOE runs {first}-{last}: {mean:.2} ({sd:.2}) mm, finished {finished}/{total}");
        return Ok(ExitCode::SUCCESS);
    }
    let controllers = [Controller::Pid, Controller::Lwpr2, Controller::Lwpr4];
    let jobs: Vec<(Scenario, Controller)> = Scenario::ALL
        .iter()
        .flat_map(|s| controllers.iter().map(move |c| (*s, *c)))
        .collect();
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<anyhow::Result<Result>>>> =
        std::sync::Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&(s, c)) = jobs.get(k) else { break };
                    let r = evaluate(s, c, args.runs, args.seed);
                    eprintln!("done: scenario {} {c:?}", s.name());
                    results.lock().expect("no worker panicked")[k] = Some(r);
                }
            });
        }
    });
    let results: Vec<Result> = results
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect::<anyhow::Result<_>>()?;
    let mut csv = String::from("scenario,controller,rmsoe_mean_mm,rmsoe_sd_mm,finished,of\n");
    println!("| scenario | PID | LWPR-2 | LWPR-4 |\n|---|---|---|---|");
    for (i, s) in Scenario::ALL.iter().enumerate() {
        let cells: Vec<String> = (0..3).map(|j| cell(&results[i * 3 + j])).collect();
        println!("| {} | {} |", s.name(), cells.join(" | "));
        for (j, c) in controllers.iter().enumerate() {
            let r = &results[i * 3 + j];
            write_runs(
                &args
                    .out
                    .join(format!("runs_{}_{c:?}.csv", s.name()).to_lowercase()),
                r,
            )?;
            let (mean, sd, finished, total) = r.summary();
            writeln!(
                csv,
                "{},{c:?},{mean:.3},{sd:.3},{finished},{total}",
                s.name()
            )?;
        }
    }
    std::fs::write(args.out.join("table.csv"), csv)?;
    Ok(ExitCode::SUCCESS)
}
