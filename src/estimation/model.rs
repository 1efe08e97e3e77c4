//! The paper's linear model of one axis, ball and servo, with state x = (y, ẏ, θ, θ̇, θ₀):
//!
//!   ÿ = c(θ + θ₀) − d·ẏ − h·θ̈,   θ̈ = −bK·θ − a·θ̇ + bK·K₂·u,   θ̇₀ = 0
//!
//! The term −h·θ̈ is ours, not the paper's: a ball whose centre stands h above the gimbal's axis
//! is dragged by the plate's angular acceleration (Lagrange's equations for a ball rolling on a
//! rotating plate give exactly h·θ̈ for a solid ball). At the servo's 5 Hz it is a third of the
//! tilt's own effect, so leaving it out biases identification by about 30 %. h is geometry (the
//! ball's radius on a board pivoting in its surface), not identified. Also its discretisation at the loop period. Exact zero-order hold is the default: at 50 Hz
//! the servo's poles (|λ|·T ≈ 0.66) are far from the small-step regime the paper's forward
//! difference assumes, and the measured one-step prediction error is several times lower
//! (see `zoh_predicts_better_than_forward_difference`).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

pub type State = SVector<f64, 5>;
pub type Matrix5 = SMatrix<f64, 5, 5>;

/// The acceleration per radian of tilt of a solid ball rolling without slipping: 5/7·g.
pub const ROLLING_GAIN: f64 = 5.0 / 7.0 * 9.81;

/// Physical parameters of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisModel {
    /// Servo damping a, 1/s.
    pub a: f64,
    /// Servo stiffness b·K, 1/s² (b and K only ever appear as this product).
    pub bk: f64,
    /// Static gain K₂ from command to tilt.
    pub k2: f64,
    /// Ball acceleration per radian c, m/s² (5/7·g for a rolling solid ball).
    pub c: f64,
    /// Viscous damping of the ball d, 1/s.
    pub d: f64,
    /// Height of the ball's centre above the tilt axis h, metres.
    #[serde(default)]
    pub h: f64,
    /// Delay between a command and the servo acting on it, seconds: an RC servo's pulse frame
    /// not synchronised with the loop, and the camera's exposure (its mean lags the frame),
    /// beyond the whole ticks of latency the measurements' timestamps give.
    #[serde(default)]
    pub input_delay_s: f64,
    /// Play of the gears and linkage either side, radians: the plate stays while the horn
    /// crosses the gap, then follows it. The paper's model has none; a hobby servo has about
    /// half a degree. The filter carries the plate's place in the gap as a known input.
    #[serde(default)]
    pub backlash_rad: f64,
}

/// The standard RC pulse frame, seconds: a servo takes a new command at its next pulse, on
/// average half a frame after the loop sent it.
pub const RC_PULSE_FRAME_S: f64 = 0.020;

/// The play of a hobby servo's gears, radians either side: servo specifications give at most
/// half a degree.
pub const HOBBY_SERVO_PLAY_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

impl Default for AxisModel {
    /// A hobby servo behind a board's linkage (natural frequency 33 rad/s, damping ratio 0.8)
    /// with a rolling steel ball: the plain linear model, without delay or play.
    fn default() -> Self {
        AxisModel {
            a: 53.0,
            bk: 1100.0,
            k2: 1.0,
            c: ROLLING_GAIN,
            d: 0.0,
            h: 0.006,
            input_delay_s: 0.0,
            backlash_rad: 0.0,
        }
    }
}

impl AxisModel {
    /// What the estimator can assume of a board nobody has identified: the plain model plus the
    /// two facts every hobby servo has, its wait for the next pulse (half the RC frame, on
    /// average) and the gears' play. `labyrinth sysid` measures both and does better.
    pub fn nominal_hobby_servo() -> AxisModel {
        AxisModel {
            input_delay_s: 0.5 * RC_PULSE_FRAME_S,
            backlash_rad: HOBBY_SERVO_PLAY_RAD,
            ..AxisModel::default()
        }
    }
}

/// How the continuous model is turned into a discrete one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Discretisation {
    /// Φ = I + A·T, Γ = B·T (the paper's).
    ForwardDifference,
    /// Φ = e^{AT}, Γ = ∫₀ᵀ e^{As} ds · B (input held over the period).
    ZeroOrderHold,
}

/// x_{k+1} = Φ x_k + Γ u_{k−n} + Γ_late u_{k−n−1}, n = `delay_ticks` (Γ_late is zero without a
/// delay within the tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteModel {
    pub phi: Matrix5,
    pub gamma: State,
    pub gamma_late: State,
    /// What a plate angle e away from the horn's, held over the tick, adds to the state.
    pub gamma_play: State,
    /// The play either side, radians (zero: the plate is the horn).
    pub backlash: f64,
    pub delay_ticks: usize,
    pub period_s: f64,
}

