//! The paper's evaluation: a scenario (level + perturbation), a controller, N alternating runs,
//! scored by RMSOE over the last 30 runs (171–200 for N = 200).

use std::fmt::Write as _;

use super::drawn::{describe, drawn_perturbation};
use super::protocol::Protocol;
use crate::StepTicks;
use crate::app::PlayConfig;
use crate::control::exploration::LEARNER_EXPLORATION;
use crate::control::{Learner, Policy, Signs, Teacher, TeacherKind, Traditional};
use crate::estimation::EstimatorModel;
use crate::learning::Learning;
use crate::level::{Level, find_level};
use crate::record::{RecordPlugin, Recorder, RecordingWriter};
use crate::runs::{Outcome, RUN_COLUMNS, RunLog, RunRecord, RunSetup, SensingMode, runs_app};
use crate::sim::BoardKind;
use crate::vision::{CameraErrorLog, CameraErrorRecord};

/// The paper's scenarios.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
pub enum Scenario {
    /// Flat board, sine path.
    #[value(name = "1")]
    #[serde(rename = "1")]
    S1,
    /// Sine path, a servo offset in the bottom half.
    #[value(name = "2a")]
    #[serde(rename = "2a")]
    S2a,
    /// Sine path, the outer servo reversed in the bottom half.
    #[value(name = "2b")]
    #[serde(rename = "2b")]
    S2b,
    /// Flat board, the path of a real maze.
    #[value(name = "3")]
    #[serde(rename = "3")]
    S3,
    /// Sine path, a perturbation drawn from the seed (axis, rectangle, an offset or a gain).
    #[value(name = "drawn")]
    #[serde(rename = "drawn")]
    Drawn,
}

impl Scenario {
    pub const ALL: [Scenario; 5] = [
        Scenario::S1,
        Scenario::S2a,
        Scenario::S2b,
        Scenario::S3,
        Scenario::Drawn,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Scenario::S1 => "1",
            Scenario::S2a => "2a",
            Scenario::S2b => "2b",
            Scenario::S3 => "3",
            Scenario::Drawn => "drawn",
        }
    }

    /// The scenario's level. The perturbations of 2a (an offset of about 1.1° on the outer
    /// axis while the ball is in the bottom half) and 2b (the outer axis reversed there) are in
    /// their level files, as anyone's own scenario would be.
    pub fn level_name(self) -> &'static str {
        match self {
            Scenario::S1 => "flat-sine",
            Scenario::S2a => "flat-sine-offset",
            Scenario::S2b => "flat-sine-reversal",
            Scenario::S3 => "flat-maze-path",
            Scenario::Drawn => "flat-sine",
        }
    }

    /// The board's name in the lines that say how it was identified.
    pub fn board_name(self) -> &'static str {
        match self {
            Scenario::Drawn => "flat-sine (drawn perturbation)",
            s => s.level_name(),
        }
    }

    /// The level played on the board of `seed`: the scenario's, with its perturbation drawn
    /// from the seed for the drawn scenario.
    pub fn level(self, seed: u64) -> Result<Level, crate::level::LevelError> {
        let mut level = find_level(self.level_name())?;
        if self == Scenario::Drawn {
            level.name = "flat-sine-drawn".into();
            level.perturbations = vec![drawn_perturbation(seed, level.surface)];
            level.description = format!(
                "The flat sine board with {}.",
                describe(&level.perturbations[0])
            );
        }
        Ok(level)
    }

    /// Who plays the first runs. In 2b the PID pushes the wrong way in the bottom half and can
    /// teach nothing; the paper played its first runs by hand, here the reversal-aware teacher
    /// plays the first `runs` (for every controller, so the PID's row shows it failing after).
    pub fn teacher(self, runs: usize) -> Option<Teacher> {
        (self == Scenario::S2b).then_some(Teacher {
            kind: TeacherKind::ReversalAware,
            runs,
        })
    }
}

