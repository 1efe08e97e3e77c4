//! System identification by prediction error: the parameters of the axis model that make the
//! Kalman filter's one-step predictions of the measured ball position best, found by
//! Nelder–Mead. The ball's gain c is the physics of a rolling solid ball (5/7·g), which makes
//! the servo's static gain K₂ identifiable; b and K appear only as their product bK.
//!
//! The servo's lag a/(bK) and K₂ show at any excitation; a and bK separately only with enough
//! excitation near the servo's corner frequency (see `excitation`), where the ball's position,
//! sampled at 50 Hz, still moves measurably.

use serde::{Deserialize, Serialize};

use super::kalman::{AxisFilter, FilterTuning};
use super::model::{AxisModel, Discretisation, ROLLING_GAIN};
use super::optimize::nelder_mead;

/// One axis of a recorded run, tick by tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisLog {
    /// Command applied from each tick to the next, radians.
    pub u: Vec<f64>,
    /// Ball position measured at each tick (of the state `latency` ticks earlier), metres.
    pub y: Vec<Option<f64>>,
}

/// A recorded run for identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SysidLog {
    pub period_s: f64,
    pub latency_ticks: usize,
    pub outer: AxisLog,
    pub inner: AxisLog,
}

/// The result for one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Identified {
    pub model: AxisModel,
    /// RMS one-step prediction error of the position, metres.
    pub rms_prediction_error: f64,
    pub evaluations: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SysidError {
    #[error("the log has {0} ticks; identification needs at least 500 (10 s at 50 Hz)")]
    TooShort(usize),
    #[error("u has {u} ticks but y has {y}")]
    Mismatch { u: usize, y: usize },
    #[error("fewer than half the ticks have a measurement")]
    TooFewMeasurements,
}

/// Ticks at the start that the cost ignores while the filter settles.
const SETTLE: usize = 50;

/// Mean squared one-step prediction error of `model` on `log`.
pub fn prediction_cost(
    model: &AxisModel,
    log: &AxisLog,
    period_s: f64,
    latency: usize,
    tuning: &FilterTuning,
) -> f64 {
    if !model.is_valid() {
        return f64::INFINITY;
    }
    let discrete = model.discretise(period_s, Discretisation::ZeroOrderHold);
    let tuning = FilterTuning {
        gate_sigmas: 1e6,
        ..*tuning
    };
    let y0 = log.y.iter().flatten().next().copied().unwrap_or(0.0);
    let mut filter = AxisFilter::new(discrete, tuning, y0, latency);
    let (mut sum, mut n) = (0.0, 0usize);
    // Ticks since the filter (re)started, and without a measurement.
    let (mut since_start, mut unmeasured) = (0usize, 0usize);
    for (k, (&u, z)) in log.u.iter().zip(&log.y).enumerate() {
        match z {
            Some(z) if k >= latency => {
                // A gap longer than the latency is a lost or re-placed ball: start afresh.
                if unmeasured > latency + 1 {
                    filter = AxisFilter::new(discrete, tuning, *z, latency);
                    since_start = 0;
                }
                unmeasured = 0;
                filter.update(*z, filter.tick().saturating_sub(latency as u64));
                if since_start >= SETTLE
                    && let Some(e) = filter.last_innovation()
                {
                    sum += e * e;
                    n += 1;
                }
            }
            _ => unmeasured += 1,
        }
        filter.predict(u);
        since_start += 1;
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}

/// Identifies a, bK, K₂, d, the input delay and the backlash of one axis, starting from
/// `initial`.
pub fn identify_axis(
    log: &AxisLog,
    period_s: f64,
    latency: usize,
    tuning: &FilterTuning,
    initial: &AxisModel,
) -> Result<Identified, SysidError> {
    if log.u.len() != log.y.len() {
        return Err(SysidError::Mismatch {
            u: log.u.len(),
            y: log.y.len(),
        });
    }
    if log.u.len() < 500 {
        return Err(SysidError::TooShort(log.u.len()));
    }
    if log.y.iter().flatten().count() * 2 < log.y.len() {
        return Err(SysidError::TooFewMeasurements);
    }
    let to_model = |p: &[f64]| AxisModel {
        a: p[0].exp(),
        bk: p[1].exp(),
        k2: p[2].exp(),
        c: ROLLING_GAIN,
        d: p[3],
        h: initial.h,
        // Seconds and radians; the squares keep them non-negative without a bound.
        input_delay_s: 0.01 * p[4] * p[4],
        backlash_rad: 0.01 * p[5] * p[5],
    };
    // A filter that trusts its model: parameter errors then show as prediction errors instead
    // of being absorbed by the process noise.
    let tuning = FilterTuning {
        ball_accel_sigma: 0.003,
        servo_accel_sigma: 0.05,
        ..*tuning
    };
    let mut evaluations = 0;
    let mut cost = |p: &[f64]| {
        evaluations += 1;
        prediction_cost(&to_model(p), log, period_s, latency, &tuning)
    };
    let start = [
        initial.a.ln(),
        initial.bk.ln(),
        initial.k2.ln(),
        initial.d,
        (initial.input_delay_s / 0.01).sqrt().max(0.5),
        (initial.backlash_rad / 0.01).sqrt().max(0.3),
    ];
    let (mut best, _) = nelder_mead(&mut cost, &start, &[0.4, 0.4, 0.3, 0.2, 0.5, 0.4], 600);
    // A restart from the optimum escapes a collapsed simplex.
    let (again, value) = nelder_mead(&mut cost, &best, &[0.1, 0.1, 0.05, 0.05, 0.2, 0.1], 500);
    best = again;
    Ok(Identified {
        model: to_model(&best),
        rms_prediction_error: value.sqrt(),
        evaluations,
    })
}

/// Both axes of a log identified from a start far from any servo (a = 30, bK = 600, K₂ = 0.7),
/// as with an unknown board: (outer, inner).
pub fn identify_both(log: &SysidLog) -> Result<(Identified, Identified), SysidError> {
    let tuning = FilterTuning::default();
    let initial = AxisModel {
        a: 30.0,
        bk: 600.0,
        k2: 0.7,
        ..AxisModel::default()
    };
    let axis = |a: &AxisLog| identify_axis(a, log.period_s, log.latency_ticks, &tuning, &initial);
    Ok((axis(&log.outer)?, axis(&log.inner)?))
}

/// The estimator's model from both axes' identification: the measurement noise taken as their
/// one-step prediction error (an upper bound: it holds the process noise too).
pub fn estimator_from(
    outer: &Identified,
    inner: &Identified,
    latency_ticks: usize,
) -> super::EstimatorModel {
    let sigma = 0.5 * (outer.rms_prediction_error + inner.rms_prediction_error);
    super::EstimatorModel {
        outer: outer.model,
        inner: inner.model,
        tuning: FilterTuning {
            measurement_sigma: sigma,
            ..FilterTuning::default()
        },
        latency_ticks,
        ..super::EstimatorModel::default()
    }
}
