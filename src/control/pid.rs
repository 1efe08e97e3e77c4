//! The dual PID: one per tilt axis, on the position error toward the path, with the derivative
//! taken on the estimated velocity against the planner's desired velocity (not by
//! differencing), output limits and anti-windup. A second integral, on the velocity error,
//! pushes harder while the ball lags the desired motion: the proportional term acts only across
//! the path, so a ball held by a dent, a dusty patch or the servo's deadband along the path
//! was otherwise pushed by the derivative term alone, `kd · v_desired`, which is too little at
//! the slow speeds past holes (the ball stalled there until the run timed out).

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidGains {
    /// rad per metre of position error.
    pub kp: f64,
    /// rad per metre-second of integrated error.
    pub ki: f64,
    /// rad per m/s of velocity error.
    pub kd: f64,
    /// rad per metre of integrated velocity error (the distance the ball lags the desired
    /// motion).
    pub ki_lag: f64,
    /// Largest command, radians.
    pub limit: f64,
}

impl Default for PidGains {
    /// Hand-tuned on flat-sine: closed-loop position bandwidth about 6 rad/s (ÿ ≈ 7·u), damped well
    /// enough for the servo's 50 ms lag and a tick of sensing latency; checked on the realistic
    /// board and frozen. The integral stays for the boards' tilt offsets
    /// (docs/tuning.md#pidgainsdefault).
    fn default() -> Self {
        PidGains {
            kp: 4.0,
            ki: 0.8,
            kd: 1.4,
            ki_lag: KI_LAG,
            limit: 0.12,
        }
    }
}

/// Gain on the lag integral, chosen on brio-hard where the stalls were; above it the ball, once
/// free, overshoots what it lagged (docs/tuning.md#ki_lag).
const KI_LAG: f64 = 0.12;

/// One axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pid {
    integral: f64,
    /// ∫(v_desired − v) dt, metres.
    lag: f64,
}

impl Pid {
    pub fn reset(&mut self) {
        *self = Pid::default();
    }

    /// Another controller played this tick: the lag it left is not the PID's to make up.
    pub fn forget_lag(&mut self) {
        self.lag = 0.0;
    }

    /// Command for position error `error`, velocity error `velocity_error`, over `dt`.
    pub fn update(&mut self, gains: &PidGains, error: f64, velocity_error: f64, dt: f64) -> f64 {
        if !(error.is_finite() && velocity_error.is_finite()) {
            return 0.0;
        }
        let unclamped = gains.kp * error
            + gains.ki * (self.integral + error * dt)
            + gains.kd * velocity_error
            + gains.ki_lag * (self.lag + velocity_error * dt);
        let u = unclamped.clamp(-gains.limit, gains.limit);
        // Anti-windup: integrate only while the output is not pushed into its limit.
        let free = u == unclamped;
        if free || unclamped.signum() != error.signum() {
            self.integral += error * dt;
        }
        if free || unclamped.signum() != velocity_error.signum() {
            self.lag += velocity_error * dt;
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturates_without_winding_up() {
        let g = PidGains::default();
        let mut pid = Pid::default();
        for _ in 0..1000 {
            assert!(pid.update(&g, 1.0, 0.0, 0.02).abs() <= g.limit);
        }
        // After a long saturation the output leaves the limit as soon as the error turns.
        let u = pid.update(&g, -0.01, 0.0, 0.02);
        assert!(u < g.limit * 0.5, "{u}");
    }

    #[test]
    fn a_ball_that_lags_the_desired_motion_is_pushed_harder_until_it_moves() {
        let g = PidGains::default();
        let mut pid = Pid::default();
        // On the path (no position error), held still while it should move at 2 cm/s.
        let first = pid.update(&g, 0.0, 0.02, 0.02);
        let mut u = first;
        for _ in 0..250 {
            u = pid.update(&g, 0.0, 0.02, 0.02);
        }
        assert!(u > first + 0.01, "held for 5 s: {first} -> {u}");
        // Once the ball moves as desired the push stops growing.
        let moving = pid.update(&g, 0.0, 0.0, 0.02);
        assert_eq!(pid.update(&g, 0.0, 0.0, 0.02), moving);
        // Another controller's lag is forgotten.
        pid.forget_lag();
        assert_eq!(pid.update(&g, 0.0, 0.0, 0.02), 0.0);
    }
}
