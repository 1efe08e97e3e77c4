//! A table as independent cells (`eval --plan`, `--cell`, `--merge`): each cell is one job of a
//! table (scenario × controller × seed) played anywhere, its result kept in a file, and `merge`
//! pools the files into the very table, CSV and lines that `eval --table` writes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::scenario::Evaluation;
use super::table::{CONTROLLERS, Table, TableJob, jobs};
use crate::level::LevelError;
use crate::planning::Direction;
use crate::ron_file::{FileError, read_ron, write_ron};
use crate::runs::{RunRecord, RunScore};
use crate::vision::CameraErrorLog;

/// One run, as much of it as the table reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellRun {
    pub direction: Direction,
    pub score: RunScore,
    pub learner_share: f64,
    pub receptive_fields: usize,
}

/// A played cell: its place in its table, what every cell of that table shares, and its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    pub job: TableJob,
    /// The table's seeds, in its order.
    pub seeds: Vec<u64>,
    /// The settings every cell of the table is played with (the plan's line less the cell's
    /// own scenario, controller and seed).
    pub settings: String,
    /// How the cell's board was identified (the table's line for its scenario and seed).
    pub identification: String,
    /// The protocol it was played by (its `protocol: …` line, with the file's hash).
    #[serde(default)]
    pub protocol: String,
    /// For a learner's cell: the traditional controller it fell back on (`paper PID`).
    #[serde(default)]
    pub learned_from: Option<String>,
    pub runs: Vec<CellRun>,
    pub camera_error: Option<CameraErrorLog>,
}

impl CellResult {
    /// The result of `job` in a table over `seeds` played with `settings`.
    pub fn new(
        job: TableJob,
        seeds: &[u64],
        settings: &str,
        identification: &str,
        evaluation: &Evaluation,
    ) -> CellResult {
        CellResult {
            job,
            seeds: seeds.to_vec(),
            settings: settings.to_string(),
            identification: identification.to_string(),
            protocol: String::new(),
            learned_from: None,
            runs: evaluation
                .runs
                .iter()
                .map(|r| CellRun {
                    direction: r.direction,
                    score: r.score,
                    learner_share: r.learner_share,
                    receptive_fields: r.receptive_fields,
                })
                .collect(),
            camera_error: evaluation.camera_error.clone(),
        }
    }

    /// `cell_2a_lwpr4_seed103.ron`: unique among a table's cells, so they may share a folder.
    pub fn file_name(&self) -> String {
        format!("cell_{}.ron", self.job.stem(true))
    }

    /// Writes the result into `dir` (atomically), returning its path.
    pub fn save(&self, dir: &Path) -> Result<PathBuf, FileError> {
        let path = dir.join(self.file_name());
        write_ron(&path, self, ron::ser::PrettyConfig::default())?;
        Ok(path)
    }

    /// The evaluation the table pools (no trajectories, no learner).
    fn evaluation(&self) -> Result<Evaluation, LevelError> {
        Ok(Evaluation {
            level: self.job.scenario.level(self.job.seed)?,
            runs: self
                .runs
                .iter()
                .map(|r| RunRecord {
                    direction: r.direction,
                    score: r.score,
                    learner_share: r.learner_share,
                    receptive_fields: r.receptive_fields,
                    trajectory: Vec::new(),
                    truth: Vec::new(),
                })
                .collect(),
            learner: None,
            recorded_rows: None,
            camera_error: self.camera_error.clone(),
        })
    }
}

/// Why cells could not be merged into a table.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Level(#[from] LevelError),
    #[error("no cell files (cell_*.ron) in {0}")]
    NoCells(String),
    #[error("{} and {} are cells of different tables: {what}", a.display(), b.display())]
    Different {
        a: PathBuf,
        b: PathBuf,
        what: String,
    },
    #[error("{} and {} are both cell {cell}", a.display(), b.display())]
    Twice {
        a: PathBuf,
        b: PathBuf,
        cell: String,
    },
    #[error("{}: cell {cell} is not a job of its table", path.display())]
    Outside { path: PathBuf, cell: String },
    #[error("{missing} of the table's {of} cells have no file: {list}")]
    Missing {
        missing: usize,
        of: usize,
        list: String,
    },
}

/// A table pooled from cells, and its identification lines (as [`super::table::Identified`]'s).
pub struct Merged {
    pub table: Table,
    pub lines: Vec<String>,
    /// The settings the cells were played with.
    pub settings: String,
    /// The protocol they were played by (its line).
    pub protocol: String,
}