/// Who plays a scenario's first runs instead of the controller.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Taught {
    /// Nobody: the controller (the PID and the learner) from the first run.
    #[default]
    None,
    /// The PID with the outer axis negated in the bottom half (knows scenario 2b's reversal
    /// and its edge).
    ReversalAware,
    /// The same, wrong the way a person is: the edge taken 10–30 mm off, judged 150–250 ms
    /// late, a gain drawn per run.
    PersonLike,
}

impl Taught {
    /// The teacher for the first `runs` runs on the board of `seed`.
    pub fn teacher(self, runs: usize, seed: u64) -> Option<Teacher> {
        let kind = match self {
            Taught::None => return None,
            Taught::ReversalAware => TeacherKind::ReversalAware,
            Taught::PersonLike => TeacherKind::PersonLike {
                seed: seed ^ 0x7ea0_c4e5,
            },
        };
        Some(Teacher { kind, runs })
    }

    /// What a table's row adds to the scenario's name.
    pub fn label(self) -> &'static str {
        match self {
            Taught::None => "",
            Taught::ReversalAware => ", scripted teacher (knows the reversal's edge)",
            Taught::PersonLike => ", person-like teacher (edge off, late)",
        }
    }

    /// What its files' names add to the scenario's.
    pub fn stem(self) -> &'static str {
        match self {
            Taught::None => "",
            Taught::ReversalAware => "-scripted",
            Taught::PersonLike => "-person",
        }
    }
}

/// Everything about an evaluation but the scenario and the controller.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    pub runs: usize,
    pub seed: u64,
    pub sensing: SensingMode,
    pub teacher: Option<Teacher>,
    /// Exploration on the learner's commands, radians.
    pub exploration: f64,
    /// The simulated board (the library's default is the ideal one; the commands default to
    /// the realistic one).
    pub board: BoardKind,
    /// The estimator's model (identified on the board beforehand); `None`: the ideal board's
    /// exact model.
    pub model: Option<EstimatorModel>,
    /// The traditional controller (an LQR is designed on that model, with the protocol's
    /// weights).
    pub traditional: Traditional,
    /// Whether the controllers follow the estimator's sign map (a table plays all of them
    /// alike).
    pub signs: Signs,
    /// The loop's settings: planner, PID gains, LQR weights, learner, run rules.
    pub protocol: Protocol,
}

impl EvalOptions {
    /// The scenario played by the typed defaults of the protocol: its teacher.
    pub fn for_scenario(scenario: Scenario, runs: usize, seed: u64) -> EvalOptions {
        EvalOptions::by_protocol(scenario, runs, seed, Protocol::default())
    }

    /// The scenario played by `protocol`: its teacher for the protocol's teacher runs, the
    /// protocol's exploration.
    pub fn by_protocol(
        scenario: Scenario,
        runs: usize,
        seed: u64,
        protocol: Protocol,
    ) -> EvalOptions {
        EvalOptions {
            runs,
            seed,
            sensing: SensingMode::Sim,
            teacher: scenario.teacher(protocol.teacher_runs),
            exploration: protocol.exploration,
            board: BoardKind::Ideal,
            model: None,
            traditional: Traditional::Pid,
            signs: Signs::Paper,
            protocol,
        }
    }
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            runs: 200,
            seed: 1,
            sensing: SensingMode::Sim,
            teacher: None,
            exploration: LEARNER_EXPLORATION,
            board: BoardKind::Ideal,
            model: None,
            traditional: Traditional::Pid,
            signs: Signs::Paper,
            protocol: Protocol::default(),
        }
    }
}

/// The runs of one scenario × controller, and the learner as it ended.
pub struct Evaluation {
    pub level: Level,
    pub runs: Vec<RunRecord>,
    pub learner: Option<Learner>,
    /// Rows written, when the session was recorded.
    pub recorded_rows: Option<u64>,
    /// With vision sensing: the pipeline's error against the ball the camera drew.
    pub camera_error: Option<CameraErrorLog>,
}

