//! The servo of one tilt axis, as in the paper: θ̈ = −bKθ − aθ̇ + bKK₂u, with angle and rate
//! limits. u is the commanded tilt in radians; at rest θ = K₂u.

use serde::{Deserialize, Serialize};

/// Parameters of the second-order servo model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ServoParams {
    /// Damping, 1/s.
    pub a: f64,
    /// Stiffness factor, 1/s² (with `k`).
    pub b: f64,
    pub k: f64,
    /// Static gain from command to tilt.
    pub k2: f64,
    /// Largest tilt, radians.
    pub max_angle: f64,
    /// Largest tilt rate, rad/s.
    pub max_rate: f64,
}

impl Default for ServoParams {
    /// A hobby servo behind the board's linkage: natural frequency 33 rad/s, damping ratio 0.8,
    /// so a step settles (2 %) in about 0.15 s; tilt limited to ±10° and 3 rad/s.
    fn default() -> Self {
        ServoParams {
            a: 53.0,
            b: 1100.0,
            k: 1.0,
            k2: 1.0,
            max_angle: 10f64.to_radians(),
            max_rate: 3.0,
        }
    }
}

impl ServoParams {
    /// Time derivative of (θ, θ̇) under command u, without limits.
    pub fn derivative(&self, angle: f64, rate: f64, u: f64) -> (f64, f64) {
        let bk = self.b * self.k;
        (rate, -bk * angle - self.a * rate + bk * self.k2 * u)
    }
}

/// The state of one servo.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Servo {
    pub angle: f64,
    pub rate: f64,
}

impl Servo {
    /// One step of `dt` seconds with command `u` held (classic RK4, then the limits).
    pub fn step(&mut self, params: &ServoParams, u: f64, dt: f64) {
        self.step_with_deadband(params, u, dt, 0.0);
    }

    /// Like [`Servo::step`] for a servo with a deadband (radians of tilt): while the horn is
    /// within half of it of the commanded position K₂u, the amplifier does not drive and the
    /// horn only coasts to rest (θ̈ = −aθ̇). So a command that moves less than that from where
    /// the horn stands does nothing: hysteresis about the current position.
    pub fn step_with_deadband(&mut self, params: &ServoParams, u: f64, dt: f64, deadband: f64) {
        let driving = deadband <= 0.0 || (params.k2 * u - self.angle).abs() > 0.5 * deadband;
        let f = |a: f64, r: f64| {
            if driving {
                params.derivative(a, r, u)
            } else {
                (r, -params.a * r)
            }
        };
        let (k1a, k1r) = f(self.angle, self.rate);
        let (k2a, k2r) = f(self.angle + 0.5 * dt * k1a, self.rate + 0.5 * dt * k1r);
        let (k3a, k3r) = f(self.angle + 0.5 * dt * k2a, self.rate + 0.5 * dt * k2r);
        let (k4a, k4r) = f(self.angle + dt * k3a, self.rate + dt * k3r);
        let mut rate = self.rate + dt / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
        let mut angle = self.angle + dt / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
        // The horn cannot move faster than its rate limit, nor past its end stops.
        rate = rate.clamp(-params.max_rate, params.max_rate);
        let max_step = params.max_rate * dt;
        angle = angle.clamp(self.angle - max_step, self.angle + max_step);
        if angle.abs() > params.max_angle {
            angle = angle.clamp(-params.max_angle, params.max_angle);
            rate = 0.0;
        }
        self.angle = angle;
        self.rate = rate;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settles_at_k2_u_within_a_fifth_of_a_second() {
        let p = ServoParams::default();
        let mut s = Servo::default();
        let u = 0.05;
        for _ in 0..200 {
            s.step(&p, u, 0.001);
        }
        assert!((s.angle - p.k2 * u).abs() < 0.02 * u, "{}", s.angle);
    }

    #[test]
    fn a_step_inside_the_deadband_does_nothing_and_one_outside_it_moves() {
        let p = ServoParams::default();
        let deadband = 0.008;
        let settle = |s: &mut Servo, u: f64| {
            for _ in 0..400 {
                s.step_with_deadband(&p, u, 0.001, deadband);
            }
        };
        let mut s = Servo::default();
        // Steps below half the deadband from rest: no motion at all.
        for u in [0.001, 0.0039, -0.0039] {
            settle(&mut s, u);
            assert_eq!(s.angle, 0.0, "step {u}");
        }
        // Above it: the horn moves and stops within half the deadband of K₂u.
        settle(&mut s, 0.02);
        assert!(s.angle > 0.01, "{}", s.angle);
        assert!(
            (s.angle - 0.02).abs() <= 0.5 * deadband + 1e-4,
            "{}",
            s.angle
        );
        // Back by less than half the deadband from where it stands: it stays (hysteresis).
        let held = s.angle;
        settle(&mut s, held - 0.003);
        assert!((s.angle - held).abs() < 1e-9, "{} vs {held}", s.angle);
        // Without a deadband the same small step is followed.
        let mut free = Servo::default();
        for _ in 0..400 {
            free.step(&p, 0.003, 0.001);
        }
        assert!((free.angle - 0.003).abs() < 1e-4, "{}", free.angle);
    }

    #[test]
    fn limits_hold() {
        let p = ServoParams::default();
        let mut s = Servo::default();
        let mut last = 0.0;
        for _ in 0..1000 {
            s.step(&p, 1.0, 0.001);
            assert!((s.angle - last).abs() <= p.max_rate * 0.001 + 1e-12);
            assert!(s.angle.abs() <= p.max_angle + 1e-12);
            last = s.angle;
        }
        assert!((s.angle - p.max_angle).abs() < 1e-12);
    }
}
