//! Race mode's top speed: faster after a finished run, slower after a fall, within bounds — a
//! player pushing for a record.

use serde::{Deserialize, Serialize};

use super::Direction;

/// The planner's top speed from run to run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TopSpeed {
    pub speed: f64,
    /// Factor after a finished run (> 1) and after a failed one (< 1).
    pub up: f64,
    pub down: f64,
    pub min: f64,
    pub max: f64,
}

/// How a run ended, as the race's speed sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RaceEnd {
    Finished,
    /// It fell, or strayed from the path for too long: too fast.
    Failed,
    /// It ran out of time without falling: too slow, if anything; counted as a failure it would
    /// sink the speed until the ball stalls (docs/tuning.md#race-timeouts).
    TimedOut,
}

impl TopSpeed {
    /// Starting at `speed`, m/s: +10 % after a finished run, −20 % after a failed one (a fall
    /// costs more than a success gains, so the speed settles where most runs finish), between
    /// 0.02 and 0.5 m/s.
    pub fn starting_at(speed: f64) -> TopSpeed {
        TopSpeed {
            speed: speed.clamp(0.02, 0.5),
            up: 1.1,
            down: 0.8,
            min: 0.02,
            max: 0.5,
        }
    }

    /// The speed for the next run, after one that ended as `end`: up after a finished run or
    /// one that timed out, down after a failed one.
    pub fn after_run(&mut self, end: RaceEnd) -> f64 {
        let factor = match end {
            RaceEnd::Finished | RaceEnd::TimedOut => self.up,
            RaceEnd::Failed => self.down,
        };
        self.speed = (self.speed * factor).clamp(self.min, self.max);
        self.speed
    }
}

/// A race: the top speed from run to run, and the fastest finished run so far (to show as a
/// ghost and to beat).
#[derive(Debug, Clone, PartialEq)]
pub struct Race {
    pub top: TopSpeed,
    pub best: Option<BestRun>,
    /// Runs that ended so far.
    pub runs: usize,
    pub finished: usize,
}

/// The fastest finished run of a race.
#[derive(Debug, Clone, PartialEq)]
pub struct BestRun {
    /// Its number in the race (1 for the first run).
    pub run: usize,
    pub seconds: f64,
    /// The way it went (on a flat level runs alternate).
    pub direction: Direction,
    /// The ball's position every `period_s` of the run, metres (board frame).
    pub path: Vec<[f32; 2]>,
    pub period_s: f64,
}

impl BestRun {
    /// Where the ball was `t` seconds into the run (at the goal after its end, at the start
    /// before it), interpolated between samples.
    pub fn position_at(&self, t: f64) -> Option<[f32; 2]> {
        let last = self.path.len().checked_sub(1)?;
        let x = (t / self.period_s).clamp(0.0, last as f64);
        if !x.is_finite() {
            return self.path.first().copied();
        }
        let (k, f) = (x.floor() as usize, (x - x.floor()) as f32);
        let (a, b) = (self.path[k], self.path[(k + 1).min(last)]);
        Some([a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f])
    }
}

impl Race {
    pub fn new(top: TopSpeed) -> Race {
        Race {
            top,
            best: None,
            runs: 0,
            finished: 0,
        }
    }

    /// After a run that ended as `end` in `seconds` going `direction`, along `path` (sampled
    /// every `period_s`): keeps it if it is the fastest finished run, and gives the next run's
    /// top speed.
    pub fn after_run(
        &mut self,
        end: RaceEnd,
        seconds: f64,
        direction: Direction,
        path: &[[f32; 2]],
        period_s: f64,
    ) -> f64 {
        self.runs += 1;
        if end == RaceEnd::Finished {
            self.finished += 1;
            if self.best.as_ref().is_none_or(|b| seconds < b.seconds) {
                self.best = Some(BestRun {
                    run: self.runs,
                    seconds,
                    direction,
                    path: path.to_vec(),
                    period_s,
                });
            }
        }
        self.top.after_run(end)
    }

    /// `best time: X.XX s (run K), finished F/N`, the race's last line.
    pub fn summary(&self) -> String {
        match &self.best {
            Some(b) => format!(
                "best time: {:.2} s (run {}), finished {}/{}",
                b.seconds, b.run, self.finished, self.runs
            ),
            None => format!("best time: none, finished 0/{}", self.runs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_run_is_the_fastest_finished_one_and_its_ghost_follows_it() {
        let mut race = Race::new(TopSpeed::starting_at(0.06));
        let path = [[0.0, 0.0], [0.01, 0.0], [0.01, 0.02]];
        race.after_run(RaceEnd::Failed, 5.0, Direction::Forward, &path, 0.02);
        assert_eq!(race.summary(), "best time: none, finished 0/1");
        race.after_run(RaceEnd::Finished, 9.0, Direction::Forward, &path, 0.02);
        race.after_run(
            RaceEnd::Finished,
            12.0,
            Direction::Forward,
            &path[..1],
            0.02,
        );
        let best = race.best.clone().unwrap();
        assert_eq!((best.run, best.seconds), (2, 9.0));
        assert_eq!(race.summary(), "best time: 9.00 s (run 2), finished 2/3");
        let mid = best.position_at(0.03).unwrap();
        assert!(
            (mid[0] - 0.01).abs() < 1e-6 && (mid[1] - 0.01).abs() < 1e-6,
            "{mid:?}"
        );
        assert_eq!(best.position_at(-1.0), Some([0.0, 0.0]));
        assert_eq!(best.position_at(100.0), Some([0.01, 0.02]));
        assert_eq!(best.position_at(f64::NAN), Some([0.0, 0.0]));
        race.after_run(RaceEnd::Finished, 8.0, Direction::Forward, &[], 0.02);
        assert_eq!(race.best.as_ref().unwrap().position_at(1.0), None);
    }

    #[test]
    fn finished_runs_raise_the_speed_and_a_fall_lowers_it() {
        let mut top = TopSpeed::starting_at(0.06);
        let a = top.after_run(RaceEnd::Finished);
        assert!((a - 0.066).abs() < 1e-12);
        let b = top.after_run(RaceEnd::Failed);
        assert!(b < a && (b - 0.0528).abs() < 1e-12);
        for _ in 0..100 {
            top.after_run(RaceEnd::Finished);
        }
        assert_eq!(top.speed, 0.5);
        for _ in 0..100 {
            top.after_run(RaceEnd::Failed);
        }
        assert_eq!(top.speed, 0.02);
    }

    #[test]
    fn a_run_that_timed_out_raises_the_speed_from_the_floor() {
        let mut top = TopSpeed::starting_at(0.02);
        assert_eq!(top.after_run(RaceEnd::Failed), 0.02);
        let up = top.after_run(RaceEnd::TimedOut);
        assert!((up - 0.022).abs() < 1e-12, "{up}");
    }
}
