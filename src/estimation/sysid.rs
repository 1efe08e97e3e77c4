//! System identification by prediction error: the parameters of the axis model that make the
//! Kalman filter's one-step predictions of the measured ball position best, found by
//! Nelder–Mead. The ball's gain c is the physics of a rolling solid ball (5/7·g), which makes
//! the servo's static gain K₂ identifiable; b and K appear only as their product bK.
//!
//! The servo's lag a/(bK) and K₂ show at any excitation; a and bK separately only with enough
//! excitation near the servo's corner frequency (see `excitation`), where the ball's position,
//! sampled at 50 Hz, still moves measurably.

use serde::{Deserialize, Serialize};

use super::kalman::FilterTuning;
use super::model::{AxisModel, ROLLING_GAIN};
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
    /// The measurements' lag as their sensor stamps it (a camera's frame times; 0 for a sensor
    /// that stamps nothing): the part of the latency that is known without identification.
    #[serde(alias = "latency_ticks")]
    pub stamped_lag_ticks: usize,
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

pub use super::prediction::prediction_cost;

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
        // A square: a rolling ball is damped, never driven, and the searches that let d go
        // negative settled in a valley of slow servos (docs/tuning.md#identification-starts).
        d: p[3] * p[3],
        h: initial.h,
        // Seconds and radians; the squares keep them non-negative without a bound.
        input_delay_s: 0.01 * p[4] * p[4],
        backlash_rad: 0.01 * p[5] * p[5],
    };
    let tuning = fit_tuning(tuning);
    let mut evaluations = 0;
    let mut cost = |p: &[f64]| {
        evaluations += 1;
        prediction_cost(&to_model(p), log, period_s, latency, &tuning)
    };
    let initial = with_best_delay(initial, &mut cost, period_s, &to_model);
    let start = [
        initial.a.ln(),
        initial.bk.ln(),
        initial.k2.ln(),
        initial.d.max(0.0).sqrt(),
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

/// `initial` with the input delay, from a grid of quarter ticks up to two ticks, at which its
/// predictions are best: the search moves the delay little from where it starts, and the delay
/// the least-squares scan finds is a servo's, not this start's.
fn with_best_delay(
    initial: &AxisModel,
    cost: &mut impl FnMut(&[f64]) -> f64,
    period_s: f64,
    to_model: &impl Fn(&[f64]) -> AxisModel,
) -> AxisModel {
    let params = |delay_s: f64| {
        [
            initial.a.ln(),
            initial.bk.ln(),
            initial.k2.ln(),
            initial.d.max(0.0).sqrt(),
            (delay_s / 0.01).sqrt(),
            (initial.backlash_rad / 0.01).sqrt(),
        ]
    };
    let candidates = std::iter::once(initial.input_delay_s)
        .chain((0..=8).map(|q| f64::from(q) * 0.25 * period_s));
    let mut best = (f64::INFINITY, *initial);
    for delay_s in candidates {
        let p = params(delay_s);
        let c = cost(&p);
        if c < best.0 {
            best = (c, to_model(&p));
        }
    }
    best.1
}

/// A filter that trusts its model: parameter errors then show as prediction errors instead of
/// being absorbed by the process noise.
fn fit_tuning(tuning: &FilterTuning) -> FilterTuning {
    FilterTuning {
        ball_accel_sigma: 0.003,
        servo_accel_sigma: 0.05,
        ..*tuning
    }
}

/// The whole ticks of a delay beyond the stamps, which are the measurements' latency: the rest
/// is less than a tick (the servo's wait for its next pulse, the exposure's mean) and stays on
/// the input. A tenth of a tick of slack keeps a delay of exactly one tick from falling to none.
fn whole_ticks(delay_s: f64, period_s: f64) -> usize {
    (delay_s / period_s + 0.1).floor().max(0.0) as usize
}

/// A board identified from a log: both axes, and the measurements' latency beyond what their
/// stamps say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifiedBoard {
    pub outer: Identified,
    pub inner: Identified,
    /// Whole ticks between the state a measurement shows and the tick its stamp gives.
    pub latency_ticks: usize,
    /// Measurements left out as stray tracks ([`super::stray`]).
    pub strays: usize,
}

