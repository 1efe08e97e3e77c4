//! Scoring one run: RMSOE (root mean squared orthogonal deviation of the measured ball from the
//! desired path), and whether the run finished.

use serde::{Deserialize, Serialize};

/// When a run counts as not finished.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunRules {
    /// A run times out after this many times its nominal duration (the path at the planner's
    /// speed profile).
    pub timeout_factor: f64,
    /// Off the path by more than this …
    pub max_deviation: f64,
    /// … for longer than this, seconds, and the run is abandoned.
    pub max_off_path_s: f64,
    /// The run is finished within this arc length of the path's end, metres.
    pub finish_within: f64,
    /// Which way runs go; `None`: the level's way (see [`Directions::for_level`]).
    #[serde(default)]
    pub directions: Option<Directions>,
}

/// Which way the runs go along the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum Directions {
    /// Every run from the start to the goal, as a person plays a maze.
    Forward,
    /// Forward and reverse in turn (the paper's protocol on its flat board).
    Alternate,
}

impl Directions {
    /// A maze with holes is played from start to goal; a flat board both ways.
    pub fn for_level(level: &crate::level::Level) -> Directions {
        if level.holes.is_empty() {
            Directions::Alternate
        } else {
            Directions::Forward
        }
    }
}

impl Default for RunRules {
    fn default() -> Self {
        RunRules {
            timeout_factor: 3.0,
            max_deviation: 0.03,
            max_off_path_s: 1.0,
            finish_within: 0.005,
            directions: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    Finished,
    TimedOut,
    Lost,
    OffPath,
}

impl From<Outcome> for crate::planning::RaceEnd {
    fn from(outcome: Outcome) -> Self {
        use crate::planning::RaceEnd;
        match outcome {
            Outcome::Finished => RaceEnd::Finished,
            Outcome::TimedOut => RaceEnd::TimedOut,
            Outcome::Lost | Outcome::OffPath => RaceEnd::Failed,
        }
    }
}

/// The score of a finished run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunScore {
    pub rmsoe_mm: f64,
    pub outcome: Outcome,
    pub duration_s: f64,
}

/// Accumulates one run, tick by tick.
#[derive(Debug, Clone)]
pub struct RunTracker {
    rules: RunRules,
    nominal_s: f64,
    path_length: f64,
    sum_sq: f64,
    samples: usize,
    elapsed: f64,
    off_path: f64,
}

impl RunTracker {
    /// Seconds since the run started.
    pub fn elapsed_s(&self) -> f64 {
        self.elapsed
    }

    /// A run along `path_length` metres that should take `nominal_s` seconds.
    pub fn new(rules: RunRules, path_length: f64, nominal_s: f64) -> RunTracker {
        RunTracker {
            rules,
            nominal_s,
            path_length,
            sum_sq: 0.0,
            samples: 0,
            elapsed: 0.0,
            off_path: 0.0,
        }
    }

    /// One tick of `dt`: the measured deviation from the path (if the ball was seen) and the
    /// progress along it. Returns the score once the run is over.
    pub fn tick(
        &mut self,
        dt: f64,
        deviation: Option<f64>,
        progress: f64,
        lost: bool,
    ) -> Option<RunScore> {
        self.elapsed += dt;
        if let Some(d) = deviation.filter(|d| d.is_finite()) {
            self.sum_sq += d * d;
            self.samples += 1;
            self.off_path = if d > self.rules.max_deviation {
                self.off_path + dt
            } else {
                0.0
            };
        }
        let outcome = if lost {
            Some(Outcome::Lost)
        } else if progress >= self.path_length - self.rules.finish_within {
            Some(Outcome::Finished)
        } else if self.off_path > self.rules.max_off_path_s {
            Some(Outcome::OffPath)
        } else if self.elapsed > self.rules.timeout_factor * self.nominal_s {
            Some(Outcome::TimedOut)
        } else {
            None
        };
        outcome.map(|outcome| RunScore {
            rmsoe_mm: self.rmsoe_mm(),
            outcome,
            duration_s: self.elapsed,
        })
    }

    pub fn rmsoe_mm(&self) -> f64 {
        if self.samples == 0 {
            f64::NAN
        } else {
            1e3 * (self.sum_sq / self.samples as f64).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scores_and_ends_runs() {
        let mut t = RunTracker::new(RunRules::default(), 0.1, 2.0);
        assert_eq!(t.tick(0.02, Some(0.003), 0.01, false), None);
        let s = t.tick(0.02, Some(0.004), 0.099, false).unwrap();
        assert_eq!(s.outcome, Outcome::Finished);
        assert!((s.rmsoe_mm - (12.5f64).sqrt()).abs() < 1e-9);
        let mut t = RunTracker::new(RunRules::default(), 0.1, 2.0);
        let mut end = None;
        for _ in 0..400 {
            end = end.or(t.tick(0.02, Some(0.001), 0.0, false));
        }
        assert_eq!(end.unwrap().outcome, Outcome::TimedOut);
        let mut t = RunTracker::new(RunRules::default(), 0.1, 2.0);
        let mut end = None;
        for _ in 0..60 {
            end = end.or(t.tick(0.02, Some(0.05), 0.01, false));
        }
        assert_eq!(end.unwrap().outcome, Outcome::OffPath);
    }

    #[test]
    fn a_lost_ball_ends_the_run_as_a_fall_scored_on_what_was_seen() {
        let mut t = RunTracker::new(RunRules::default(), 0.1, 2.0);
        assert_eq!(t.tick(0.02, Some(0.002), 0.01, false), None);
        let s = t.tick(0.02, None, 0.02, true).unwrap();
        assert_eq!(s.outcome, Outcome::Lost);
        assert!((s.duration_s - 0.04).abs() < 1e-12);
        assert!((s.rmsoe_mm - 2.0).abs() < 1e-9, "{}", s.rmsoe_mm);
    }

    #[test]
    fn ticks_without_a_measurement_neither_score_nor_reset_the_off_path_time() {
        let mut t = RunTracker::new(RunRules::default(), 1.0, 20.0);
        // Unseen ticks add nothing to the RMSOE: one seen tick at 1 mm, then nothing.
        t.tick(0.02, Some(0.001), 0.0, false);
        for _ in 0..10 {
            assert_eq!(t.tick(0.02, None, 0.0, false), None);
        }
        assert!((t.rmsoe_mm() - 1.0).abs() < 1e-9);
        // Off the path and seen every other tick: only the seen ticks count toward the second
        // off the path (50 or 51 of them, by rounding, so the run ends near tick 100, not 50).
        let mut t = RunTracker::new(RunRules::default(), 1.0, 20.0);
        let end = (0..200)
            .find_map(|k| {
                let seen = (k % 2 == 0).then_some(0.05);
                t.tick(0.02, seen, 0.0, false).map(|s| (k, s))
            })
            .unwrap();
        assert_eq!(end.1.outcome, Outcome::OffPath);
        assert!((98..=100).contains(&end.0), "ended at tick {}", end.0);
        // A non-finite deviation is ignored like a missing one.
        let mut t = RunTracker::new(RunRules::default(), 1.0, 20.0);
        t.tick(0.02, Some(f64::NAN), 0.0, false);
        assert!(t.rmsoe_mm().is_nan(), "no sample yet");
        t.tick(0.02, Some(0.003), 0.0, false);
        assert!((t.rmsoe_mm() - 3.0).abs() < 1e-9);
    }
}