impl AxisModel {
    /// Continuous-time A and B.
    pub fn continuous(&self) -> (Matrix5, State) {
        let mut a = Matrix5::zeros();
        a[(0, 1)] = 1.0;
        // ÿ = c(θ + θ₀) − dẏ − h·θ̈ with θ̈ substituted from the servo's equation.
        a[(1, 1)] = -self.d;
        a[(1, 2)] = self.c + self.h * self.bk;
        a[(1, 3)] = self.h * self.a;
        a[(1, 4)] = self.c;
        a[(2, 3)] = 1.0;
        a[(3, 2)] = -self.bk;
        a[(3, 3)] = -self.a;
        let mut b = State::zeros();
        b[1] = -self.h * self.bk * self.k2;
        b[3] = self.bk * self.k2;
        (a, b)
    }

    pub fn discretise(&self, period_s: f64, how: Discretisation) -> DiscreteModel {
        let (a, b) = self.continuous();
        let delay = self.input_delay_s.max(0.0);
        let delay_ticks = (delay / period_s).floor() as usize;
        let within = delay - delay_ticks as f64 * period_s;
        let hold = |t: f64| hold(&a, &b, t);
        // The plate's offset e from the horn acts on the ball only: ÿ += c·e.
        let mut play_input = State::zeros();
        play_input[1] = self.c;
        let (phi, gamma, gamma_late) = match how {
            Discretisation::ForwardDifference => (
                Matrix5::identity() + a * period_s,
                b * period_s,
                State::zeros(),
            ),
            Discretisation::ZeroOrderHold if within <= 0.0 => {
                let (phi, gamma) = hold(period_s);
                (phi, gamma, State::zeros())
            }
            Discretisation::ZeroOrderHold => {
                // The older command acts for the first `within` of the tick, the newer after.
                let (phi, _) = hold(period_s);
                let (rest_phi, rest_gamma) = hold(period_s - within);
                let (_, early_gamma) = hold(within);
                (phi, rest_gamma, rest_phi * early_gamma)
            }
        };
        let gamma_play = match how {
            Discretisation::ForwardDifference => play_input * period_s,
            Discretisation::ZeroOrderHold => self::hold(&a, &play_input, period_s).1,
        };
        DiscreteModel {
            phi,
            gamma,
            gamma_late,
            gamma_play,
            backlash: self.backlash_rad.max(0.0),
            delay_ticks,
            period_s,
        }
    }

    pub fn is_valid(&self) -> bool {
        [self.a, self.bk, self.k2, self.c, self.d, self.h]
            .iter()
            .all(|v| v.is_finite())
            && (0.0..=0.2).contains(&self.input_delay_s)
            && (0.0..=0.1).contains(&self.backlash_rad)
            && self.bk > 0.0
            && self.a > 0.0
            && self.c > 0.0
    }
}

/// e^{At} and ∫₀ᵗ e^{As} ds·B, from exp([[A, B], [0, 0]]·t) = [[e^{At}, ∫₀ᵗ e^{As} ds B], [0, 1]].
fn hold(a: &Matrix5, b: &State, t: f64) -> (Matrix5, State) {
    let mut m = SMatrix::<f64, 6, 6>::zeros();
    m.fixed_view_mut::<5, 5>(0, 0).copy_from(&(a * t));
    m.fixed_view_mut::<5, 1>(0, 5).copy_from(&(b * t));
    let e = m.exp();
    (
        e.fixed_view::<5, 5>(0, 0).into_owned(),
        e.fixed_view::<5, 1>(0, 5).into_owned(),
    )
}

impl DiscreteModel {
    /// One tick without an input delay.
    pub fn step(&self, x: &State, u: f64) -> State {
        self.phi * x + self.gamma * u
    }

    /// The plate's offset from the horn after the horn moved by `horn_moved` from `play`: the
    /// plate stays while the horn is within the gap, and is pushed along at its edges.
    pub fn take_up_play(&self, play: f64, horn_moved: f64) -> f64 {
        (play - horn_moved).clamp(-self.backlash, self.backlash)
    }

    /// What the commands add over a tick: `u` the one `delay_ticks` ago, `older` the one
    /// before it.
    pub fn input(&self, u: f64, older: f64) -> State {
        if self.gamma_late == State::zeros() {
            self.gamma * u
        } else {
            self.gamma * u + self.gamma_late * older
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_matches_fine_integration_and_euler_does_not() {
        let m = AxisModel::default();
        let (a, b) = m.continuous();
        let t = 0.02;
        let mut x = State::from([0.01, 0.0, 0.0, 0.0, 0.001]);
        let x0 = x;
        let n = 20_000;
        for _ in 0..n {
            x += (a * x + b * 0.03) * (t / n as f64);
        }
        let zoh = m
            .discretise(t, Discretisation::ZeroOrderHold)
            .step(&x0, 0.03);
        let euler = m
            .discretise(t, Discretisation::ForwardDifference)
            .step(&x0, 0.03);
        assert!((zoh - x).norm() < 1e-4 * x.norm(), "{zoh} vs {x}");
        assert!((euler - x).norm() > 0.05 * x.norm());
    }
}