/// Mean and SD of RMSOE over the scored runs among the last 30, and how many finished.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub mean_mm: f64,
    pub sd_mm: f64,
    /// Mean RMSOE over every late run, a failed run scored on the part it played (a failure
    /// does not leave the mean as the finished runs' mean alone would).
    pub all_mean_mm: f64,
    pub finished: usize,
    pub of: usize,
    /// 1-based numbers of the first and last run summarised.
    pub first: usize,
    pub last: usize,
}

impl Summary {
    /// DNF when at most half of the summarised runs finished.
    pub fn dnf(&self) -> bool {
        self.finished * 2 <= self.of
    }
}

impl Evaluation {
    /// Over the finished runs among the last 30 (over all of them when none finished).
    pub fn summary(&self) -> Summary {
        pooled(&[self])
    }
}

impl Evaluation {
    /// The runs as CSV: a line per run, with the learner's receptive fields when it ended.
    pub fn runs_csv(&self) -> String {
        let mut text = format!("{RUN_COLUMNS},receptive_fields\n");
        for (k, r) in self.runs.iter().enumerate() {
            let _ = writeln!(
                text,
                "{},{:?},{:.4},{},{:.3},{:.4},{}",
                k + 1,
                r.direction,
                r.score.rmsoe_mm,
                r.score.outcome == Outcome::Finished,
                r.score.duration_s,
                r.learner_share,
                r.receptive_fields
            );
        }
        text
    }
}

/// Over the finished runs among the last 30 of each evaluation (several seeds pooled; over all
/// of them when none finished).
pub fn pooled(evaluations: &[&Evaluation]) -> Summary {
    let last: Vec<&RunRecord> = evaluations
        .iter()
        .flat_map(|e| e.runs.iter().rev().take(30))
        .collect();
    let runs = evaluations.first().map_or(0, |e| e.runs.len());
    let finished: Vec<f64> = last
        .iter()
        .filter(|r| r.score.outcome == Outcome::Finished)
        .map(|r| r.score.rmsoe_mm)
        .collect();
    let scored: Vec<f64> = if finished.is_empty() {
        last.iter()
            .map(|r| r.score.rmsoe_mm)
            .filter(|v| v.is_finite())
            .collect()
    } else {
        finished.clone()
    };
    let n = scored.len().max(1) as f64;
    let mean_mm = scored.iter().sum::<f64>() / n;
    let sd_mm = (scored.iter().map(|v| (v - mean_mm).powi(2)).sum::<f64>() / n).sqrt();
    let all: Vec<f64> = last
        .iter()
        .map(|r| r.score.rmsoe_mm)
        .filter(|v| v.is_finite())
        .collect();
    let all_mean_mm = all.iter().sum::<f64>() / all.len().max(1) as f64;
    Summary {
        mean_mm,
        sd_mm,
        all_mean_mm,
        finished: finished.len(),
        of: last.len(),
        first: runs.saturating_sub(30) + 1,
        last: runs,
    }
}

/// Seeds from `1,2,3`, `1-5` or a mix (`1-3,7`), in order, without repeats.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        let number = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("{t:?} in {text:?} is not a seed (a whole number)"))
        };
        let range = match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                if a > b || b - a >= 1000 {
                    return Err(format!("{part:?}: a range goes up, by fewer than 1000"));
                }
                a..=b
            }
            None => {
                let a = number(part)?;
                a..=a
            }
        };
        for seed in range {
            if !seeds.contains(&seed) {
                seeds.push(seed);
            }
        }
    }
    Ok(seeds)
}