/// Both axes of a log identified from a start far from any servo (a = 30, bK = 600, K₂ = 0.7),
/// as with an unknown board, and from a typical hobby servo, the better fit kept; and the
/// latency nobody stamped.
///
/// From commands and positions alone a delay on the way in and one on the way out look the same;
/// the servo's own share (its wait for the next pulse) and the exposure's are less than a tick,
/// so the whole ticks of the axes' delay are the measurements' ([`whole_ticks`]).
pub fn identify_both(log: &SysidLog) -> Result<IdentifiedBoard, SysidError> {
    let (clean, strays) = super::stray::without_stray_tracks(log);
    Ok(IdentifiedBoard {
        strays,
        ..identify_clean(&clean)?
    })
}

/// [`identify_both`] on a log without stray tracks.
fn identify_clean(log: &SysidLog) -> Result<IdentifiedBoard, SysidError> {
    let tuning = FilterTuning::default();
    let period = log.period_s;
    // Where the search starts: the delay a least-squares scan finds, split by the same rule.
    let scans: Vec<f64> = [&log.outer, &log.inner]
        .iter()
        .filter_map(|a| super::delay::total_delay(&a.u, &a.y, period, &AxisModel::default()))
        .collect();
    // Beyond what the stamps give: the scan sees positions as they arrived.
    let scanned = scans.iter().sum::<f64>() / scans.len().max(1) as f64
        - log.stamped_lag_ticks as f64 * period;
    let start_extra = whole_ticks(scanned, period);
    let initial = AxisModel {
        a: 30.0,
        bk: 600.0,
        k2: 0.7,
        input_delay_s: (scanned - start_extra as f64 * period).clamp(0.0, 0.2),
        ..AxisModel::default()
    };
    let latency = log.stamped_lag_ticks + start_extra;
    // Two starts, the far one and a typical hobby servo, the better fit kept: the cost has a
    // second valley of slow, lightly damped servos that a search from far may fall into.
    let typical = AxisModel {
        a: 53.0,
        bk: 1100.0,
        k2: 1.0,
        ..initial
    };
    let axis = |a: &AxisLog| -> Result<Identified, SysidError> {
        let far = identify_axis(a, period, latency, &tuning, &initial)?;
        let near = identify_axis(a, period, latency, &tuning, &typical)?;
        Ok(if near.rms_prediction_error < far.rms_prediction_error {
            Identified {
                evaluations: far.evaluations + near.evaluations,
                ..near
            }
        } else {
            Identified {
                evaluations: far.evaluations + near.evaluations,
                ..far
            }
        })
    };
    let (mut outer, mut inner) = (axis(&log.outer)?, axis(&log.inner)?);
    // The search may have moved the delay by a tick's worth or more: split again, as much as
    // both axes hold (the latency is the camera's, shared; an axis whose own delay is shorter
    // would otherwise be given a tick it does not have).
    let delay = outer.model.input_delay_s.min(inner.model.input_delay_s);
    let more = whole_ticks(delay, period);
    if more > 0 {
        for (id, axis_log) in [(&mut outer, &log.outer), (&mut inner, &log.inner)] {
            id.model.input_delay_s = (id.model.input_delay_s - more as f64 * period).max(0.0);
            let fit = fit_tuning(&tuning);
            let cost = prediction_cost(&id.model, axis_log, period, latency + more, &fit);
            id.rms_prediction_error = cost.sqrt();
        }
    }
    let extra = start_extra + more;
    Ok(IdentifiedBoard {
        outer,
        inner,
        latency_ticks: extra,
        strays: 0,
    })
}

/// The estimator's model from both axes' identification: the measurement noise taken as their
/// one-step prediction error (an upper bound: it holds the process noise too).
pub fn estimator_from(board: &IdentifiedBoard) -> super::EstimatorModel {
    let IdentifiedBoard {
        outer,
        inner,
        latency_ticks,
        ..
    } = *board;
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
