//! The dual PID: one per tilt axis, on the position error toward the path, with the derivative
//! taken on the estimated velocity against the planner's desired velocity (not by
//! differencing), output limits and anti-windup.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidGains {
    /// rad per metre of position error.
    pub kp: f64,
    /// rad per metre-second of integrated error.
    pub ki: f64,
    /// rad per m/s of velocity error.
    pub kd: f64,
    /// Largest command, radians.
    pub limit: f64,
}

impl Default for PidGains {
    /// Hand-tuned on flat-sine: closed-loop position bandwidth about 6 rad/s (ÿ ≈ 7·u), damped
    /// well enough for the servo's 50 ms lag and a tick of sensing latency. Checked once on the
    /// realistic board and frozen (scenario 1, tuning seeds 101–110, the estimator identified
    /// per seed, mean RMSOE of runs 3–10): these gains 2.56 mm; over kp 3–6, kd 1.0–2.2,
    /// ki 0–1.6 the best was 2.47 mm (kp 4, ki 0, kd 1.5), within the seeds' spread, and kd is
    /// the sensitive one (1.2: 3.0 mm, 1.8: 3.9 mm). The integral stays for the boards' tilt
    /// offsets.
    fn default() -> Self {
        PidGains {
            kp: 4.0,
            ki: 0.8,
            kd: 1.4,
            limit: 0.12,
        }
    }
}

/// One axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pid {
    integral: f64,
}

impl Pid {
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }

    /// Command for position error `error`, velocity error `velocity_error`, over `dt`.
    pub fn update(&mut self, gains: &PidGains, error: f64, velocity_error: f64, dt: f64) -> f64 {
        if !(error.is_finite() && velocity_error.is_finite()) {
            return 0.0;
        }
        let unclamped =
            gains.kp * error + gains.ki * (self.integral + error * dt) + gains.kd * velocity_error;
        let u = unclamped.clamp(-gains.limit, gains.limit);
        // Anti-windup: integrate only while the output is not pushed into its limit.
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
}
