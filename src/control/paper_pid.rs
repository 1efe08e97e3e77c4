//! The paper's PID, as its equation says: one per tilt axis, u = P·e + I·∫e + D·de/dt, with e
//! the position error to the planner's desired point (the point on the path ahead of the
//! ball). The derivative is taken on the ball's estimated position alone (de/dt = −v): the
//! desired point moves with the ball, and differencing it would kick at every jump of the
//! planner; with it, P·e against D·v holds the ball at about P·look-ahead/D along the path.
//! Nothing else: no velocity feed-forward, no lag integral (those are ours, in [`super::pid`]).

use serde::{Deserialize, Serialize};

/// The paper PID's gains, one set for both axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PaperPidGains {
    /// rad per metre of position error.
    pub kp: f64,
    /// rad per metre-second of integrated error.
    pub ki: f64,
    /// rad per m/s of the ball's velocity.
    pub kd: f64,
    /// Largest command, radians.
    pub limit: f64,
}

impl Default for PaperPidGains {
    /// Chosen by a grid in scenario 1 on tuning seeds 101–110 (docs/tuning.md#the-paper-pid).
    fn default() -> Self {
        PaperPidGains {
            kp: 6.0,
            ki: 0.2,
            kd: 1.4,
            limit: 0.12,
        }
    }
}

impl PaperPidGains {
    /// What no PID can play with, named by its entry under `name`.
    pub fn check(&self, name: &str) -> Result<(), String> {
        for (entry, v) in [
            ("kp", self.kp),
            ("ki", self.ki),
            ("kd", self.kd),
            ("limit", self.limit),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "{name}.{entry} is {v}; it must be a number at least 0"
                ));
            }
        }
        Ok(())
    }
}

/// One axis of the paper's PID.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PaperPid {
    integral: f64,
}

impl PaperPid {
    /// Command for position error `error` (desired point minus ball) with the ball moving at
    /// `velocity` along the axis, over `dt`.
    pub fn update(&mut self, gains: &PaperPidGains, error: f64, velocity: f64, dt: f64) -> f64 {
        if !(error.is_finite() && velocity.is_finite()) {
            return 0.0;
        }
        let unclamped =
            gains.kp * error + gains.ki * (self.integral + error * dt) - gains.kd * velocity;
        let u = unclamped.clamp(-gains.limit, gains.limit);
        // Anti-windup: integrate only while the output is free or the error pulls it back.
        if u == unclamped || unclamped.signum() != error.signum() {
            self.integral += error * dt;
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_pushes_toward_the_point_and_brakes_the_ball() {
        let g = PaperPidGains {
            ki: 0.0,
            ..PaperPidGains::default()
        };
        let mut pid = PaperPid::default();
        assert!(pid.update(&g, 0.01, 0.0, 0.02) > 0.0);
        assert!(pid.update(&g, 0.0, 0.05, 0.02) < 0.0);
        // At P·e = D·v the two balance.
        let v = g.kp * 0.02 / g.kd;
        let u = PaperPid::default().update(&g, 0.02, v, 0.02);
        assert!(u.abs() < 1e-12, "{u}");
        assert_eq!(pid.update(&g, f64::NAN, 0.0, 0.02), 0.0);
    }

    #[test]
    fn its_integral_grows_with_a_held_error_and_does_not_wind_up() {
        let g = PaperPidGains {
            ki: 1.0,
            ..PaperPidGains::default()
        };
        assert!(g.check("pid_paper").is_ok());
        let bad = PaperPidGains { kd: f64::NAN, ..g };
        assert!(
            bad.check("pid_paper")
                .unwrap_err()
                .starts_with("pid_paper.kd is NaN")
        );
        let mut pid = PaperPid::default();
        let first = pid.update(&g, 0.005, 0.0, 0.02);
        let mut u = first;
        for _ in 0..100 {
            u = pid.update(&g, 0.005, 0.0, 0.02);
        }
        assert!(u > first, "{first} -> {u}");
        for _ in 0..10_000 {
            assert!(pid.update(&g, 1.0, 0.0, 0.02) <= g.limit);
        }
        // Saturated for long, it leaves the limit as soon as the error turns.
        assert!(pid.update(&g, -0.05, 0.0, 0.02) < 0.0);
    }
}