/// `seeds` as [`parse_seeds`] reads them, runs of consecutive seeds as ranges (`101-110,7`).
pub fn seeds_text(seeds: &[u64]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut k = 0;
    while k < seeds.len() {
        let mut end = k;
        while end + 1 < seeds.len() && seeds[end + 1] == seeds[end] + 1 && end + 1 - k < 999 {
            end += 1;
        }
        parts.push(if end == k {
            seeds[k].to_string()
        } else {
            format!("{}-{}", seeds[k], seeds[end])
        });
        k = end + 1;
    }
    parts.join(",")
}

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Level(#[from] crate::level::LevelError),
    #[error("building the simulated board: {0}")]
    Board(#[from] crate::app::BuildError),
    #[error("fewer than {0} runs in a simulated week")]
    TooFewRuns(usize),
    #[error(transparent)]
    Recording(#[from] crate::record::RecordError),
}

/// Plays `options.runs` runs of `scenario` as `policy` says (beside the traditional controller),
/// recording every tick into `record` if given, and calling `progress` with the number of runs
/// done after each step of the app.
pub fn evaluate(
    scenario: Scenario,
    policy: Policy,
    options: &EvalOptions,
    record: Option<RecordingWriter>,
    progress: &dyn Fn(usize),
) -> Result<Evaluation, EvalError> {
    let level = scenario.level(options.seed)?;
    let model = options
        .protocol
        .estimator
        .apply(&options.model.clone().unwrap_or_default());
    let setup = RunSetup {
        sim: options.board.sim(options.seed, &level),
        sensing: options.board.sensing(options.seed),
        sensing_mode: options.sensing,
        model,
        play: PlayConfig {
            planner: options.protocol.planner,
            gains: options.protocol.pid,
            traditional: match options.traditional {
                Traditional::Lqr(_) => Traditional::Lqr(options.protocol.lqr),
                Traditional::PaperPid(_) => Traditional::PaperPid(options.protocol.pid_paper),
                Traditional::Pid => Traditional::Pid,
            },
            policy,
            teacher: options.teacher,
            exploration: options.exploration,
            rules: options.protocol.rules,
            hole: options.protocol.hole_handover,
        },
    };
    let mut app = runs_app(&level, setup)?;
    if let Some(writer) = record {
        app.add_plugins(RecordPlugin::new(writer));
        app.world_mut().resource_mut::<Recorder>().max_runs = Some(options.runs as u32);
    }
    let mut ticks = 0u64;
    loop {
        let done = app.world().resource::<RunLog>().runs.len();
        progress(done.min(options.runs));
        if done >= options.runs {
            break;
        }
        app.step_ticks(250);
        ticks += 250;
        if ticks > 50 * 3600 * 24 * 7 {
            return Err(EvalError::TooFewRuns(options.runs));
        }
    }
    let mut runs = std::mem::take(&mut app.world_mut().resource_mut::<RunLog>().runs);
    runs.truncate(options.runs);
    let learner = app.world_mut().resource_mut::<Learning>().learner.take();
    let camera_error = app
        .world()
        .get_resource::<CameraErrorRecord>()
        .map(|r| r.0.clone());
    let recorded_rows = match app.world_mut().remove_resource::<Recorder>() {
        Some(r) => Some(r.writer.finish()?),
        None => None,
    };
    Ok(Evaluation {
        level,
        runs,
        learner,
        recorded_rows,
        camera_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_lists_and_ranges() {
        assert_eq!(parse_seeds("1,2,3").unwrap(), vec![1, 2, 3]);
        assert_eq!(parse_seeds("1-5").unwrap(), vec![1, 2, 3, 4, 5]);
        assert_eq!(
            parse_seeds("101-103, 7,2-3").unwrap(),
            vec![101, 102, 103, 7, 2, 3]
        );
        assert_eq!(parse_seeds("4,4").unwrap(), vec![4]);
        for bad in ["", "a", "5-1", "1-", "-3", "1,,2", "0-5000"] {
            assert!(parse_seeds(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn seeds_are_written_as_they_are_read() {
        assert_eq!(seeds_text(&[101, 102, 103, 7, 2, 3]), "101-103,7,2-3");
        assert_eq!(seeds_text(&[5]), "5");
        let long: Vec<u64> = (1..=2500).collect();
        for seeds in [vec![4, 6, 5, 1], vec![1001, 1002], long] {
            assert_eq!(parse_seeds(&seeds_text(&seeds)).unwrap(), seeds);
        }
    }
}
