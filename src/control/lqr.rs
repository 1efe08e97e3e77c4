//! A model-based baseline: a discrete LQR per axis on the identified ball + servo model,
//! tracking the planner's target as the PID does (the nearest path point and the desired
//! velocity). The paper's conclusion is that "it should be possible to design a much better
//! traditional controller"; this is that controller, judged beside the PID and the learners.
//!
//! The regulated state is z = (y − y_path, ẏ − v_desired, θ + θ₀, θ̇): the position and
//! velocity errors, the plate's total tilt and its rate. The estimated offset θ₀ is cancelled by
//! a feedforward −θ₀/K₂, so the servo settles where the plate is level in effect.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::estimation::{AxisModel, Discretisation};

type Matrix4 = SMatrix<f64, 4, 4>;
type Vector4 = SVector<f64, 4>;

/// Bryson's rule: each state's cost is one over the square of its acceptable size, the
/// command's one over its acceptable size squared.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LqrWeights {
    /// Acceptable position error, metres.
    pub position_m: f64,
    /// Acceptable velocity error, m/s.
    pub velocity_mps: f64,
    /// Acceptable plate tilt, radians.
    pub tilt_rad: f64,
    /// Acceptable command, radians.
    pub command_rad: f64,
    /// Largest command, radians (as the PID's limit).
    pub limit: f64,
}