/// The cell files (`cell_*.ron`) in `dirs`, in name order within each folder.
pub fn cell_files(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, MergeError> {
    let mut files = Vec::new();
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| FileError::io(dir, e))?;
        let mut found = Vec::new();
        for entry in entries {
            let path = entry.map_err(|e| FileError::io(dir, e))?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if name.starts_with("cell_") && name.ends_with(".ron") {
                found.push(path);
            }
        }
        if found.is_empty() {
            return Err(MergeError::NoCells(dir.display().to_string()));
        }
        found.sort();
        files.extend(found);
    }
    Ok(files)
}

fn describe(job: &TableJob) -> String {
    format!(
        "scenario {}{} {} seed {}",
        job.scenario.name(),
        job.taught.label(),
        job.controller,
        job.seed
    )
}

/// Pools the cells in `files` into their table: they must be of one table (the same seeds and
/// settings, one identification per scenario and seed), each job once, and none missing unless
/// `partial` (the cells played so far; a missing one reads "—").
pub fn merge(files: &[PathBuf], partial: bool) -> Result<Merged, MergeError> {
    let mut cells: Vec<(PathBuf, CellResult)> = Vec::new();
    for path in files {
        let cell: CellResult = read_ron(path)?;
        if let Some((first, c)) = cells.first() {
            let what = if c.seeds != cell.seeds {
                Some(format!("seeds {:?} and {:?}", c.seeds, cell.seeds))
            } else if c.settings != cell.settings {
                Some(format!("settings `{}` and `{}`", c.settings, cell.settings))
            } else if c.protocol != cell.protocol {
                Some(format!("`{}` and `{}`", c.protocol, cell.protocol))
            } else {
                None
            };
            if let Some(what) = what {
                return Err(MergeError::Different {
                    a: first.clone(),
                    b: path.clone(),
                    what,
                });
            }
        }
        if let Some((other, _)) = cells.iter().find(|(_, c)| c.job == cell.job) {
            return Err(MergeError::Twice {
                a: other.clone(),
                b: path.clone(),
                cell: describe(&cell.job),
            });
        }
        if !cell.seeds.contains(&cell.job.seed) || !CONTROLLERS.contains(&cell.job.controller) {
            return Err(MergeError::Outside {
                path: path.clone(),
                cell: describe(&cell.job),
            });
        }
        cells.push((path.clone(), cell));
    }
    let Some((_, first)) = cells.first() else {
        return Err(MergeError::NoCells("the folders given".into()));
    };
    let (seeds, settings) = (first.seeds.clone(), first.settings.clone());
    let protocol = first.protocol.clone();
    let all = jobs(&seeds);
    let missing: Vec<String> = all
        .iter()
        .filter(|j| !cells.iter().any(|(_, c)| c.job == **j))
        .map(describe)
        .collect();
    if !missing.is_empty() && !partial {
        return Err(MergeError::Missing {
            missing: missing.len(),
            of: all.len(),
            list: missing.join(", "),
        });
    }
    let cell_of = |j: &TableJob| cells.iter().find(|(_, c)| c.job == *j);
    let mut lines = Vec::new();
    let mut seen: Vec<(crate::eval::Scenario, u64)> = Vec::new();
    for j in all.iter().filter(|j| j.controller == CONTROLLERS[0]) {
        // Every row of a scenario plays its one board: one line per scenario and seed.
        if seen.contains(&(j.scenario, j.seed)) {
            continue;
        }
        let mut played = all
            .iter()
            .filter(|o| o.scenario == j.scenario && o.seed == j.seed)
            .filter_map(cell_of);
        let Some((path, cell)) = played.next() else {
            continue;
        };
        seen.push((j.scenario, j.seed));
        // Every controller of a scenario and seed plays the one identified board.
        for (other, o) in played {
            if o.identification != cell.identification {
                return Err(MergeError::Different {
                    a: path.clone(),
                    b: other.clone(),
                    what: format!(
                        "identification `{}` and `{}`",
                        cell.identification, o.identification
                    ),
                });
            }
        }
        lines.push(format!(
            "{}, seed {}: {}",
            j.scenario.board_name(),
            j.seed,
            cell.identification
        ));
    }
    let present: Vec<TableJob> = all.into_iter().filter(|j| cell_of(j).is_some()).collect();
    let results = present
        .iter()
        .map(|j| cell_of(j).expect("present").1.evaluation())
        .collect::<Result<Vec<_>, _>>()?;
    let learned_from = cells.iter().find_map(|(_, c)| c.learned_from.clone());
    Ok(Merged {
        table: Table::of_jobs(&seeds, present, results, learned_from),
        lines,
        settings,
        protocol,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerKind;
    use crate::eval::Scenario;
    use crate::runs::Outcome;

    fn cell(controller: ControllerKind, seed: u64, rmsoe: f64) -> CellResult {
        CellResult {
            job: TableJob {
                scenario: Scenario::S2a,
                taught: crate::eval::Taught::None,
                controller,
                seed,
            },
            seeds: vec![7],
            settings: "--runs 1".into(),
            identification: "estimator: identified".into(),
            protocol: "protocol: built-in (blake3 00)".into(),
            learned_from: None,
            runs: vec![CellRun {
                direction: Direction::Reverse,
                score: RunScore {
                    rmsoe_mm: rmsoe,
                    outcome: Outcome::Lost,
                    duration_s: 1.0 / 3.0,
                },
                learner_share: 0.1 + 0.2,
                receptive_fields: 12,
            }],
            camera_error: Some(CameraErrorLog::default()),
        }
    }

    /// A cell shows the finished runs' mean and beside it the mean over all late runs, the
    /// failed ones scored on what they played.
    #[test]
    fn a_cell_shows_both_means() {
        let dir = tempfile::tempdir().unwrap();
        let mut c = cell(ControllerKind::Pid, 7, 3.0);
        let finished = |rmsoe_mm| CellRun {
            score: RunScore {
                rmsoe_mm,
                outcome: Outcome::Finished,
                duration_s: 1.0,
            },
            ..c.runs[0].clone()
        };
        c.runs.extend([finished(1.0), finished(2.0)]);
        let path = c.save(dir.path()).unwrap();
        let merged = merge(&[path], true).unwrap();
        let md = merged.table.markdown();
        let row = md.lines().find(|l| l.starts_with("| 2a |")).unwrap();
        assert_eq!(
            row, "| 2a | — | 1.5 (0.5) · 2.0 · 2/3 | — | — | — |",
            "{md}"
        );
    }

    /// The drawn row's line: what the perturbation costs the PID the learners fell back on
    /// (drawn less row 1), and the share of it a learner wins back.
    #[test]
    fn the_drawn_row_says_what_the_perturbation_costs_and_what_a_learner_wins_back() {
        let dir = tempfile::tempdir().unwrap();
        let mut files = Vec::new();
        for (scenario, controller, rmsoe) in [
            (Scenario::S1, ControllerKind::PidPaper, 2.0),
            (Scenario::Drawn, ControllerKind::PidPaper, 6.0),
            (Scenario::Drawn, ControllerKind::Lwpr4, 3.0),
        ] {
            let mut c = cell(controller, 7, rmsoe);
            c.job.scenario = scenario;
            c.learned_from = controller
                .mapping()
                .map(|_| ControllerKind::PidPaper.to_string());
            files.push(c.save(dir.path()).unwrap());
        }
        let md = merge(&files, true).unwrap().table.markdown();
        assert!(
            md.contains(
                "The drawn perturbation costs the paper PID 4.00 mm on average over 1 seed"
            ) && md.contains("LWPR-4 wins back 75 % of it"),
            "{md}"
        );
        assert!(md.contains("| LWPR-4 (from paper PID) |"), "{md}");
    }

    /// A finding is judged on the seeds' paired differences: it holds where every seed goes
    /// the paper's way, does not where every seed goes the other, and is undecided between.
    #[test]
    fn a_finding_holds_fails_or_is_undecided_by_its_interval() {
        use crate::eval::findings::{Finding, Measure, Verdict};
        let judge = |lwpr: [f64; 5]| {
            let dir = tempfile::tempdir().unwrap();
            let mut files = Vec::new();
            for (k, seed) in [1u64, 2, 3, 4, 5].into_iter().enumerate() {
                for (controller, rmsoe) in [
                    (ControllerKind::PidPaper, 6.0 + k as f64 * 0.1),
                    (ControllerKind::Lwpr4, lwpr[k]),
                ] {
                    let mut c = cell(controller, seed, rmsoe);
                    c.seeds = vec![1, 2, 3, 4, 5];
                    files.push(c.save(dir.path()).unwrap());
                }
            }
            let table = merge(&files, true).unwrap().table;
            let finding = Finding {
                claim: "LWPR-4 beats the PID",
                row: (Scenario::S2a, crate::eval::Taught::None),
                a: ControllerKind::Lwpr4,
                b: ControllerKind::PidPaper,
                measure: Measure::Rmsoe,
            };
            assert_eq!(finding.differences(&table).len(), 5);
            (finding.judge(&table), files, dir)
        };
        let (holds, files, _dir) = judge([3.0, 3.5, 3.2, 4.0, 3.1]);
        assert_eq!(holds.verdict, Verdict::Holds);
        assert!(holds.line().contains("**holds**"), "{}", holds.line());
        assert_eq!(
            judge([9.0, 8.5, 9.2, 10.0, 9.9]).0.verdict,
            Verdict::DoesNotHold
        );
        assert_eq!(
            judge([3.0, 9.0, 4.0, 8.0, 6.0]).0.verdict,
            Verdict::Undecided
        );
        // Four seeds decide nothing, however far apart.
        let four = merge(&files[..8], true).unwrap().table;
        assert_eq!(
            Finding {
                claim: "",
                ..holds.finding
            }
            .judge(&four)
            .verdict,
            Verdict::Undecided
        );
        // Finishing where the other does not: more than half the runs apart.
        let finished = Finding {
            measure: Measure::Finished,
            ..holds.finding
        };
        assert_eq!(finished.judge(&four).verdict, Verdict::Undecided);
        let all = merge(&files, true).unwrap().table;
        // Both cells here are one lost run each: no difference, so it does not hold.
        assert_eq!(finished.judge(&all).verdict, Verdict::DoesNotHold);
    }

    #[test]
    fn a_cell_file_keeps_every_bit_of_its_numbers() {
        let dir = tempfile::tempdir().unwrap();
        for rmsoe in [std::f64::consts::PI * 1e-3, f64::NAN, f64::INFINITY] {
            let written = cell(ControllerKind::Lwpr4, 7, rmsoe);
            let path = written.save(dir.path()).unwrap();
            assert!(path.ends_with("cell_2a_lwpr4_seed7.ron"));
            let read: CellResult = read_ron(&path).unwrap();
            assert_eq!(
                read.runs[0].score.rmsoe_mm.to_bits(),
                rmsoe.to_bits(),
                "{rmsoe}"
            );
            assert_eq!(read.runs[0].learner_share, 0.1 + 0.2);
            assert_eq!(read.job, written.job);
        }
    }

    /// The cells played so far make a table with the others blank.
    #[test]
    fn a_partial_merge_leaves_the_missing_cells_blank() {
        let dir = tempfile::tempdir().unwrap();
        let a = cell(ControllerKind::Lqr, 7, 1.25).save(dir.path()).unwrap();
        let merged = merge(std::slice::from_ref(&a), true).unwrap();
        let md = merged.table.markdown();
        let row = md.lines().find(|l| l.starts_with("| 2a |")).unwrap();
        assert_eq!(row, "| 2a | — | — | DNF · 1.2 · 0/1 | — | — |", "{md}");
        assert!(
            md.lines()
                .find(|l| l.starts_with("| 1 |"))
                .unwrap()
                .ends_with("| — | — | — | — |")
        );
        assert_eq!(merged.table.jobs.len(), 1);
        assert_eq!(merged.lines.len(), 1);
    }

    #[test]
    fn merging_names_the_cells_missing_twice_or_of_another_table() {
        let dir = tempfile::tempdir().unwrap();
        let a = cell(ControllerKind::Pid, 7, 1.0).save(dir.path()).unwrap();
        let missing = merge(std::slice::from_ref(&a), false)
            .err()
            .unwrap()
            .to_string();
        assert!(
            missing.starts_with("34 of the table's 35 cells"),
            "{missing}"
        );
        assert!(missing.contains("scenario 1 PID seed 7"), "{missing}");
        assert!(!missing.contains("scenario 2a PID seed 7"), "{missing}");
        let twice = merge(&[a.clone(), a.clone()], false)
            .err()
            .unwrap()
            .to_string();
        assert!(
            twice.contains("are both cell scenario 2a PID seed 7"),
            "{twice}"
        );
        let other = tempfile::tempdir().unwrap();
        let mut b = cell(ControllerKind::Lqr, 7, 1.0);
        b.settings = "--runs 2".into();
        let b = b.save(other.path()).unwrap();
        let different = merge(&[a.clone(), b], false).err().unwrap().to_string();
        assert!(
            different.contains("different tables: settings"),
            "{different}"
        );
        let mut d = cell(ControllerKind::Pid, 7, 1.0);
        d.protocol = "protocol: p.ron (blake3 01)".into();
        let d = d.save(other.path()).unwrap();
        let by_another = merge(&[a.clone(), d], false).err().unwrap().to_string();
        assert!(by_another.contains("blake3 01"), "{by_another}");
        let mut c = cell(ControllerKind::Lqr, 8, 1.0);
        c.job.seed = 8;
        let c = c.save(other.path()).unwrap();
        let outside = merge(&[a, c], false).err().unwrap().to_string();
        assert!(outside.contains("is not a job of its table"), "{outside}");
        let empty = tempfile::tempdir().unwrap();
        let none = cell_files(&[empty.path().to_path_buf()]).err().unwrap();
        assert!(none.to_string().starts_with("no cell files"), "{none}");
    }
}
