//! Race mode's top speed: faster after a finished run, slower after one that failed, within
//! bounds — a player pushing for a record.

use serde::{Deserialize, Serialize};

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

    /// The speed for the next run, after one that `finished` or not.
    pub fn after_run(&mut self, finished: bool) -> f64 {
        let factor = if finished { self.up } else { self.down };
        self.speed = (self.speed * factor).clamp(self.min, self.max);
        self.speed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finished_runs_raise_the_speed_and_a_fall_lowers_it() {
        let mut top = TopSpeed::starting_at(0.06);
        let a = top.after_run(true);
        assert!((a - 0.066).abs() < 1e-12);
        let b = top.after_run(false);
        assert!(b < a && (b - 0.0528).abs() < 1e-12);
        for _ in 0..100 {
            top.after_run(true);
        }
        assert_eq!(top.speed, 0.5);
        for _ in 0..100 {
            top.after_run(false);
        }
        assert_eq!(top.speed, 0.02);
    }
}
