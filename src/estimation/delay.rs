//! The loop's total delay from commands to measured positions, found before the likelihood
//! search so that it starts in the right valley: the ball's measured acceleration (second
//! differences of the positions) regressed on a nominal servo's tilt under the commands, at
//! each candidate delay; the delay of the best fit wins. Cheap (least squares), and robust to the
//! servo's exact constants, which shift it by a fraction of a tick.

use super::model::AxisModel;

/// Candidate delays: 0 to 200 ms in steps of 2 ms.
const STEP_S: f64 = 0.002;
const MAX_S: f64 = 0.2;
/// Sub-steps per tick of the nominal servo's simulation.
const SUBSTEPS: usize = 20;

/// The delay, seconds, between the commands `u` (one a tick of `period_s`) and the positions `y`
/// they move, beyond the lag of the servo `servo`; `None` without enough measured ticks.
pub fn total_delay(u: &[f64], y: &[Option<f64>], period_s: f64, servo: &AxisModel) -> Option<f64> {
    // The nominal servo's tilt at every sub-step.
    let dt = period_s / SUBSTEPS as f64;
    let (mut angle, mut rate) = (0.0, 0.0);
    let mut tilt = Vec::with_capacity(u.len() * SUBSTEPS + 1);
    tilt.push(0.0);
    for &command in u {
        for _ in 0..SUBSTEPS {
            let accel = -servo.bk * angle - servo.a * rate + servo.bk * servo.k2 * command;
            rate += dt * accel;
            angle += dt * rate;
            tilt.push(angle);
        }
    }
    // Measured accelerations and velocities where three positions in a row are measured.
    let samples: Vec<(usize, f64, f64)> = (1..y.len().saturating_sub(1))
        .filter_map(|k| match (y[k - 1], y[k], y[k + 1]) {
            (Some(a), Some(b), Some(c)) => Some((
                k,
                (a - 2.0 * b + c) / (period_s * period_s),
                (c - a) / (2.0 * period_s),
            )),
            _ => None,
        })
        .collect();
    if samples.len() < 200 {
        return None;
    }
    let steps = (MAX_S / STEP_S).round() as usize;
    (0..=steps)
        .filter_map(|j| {
            let delay = j as f64 * STEP_S;
            let shift = (delay / dt).round() as usize;
            // Regress acceleration on [tilt(t − delay), velocity, 1]; score by residual.
            let rows = samples.iter().filter_map(|&(k, acc, vel)| {
                let at = (k * SUBSTEPS).checked_sub(shift)?;
                Some(([tilt[at], vel, 1.0], acc))
            });
            fit_residual(rows).map(|r| (delay, r))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(d, _)| d)
}

/// The mean squared residual of the least-squares fit of `rows` (regressors, target).
fn fit_residual(rows: impl Iterator<Item = ([f64; 3], f64)>) -> Option<f64> {
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    let (mut btb, mut n) = (0.0, 0usize);
    for (x, b) in rows {
        let x = nalgebra::Vector3::from(x);
        ata += x * x.transpose();
        atb += x * b;
        btb += b * b;
        n += 1;
    }
    let theta = ata.cholesky()?.solve(&atb);
    (n > 0).then(|| (btb - theta.dot(&atb)) / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::model::{Discretisation, State};

    /// A ball driven by the nominal servo through a known delay, measured with noise.
    #[test]
    fn finds_a_known_delay_within_a_few_milliseconds() {
        let servo = AxisModel::default();
        let period = 0.02;
        let mut rng = crate::rng::SplitMix64::new(3);
        let u: Vec<f64> = (0..6000)
            .map(|k| 0.02 * (0.9 * k as f64 * period).sin() + 0.01 * (rng.u01() - 0.5))
            .collect();
        for true_delay in [0.0, 0.03, 0.07, 0.12] {
            let model = AxisModel {
                input_delay_s: true_delay,
                ..servo
            };
            let discrete = model.discretise(period, Discretisation::ZeroOrderHold);
            let n = discrete.delay_ticks;
            let ago = |k: usize, back: usize| if k >= back { u[k - back] } else { 0.0 };
            let mut x = State::zeros();
            let mut y = Vec::new();
            for k in 0..u.len() {
                y.push(Some(x[0] + 0.00005 * rng.gauss()));
                x = discrete.phi * x + discrete.input(ago(k, n), ago(k, n + 1));
            }
            let found = total_delay(&u, &y, period, &servo).unwrap();
            assert!(
                (found - true_delay).abs() <= 0.006,
                "found {found} s for {true_delay} s"
            );
        }
    }
}
