//! The paper's table (`eval --table`): every scenario × controller over the seeds, on all
//! cores, each board identified once per seed, the late runs pooled over the seeds.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::scenario::{
    EvalError, EvalOptions, Evaluation, Scenario, Summary, Taught, evaluate, pooled,
};
use crate::control::{ControllerKind, PolicyError, Traditional};
use crate::estimation::EstimatorModel;
use crate::level::{Level, LevelError, find_level};
use crate::ron_file::{FileError, write_atomic};
use crate::vision::CameraErrorLog;

/// The table's columns.
pub const CONTROLLERS: [ControllerKind; 5] = [
    ControllerKind::PidPaper,
    ControllerKind::Pid,
    ControllerKind::Lqr,
    ControllerKind::Lwpr2,
    ControllerKind::Lwpr4,
];

/// Why the table could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error(transparent)]
    Level(#[from] LevelError),
    #[error(transparent)]
    Eval(#[from] EvalError),
    #[error(transparent)]
    Policy(#[from] PolicyError),
    #[error(transparent)]
    File(#[from] FileError),
    /// What the caller's identification or options refused.
    #[error(transparent)]
    Setup(Box<dyn std::error::Error + Send + Sync>),
}

/// The table's rows: each scenario, and 2b three ways (untaught, taught by the scripted
/// teacher that knows the reversal's edge, and by one wrong as a person is).
pub const ROWS: [(Scenario, Taught); 7] = [
    (Scenario::S1, Taught::None),
    (Scenario::S2a, Taught::None),
    (Scenario::S2b, Taught::None),
    (Scenario::S2b, Taught::ReversalAware),
    (Scenario::S2b, Taught::PersonLike),
    (Scenario::S3, Taught::None),
    (Scenario::Drawn, Taught::None),
];

/// A row's name: `2b, scripted teacher (…)`.
pub fn row_name((scenario, taught): (Scenario, Taught)) -> String {
    format!("{}{}", scenario.name(), taught.label())
}

/// One cell's evaluation on one seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TableJob {
    pub scenario: Scenario,
    /// Who teaches the first runs (the row's).
    #[serde(default)]
    pub taught: Taught,
    pub controller: ControllerKind,
    pub seed: u64,
}

impl TableJob {
    /// The stem of its files' names: `2a_lwpr4_seed3`, `2b-scripted_pid_seed3`, or without
    /// the seed.
    pub fn stem(&self, with_seed: bool) -> String {
        let (s, t) = (self.scenario.name(), self.taught.stem());
        let (c, seed) = (self.controller.name(), self.seed);
        if with_seed {
            format!("{s}{t}_{c}_seed{seed}")
        } else {
            format!("{s}{t}_{c}")
        }
    }

    /// Its row.
    pub fn row(&self) -> (Scenario, Taught) {
        (self.scenario, self.taught)
    }
}

/// The boards of the scenarios, each identified once per seed.
pub struct Identified {
    seeds: Vec<u64>,
    /// Per scenario (in `Scenario::ALL` order), its board's index.
    board_of: Vec<usize>,
    /// Per (board, seed) pair, the model and the line that says how it was found.
    pairs: Vec<(usize, u64)>,
    models: Vec<(EstimatorModel, String)>,
}

/// A scenario's level as the board it is played on: without its perturbations and name, so that
/// levels that differ only in those are one board, identified once.
pub fn bare_board(level: &Level) -> Level {
    Level {
        name: String::new(),
        description: String::new(),
        perturbations: Vec::new(),
        ..level.clone()
    }
}

/// Every job of a table over `seeds`, in the table's order: row × controller × seed.
pub fn jobs(seeds: &[u64]) -> Vec<TableJob> {
    let mut jobs = Vec::new();
    for (scenario, taught) in ROWS {
        for controller in CONTROLLERS {
            for &seed in seeds {
                jobs.push(TableJob {
                    scenario,
                    taught,
                    controller,
                    seed,
                });
            }
        }
    }
    jobs
}

type SetupResult<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Identifies each distinct board of the scenarios on each seed with `identify`, on all cores:
/// levels that differ only in their perturbations (and name) are one board, identified without
/// its perturbations anyway.
pub fn identify(
    seeds: &[u64],
    identify: impl Fn(&Level, u64) -> SetupResult<(EstimatorModel, String)> + Sync,
) -> Result<Identified, TableError> {
    let mut boards: Vec<Level> = Vec::new();
    let mut board_of = Vec::new();
    for s in Scenario::ALL {
        let board = bare_board(&find_level(s.level_name())?);
        let k = match boards.iter().position(|b| *b == board) {
            Some(k) => k,
            None => {
                boards.push(board);
                boards.len() - 1
            }
        };
        board_of.push(k);
    }
    let pairs: Vec<(usize, u64)> = (0..boards.len())
        .flat_map(|b| seeds.iter().map(move |s| (b, *s)))
        .collect();
    let models = in_parallel(pairs.len(), |k| {
        let (board, seed) = pairs[k];
        identify(&boards[board], seed).map_err(TableError::Setup)
    })?;
    Ok(Identified {
        seeds: seeds.to_vec(),
        board_of,
        pairs,
        models,
    })
}

impl Identified {
    fn model(&self, s: Scenario, seed: u64) -> &(EstimatorModel, String) {
        let board = self.board_of[Scenario::ALL.iter().position(|x| *x == s).expect("listed")];
        let k = self
            .pairs
            .iter()
            .position(|p| *p == (board, seed))
            .expect("identified");
        &self.models[k]
    }

    /// A line per scenario and seed: how its board's model was found.
    pub fn lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for s in Scenario::ALL {
            for &seed in &self.seeds {
                lines.push(format!(
                    "{}, seed {seed}: {}",
                    s.board_name(),
                    self.model(s, seed).1
                ));
            }
        }
        lines
    }

    /// Every job: scenario × controller × seed.
    pub fn jobs(&self) -> Vec<TableJob> {
        jobs(&self.seeds)
    }

    /// Plays every job on all cores with the options `options` gives it on its board's model;
    /// `progress` hears the runs done over all jobs.
    pub fn run(
        &self,
        options: impl Fn(&TableJob, &EstimatorModel) -> SetupResult<EvalOptions>,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Table, TableError> {
        let jobs = self.jobs();
        let options: Vec<EvalOptions> = jobs
            .iter()
            .map(|j| options(j, &self.model(j.scenario, j.seed).0))
            .collect::<SetupResult<_>>()
            .map_err(TableError::Setup)?;
        let done: Vec<AtomicUsize> = jobs.iter().map(|_| AtomicUsize::new(0)).collect();
        let results = in_parallel(jobs.len(), |k| {
            play(&jobs[k], &options[k], &|n| {
                done[k].store(n, Ordering::Relaxed);
                progress(done.iter().map(|d| d.load(Ordering::Relaxed)).sum());
            })
        })?;
        let learned_from = jobs
            .iter()
            .zip(&options)
            .find(|(j, _)| j.controller.mapping().is_some())
            .map(|(_, o)| learned_from(&o.traditional));
        Ok(Table {
            several_seeds: self.seeds.len() > 1,
            jobs,
            results,
            learned_from,
        })
    }
}

/// Plays one job as the table does (a fresh learner; every controller following the sign map
/// as `options.signs` says); `progress` hears the runs done.
pub fn play(
    job: &TableJob,
    options: &EvalOptions,
    progress: &dyn Fn(usize),
) -> Result<Evaluation, TableError> {
    let learner = job
        .controller
        .fresh_learner(options.protocol.learner, options.signs);
    let policy = job.controller.policy(options.signs, learner)?;
    Ok(evaluate(job.scenario, policy, options, None, progress)?)
}

/// Every job's evaluation.
pub struct Table {
    several_seeds: bool,
    pub jobs: Vec<TableJob>,
    pub results: Vec<Evaluation>,
    /// The traditional controller the learners fell back on and learned from (`paper PID`).
    pub learned_from: Option<String>,
}

/// The name a table's header gives the traditional controller a learner fell back on.
pub fn learned_from(traditional: &Traditional) -> String {
    match traditional {
        Traditional::Pid => ControllerKind::Pid,
        Traditional::PaperPid(_) => ControllerKind::PidPaper,
        Traditional::Lqr(_) => ControllerKind::Lqr,
    }
    .to_string()
}

impl Table {
    /// A table of evaluations played elsewhere (`eval --cell`), one per job of [`jobs`]`(seeds)`
    /// in its order.
    pub(super) fn of_jobs(
        seeds: &[u64],
        jobs: Vec<TableJob>,
        results: Vec<Evaluation>,
        learned_from: Option<String>,
    ) -> Table {
        debug_assert_eq!(jobs.len(), results.len());
        Table {
            several_seeds: seeds.len() > 1,
            jobs,
            results,
            learned_from,
        }
    }

    fn cell(
        &self,
        row: (Scenario, Taught),
        c: ControllerKind,
    ) -> impl Iterator<Item = (&TableJob, &Evaluation)> {
        self.jobs
            .iter()
            .zip(&self.results)
            .filter(move |(j, _)| j.row() == row && j.controller == c)
    }

    /// The paper's table in Markdown: a row per scenario, a column per controller, each cell
    /// the late runs pooled over the seeds.
    pub fn markdown(&self) -> String {
        let header: Vec<String> = CONTROLLERS
            .iter()
            .map(|c| match (c.mapping(), &self.learned_from) {
                (Some(_), Some(from)) => format!("{c} (from {from})"),
                _ => c.to_string(),
            })
            .collect();
        let mut text = format!(
            "| scenario | {} |\n|---|{}\n",
            header.join(" | "),
            "---|".repeat(header.len())
        );
        for row in ROWS {
            let cells: Vec<String> = CONTROLLERS
                .iter()
                .map(|&c| {
                    let mine: Vec<&Evaluation> = self.cell(row, c).map(|(_, r)| r).collect();
                    // A table merged from the cells played so far may lack some.
                    if mine.is_empty() {
                        "—".to_string()
                    } else {
                        cell(&pooled(&mine))
                    }
                })
                .collect();
            let _ = writeln!(text, "| {} | {} |", row_name(row), cells.join(" | "));
        }
        let _ = writeln!(text, "\n{CELL_LEGEND}");
        if let Some(line) = self.won_back() {
            let _ = writeln!(text, "\n{line}");
        }
        text
    }

    /// Each seed's summary of one cell.
    pub fn per_seed(&self, row: (Scenario, Taught), c: ControllerKind) -> Vec<(u64, Summary)> {
        self.cell(row, c)
            .map(|(j, r)| (j.seed, r.summary()))
            .collect()
    }

    /// What the drawn perturbation costs the PID the learners fell back on (its mean over all
    /// late runs in the drawn row less scenario 1's, per seed), and the share of that each
    /// learner wins back (the PID's mean less its own in the drawn row), pooled over the seeds
    /// both rows have.
    pub fn won_back(&self) -> Option<String> {
        let from = self.learned_from.as_deref()?;
        let pid = CONTROLLERS.into_iter().find(|c| c.to_string() == from)?;
        let drawn = (Scenario::Drawn, Taught::None);
        let flat = (Scenario::S1, Taught::None);
        let mean_of = |row, c, seed| {
            self.cell(row, c)
                .find(|(j, _)| j.seed == seed)
                .map(|(_, r)| r.summary().all_mean_mm)
                .filter(|v| v.is_finite())
        };
        let seeds: Vec<u64> = self.cell(drawn, pid).map(|(j, _)| j.seed).collect();
        let mut cost = 0.0;
        let mut counted = Vec::new();
        for &seed in &seeds {
            if let (Some(d), Some(f)) = (mean_of(drawn, pid, seed), mean_of(flat, pid, seed)) {
                cost += d - f;
                counted.push((seed, d, f));
            }
        }
        if counted.is_empty() {
            return None;
        }
        let n = counted.len() as f64;
        let mut parts = Vec::new();
        for c in CONTROLLERS.into_iter().filter(|c| c.mapping().is_some()) {
            // Per seed: what the learner wins back of the PID's cost, and that cost.
            let pairs: Vec<(f64, f64)> = counted
                .iter()
                .filter_map(|&(seed, d, f)| mean_of(drawn, c, seed).map(|l| (d - l, d - f)))
                .collect();
            if pairs.len() == counted.len() && cost > 0.0 {
                let share = pairs.iter().map(|p| p.0).sum::<f64>() / cost;
                let interval = match super::findings::bootstrap_ratio(&pairs) {
                    Some(i) => format!(
                        " (95 % interval {:.0} to {:.0} %)",
                        100.0 * i.low,
                        100.0 * i.high
                    ),
                    None => String::new(),
                };
                parts.push(format!(
                    "{c} wins back {:.0} % of it{interval}",
                    100.0 * share
                ));
            }
        }
        Some(format!(
            "The drawn perturbation costs the {from} {:.2} mm on average over {} seed{} (mean over \
             all late runs, drawn row less row 1){}{}.",
            cost / n,
            counted.len(),
            if counted.len() == 1 { "" } else { "s" },
            if parts.is_empty() { "" } else { "; " },
            parts.join(", ")
        ))
    }

    /// The file name's stem of a job's runs and model (`2a_lwpr4_seed3`).
    fn stem(&self, j: &TableJob) -> String {
        j.stem(self.several_seeds)
    }

    /// Writes each job's runs (`runs_STEM.csv`) and `table.csv` into `out`, and each learner
    /// as it ended into `save_model` (`model_STEM.ron`) when given.
    pub fn write(&self, out: &Path, save_model: Option<&Path>) -> Result<(), TableError> {
        if let Some(dir) = save_model {
            std::fs::create_dir_all(dir).map_err(|e| FileError::io(dir, e))?;
        }
        let mut csv = String::from(
            "scenario,controller,seed,rmsoe_mean_mm,rmsoe_sd_mm,finished,of,rmsoe_all_mean_mm,teacher\n",
        );
        for row in ROWS {
            for c in CONTROLLERS {
                for (j, r) in self.cell(row, c) {
                    let stem = self.stem(j);
                    let path = out.join(format!("runs_{stem}.csv"));
                    write_atomic(&path, r.runs_csv().as_bytes())
                        .map_err(|e| FileError::io(&path, e))?;
                    if let (Some(dir), Some(learner)) = (save_model, &r.learner) {
                        learner.save(&dir.join(format!("model_{stem}.ron")))?;
                    }
                    let m = r.summary();
                    let _ = writeln!(
                        csv,
                        "{},{c:?},{},{:.3},{:.3},{},{},{:.3},{:?}",
                        row.0.name(),
                        j.seed,
                        m.mean_mm,
                        m.sd_mm,
                        m.finished,
                        m.of,
                        m.all_mean_mm,
                        row.1
                    );
                }
            }
        }
        let path = out.join("table.csv");
        write_atomic(&path, csv.as_bytes()).map_err(|e| FileError::io(&path, e))?;
        Ok(())
    }

    /// With vision sensing: each cell's camera error against the ball the camera drew, written
    /// to `out/camera_error.csv`, and a line of all cells pooled (`None` without vision).
    pub fn write_camera_errors(&self, out: &Path) -> Result<Option<String>, TableError> {
        let mut csv = String::from(
            "scenario,controller,seed,frames,detected,false,bias_x_mm,bias_y_mm,sd_x_mm,sd_y_mm,\
             rms_x_mm,rms_y_mm\n",
        );
        let mut all = CameraErrorLog::default();
        let mut cells = 0;
        for (j, r) in self.jobs.iter().zip(&self.results) {
            let Some(log) = &r.camera_error else { continue };
            all.merge(log);
            cells += 1;
            let (frames, detected, outliers, [bx, by], [sx, sy], [rx, ry]) = match log.summary() {
                Some(e) => (
                    e.frames, e.detected, e.outliers, e.bias_mm, e.sd_mm, e.rms_mm,
                ),
                None => (0, 0, 0, [f64::NAN; 2], [f64::NAN; 2], [f64::NAN; 2]),
            };
            let _ = writeln!(
                csv,
                "{}{},{:?},{},{frames},{detected},{outliers},{bx:.4},{by:.4},{sx:.4},{sy:.4},\
                 {rx:.4},{ry:.4}",
                j.scenario.name(),
                j.taught.stem(),
                j.controller,
                j.seed
            );
        }
        if cells == 0 {
            return Ok(None);
        }
        let path = out.join("camera_error.csv");
        write_atomic(&path, csv.as_bytes()).map_err(|e| FileError::io(&path, e))?;
        Ok(Some(match all.summary() {
            Some(e) => format!("{cells} cells pooled: {e}; each in {}", path.display()),
            None => format!(
                "{cells} cells: the camera detected no ball; see {}",
                path.display()
            ),
        }))
    }
}

/// A table cell: `MEAN (SD) · ALL · K/N`, the mean over the finished of N late runs (all seeds
/// pooled), the mean over all N (a failed run scored on what it played), or `DNF · ALL · K/N`
/// when at most half of them finished.
pub fn cell(s: &Summary) -> String {
    let all = if s.all_mean_mm.is_finite() && s.of > 0 {
        format!("{:.1}", s.all_mean_mm)
    } else {
        "—".to_string()
    };
    if s.dnf() {
        format!("DNF · {all} · {}/{}", s.finished, s.of)
    } else {
        format!(
            "{:.1} ({:.1}) · {all} · {}/{}",
            s.mean_mm, s.sd_mm, s.finished, s.of
        )
    }
}

/// What a [`cell`] says, for the line under a table.
pub const CELL_LEGEND: &str = "Each cell: RMSOE of the finished runs among runs 171–200, mm, \
     mean (SD) · the mean over all of those runs, a failed run scored on the part it played · \
     finished/runs; DNF where at most half finished.";

/// Runs `job(0..n)` on all cores; the results in order, or the first error.
pub fn in_parallel<T: Send, E: Send>(
    n: usize,
    job: impl Fn(usize) -> Result<T, E> + Sync,
) -> Result<Vec<T>, E> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(n.max(1));
    let next = AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<Result<T, E>>>> =
        std::sync::Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= n {
                        break;
                    }
                    let r = job(k);
                    results.lock().expect("no worker panicked")[k] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}