impl Default for LqrWeights {
    /// Bryson's rule: the largest error wanted of each state and of the command, chosen on the
    /// realistic board's scenario 1 (docs/tuning.md#lqrweightsdefault).
    fn default() -> Self {
        LqrWeights {
            position_m: 0.008,
            velocity_mps: 0.05,
            tilt_rad: 0.05,
            command_rad: 0.05,
            limit: 0.12,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LqrError {
    #[error("the axis model is not valid (non-finite or non-positive parameters)")]
    InvalidModel,
    #[error("the weights must be finite and positive")]
    InvalidWeights,
    #[error("the Riccati iteration did not converge (the model is not stabilisable)")]
    NoSolution,
}

/// The feedback of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrAxis {
    /// u = −gain · z + feedforward.
    pub gain: Vector4,
    k2: f64,
    limit: f64,
}

impl LqrAxis {
    /// The infinite-horizon LQR of `model` discretised at `period_s` (zero-order hold).
    pub fn design(
        model: &AxisModel,
        period_s: f64,
        weights: &LqrWeights,
    ) -> Result<LqrAxis, LqrError> {
        if !model.is_valid() || model.k2.abs() < 1e-6 || !period_s.is_finite() || period_s <= 0.0 {
            return Err(LqrError::InvalidModel);
        }
        let w = [
            weights.position_m,
            weights.velocity_mps,
            weights.tilt_rad,
            weights.command_rad,
            weights.limit,
        ];
        if !w.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(LqrError::InvalidWeights);
        }
        // The delay-free discrete model of (y, ẏ, θ, θ̇); θ₀ is handled by the feedforward.
        let plain = AxisModel {
            input_delay_s: 0.0,
            backlash_rad: 0.0,
            ..*model
        };
        let d = plain.discretise(period_s, Discretisation::ZeroOrderHold);
        let phi: Matrix4 = d.phi.fixed_view::<4, 4>(0, 0).into_owned();
        let gamma: Vector4 = d.gamma.fixed_rows::<4>(0).into_owned();
        let q = Matrix4::from_diagonal(&Vector4::new(
            weights.position_m.powi(-2),
            weights.velocity_mps.powi(-2),
            weights.tilt_rad.powi(-2),
            0.0,
        ));
        let r = weights.command_rad.powi(-2);
        let gain = riccati_gain(&phi, &gamma, &q, r).ok_or(LqrError::NoSolution)?;
        Ok(LqrAxis {
            gain,
            k2: model.k2,
            limit: weights.limit,
        })
    }

    /// The command for position error `position_error` (ball minus path), velocity error
    /// (ball minus desired), the plate's estimated `tilt`, its rate and the tilt `offset`.
    pub fn command(
        &self,
        position_error: f64,
        velocity_error: f64,
        tilt: f64,
        tilt_rate: f64,
        offset: f64,
    ) -> f64 {
        let z = Vector4::new(position_error, velocity_error, tilt + offset, tilt_rate);
        let u = -self.gain.dot(&z) - offset / self.k2;
        if u.is_finite() {
            u.clamp(-self.limit, self.limit)
        } else {
            0.0
        }
    }
}

/// Both axes' LQR (outer, inner) at the loop's `period_s`.
pub fn design_pair(
    outer: &AxisModel,
    inner: &AxisModel,
    period_s: f64,
    weights: &LqrWeights,
) -> Result<[LqrAxis; 2], LqrError> {
    Ok([
        LqrAxis::design(outer, period_s, weights)?,
        LqrAxis::design(inner, period_s, weights)?,
    ])
}

/// K of u = −K x for x⁺ = Φx + Γu minimising Σ xᵀQx + r u², by iterating the discrete Riccati
/// equation to its fixed point; `None` when it does not settle.
fn riccati_gain(phi: &Matrix4, gamma: &Vector4, q: &Matrix4, r: f64) -> Option<Vector4> {
    let mut p = *q;
    for _ in 0..20_000 {
        let pg = p * gamma;
        let s = r + gamma.dot(&pg);
        let k = phi.transpose() * pg / s;
        let next = q + phi.transpose() * p * phi - k * pg.transpose() * phi;
        let next = (next + next.transpose()) * 0.5;
        let change = (next - p).norm() / next.norm().max(1e-300);
        p = next;
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change < 1e-12 {
            let pg = p * gamma;
            return Some(phi.transpose() * pg / (r + gamma.dot(&pg)));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis() -> LqrAxis {
        LqrAxis::design(&AxisModel::default(), 0.02, &LqrWeights::default()).unwrap()
    }

    #[test]
    fn the_closed_loop_is_stable_and_brings_the_ball_to_the_path() {
        let model = AxisModel::default();
        let lqr = axis();
        let d = model.discretise(0.02, Discretisation::ZeroOrderHold);
        // The ball 20 mm off the path at rest, a tilt offset of 0.5°: it must come back and stay.
        let offset = 0.5f64.to_radians();
        let mut x = crate::estimation::State::from([0.02, 0.0, 0.0, 0.0, offset]);
        for _ in 0..250 {
            let u = lqr.command(x[0], x[1], x[2], x[3], x[4]);
            assert!(u.abs() <= 0.12 + 1e-12);
            x = d.step(&x, u);
        }
        assert!(x[0].abs() < 2e-4 && x[1].abs() < 2e-3, "{x}");
        // At rest the plate is level in effect: the servo cancels the offset.
        assert!((x[2] + offset).abs() < 1e-4, "{x}");
    }

    #[test]
    fn the_gain_pushes_the_right_way_and_stabilises_the_model() {
        let lqr = axis();
        // A ball beyond the path (positive error) needs a negative tilt.
        assert!(lqr.command(0.01, 0.0, 0.0, 0.0, 0.0) < 0.0);
        assert!(lqr.command(0.0, 0.05, 0.0, 0.0, 0.0) < 0.0);
        // Closed-loop poles of the delay-free model inside the unit circle.
        let d = AxisModel::default().discretise(0.02, Discretisation::ZeroOrderHold);
        let phi: Matrix4 = d.phi.fixed_view::<4, 4>(0, 0).into_owned();
        let gamma: Vector4 = d.gamma.fixed_rows::<4>(0).into_owned();
        let closed = phi - gamma * lqr.gain.transpose();
        let radius = closed
            .complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max);
        assert!(radius < 1.0, "spectral radius {radius}");
    }

    #[test]
    fn bad_models_and_weights_are_refused() {
        let bad = AxisModel {
            bk: f64::NAN,
            ..AxisModel::default()
        };
        assert_eq!(
            LqrAxis::design(&bad, 0.02, &LqrWeights::default()),
            Err(LqrError::InvalidModel)
        );
        let weights = LqrWeights {
            command_rad: 0.0,
            ..LqrWeights::default()
        };
        assert_eq!(
            LqrAxis::design(&AxisModel::default(), 0.02, &weights),
            Err(LqrError::InvalidWeights)
        );
        assert_eq!(axis().command(f64::NAN, 0.0, 0.0, 0.0, 0.0), 0.0);
    }
}
