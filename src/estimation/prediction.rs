//! The identification's cost, fast: the Kalman filter's one-step prediction errors of the
//! measured positions over a log. The filter is [`AxisFilter`](super::AxisFilter)'s (its model,
//! noise, start and correction), run over the states in the order they happened: a measurement
//! of the state `latency` ticks before it arrived is used at that state's tick, which gives the
//! innovations a filter replaying late measurements gives, without the replay. While every
//! tick is measured the covariance converges; once it stops changing, its gain is reused.

use super::kalman::{FilterTuning, initial_covariance, process_noise, symmetric};
use super::model::{AxisModel, Discretisation, Matrix5, State};
use super::sysid::AxisLog;

/// Ticks after a (re)start that the cost ignores while the filter settles.
pub const SETTLE: usize = 50;

/// How close two ticks' covariances must be (relative to the largest entry) for the filter to
/// count as converged.
const CONVERGED: f64 = 1e-13;

/// The longest period of the measurements' pattern (a camera slower than the loop) over which
/// the filter's covariance is found to repeat.
const LONGEST_CYCLE: usize = 10;

/// One tick of the covariance's course: whether it had a measurement, the gain then, the prior.
#[derive(Clone, Copy)]
struct Phase {
    measured: bool,
    gain: State,
    prior: Matrix5,
}

/// The covariance's course over the last ticks, and, once it repeats, the cycle it repeats.
struct Course {
    recent: Vec<Phase>,
    cycle: Vec<Phase>,
    at: usize,
}

impl Course {
    fn new() -> Course {
        Course {
            recent: Vec::with_capacity(4 * LONGEST_CYCLE),
            cycle: Vec::new(),
            at: 0,
        }
    }

    fn clear(&mut self) {
        self.recent.clear();
        self.cycle.clear();
    }

    /// The converged phase for this tick, if the cycle holds and its pattern goes on.
    fn next(&mut self, measured: bool) -> Option<Phase> {
        let phase = *self.cycle.get(self.at)?;
        if phase.measured != measured {
            return None;
        }
        self.at = (self.at + 1) % self.cycle.len();
        Some(phase)
    }

    /// The prior a broken cycle leaves for this tick (its phases depend on the ticks before).
    fn leave(&mut self) -> Option<Matrix5> {
        let prior = self.cycle.get(self.at).map(|p| p.prior);
        self.cycle.clear();
        prior
    }

    /// Records a computed tick; finds a cycle once the last two periods agree.
    fn record(&mut self, phase: Phase) {
        if self.recent.len() == 4 * LONGEST_CYCLE {
            self.recent.drain(..2 * LONGEST_CYCLE);
        }
        self.recent.push(phase);
        let n = self.recent.len();
        for period in 1..=LONGEST_CYCLE.min(n / 2) {
            let same = |i: usize| {
                let (a, b) = (&self.recent[n - 1 - i], &self.recent[n - 1 - i - period]);
                a.measured == b.measured
            };
            if !(0..period).all(same) {
                continue;
            }
            let close = |i: usize| {
                converged(
                    &self.recent[n - 1 - i].prior,
                    &self.recent[n - 1 - i - period].prior,
                )
            };
            if (0..period).all(close) {
                // The next tick is in the phase of the one `period` ticks back.
                self.cycle = self.recent[n - period..].to_vec();
                self.at = 0;
                return;
            }
        }
    }
}

/// Mean squared one-step prediction error of `model` on `log`: measurements in `log.y[k]` show
/// the state of tick `k - latency`. A gap longer than the latency is a lost or re-placed ball:
/// the filter starts afresh there.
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
    let m = model.discretise(period_s, Discretisation::ZeroOrderHold);
    let q = process_noise(period_s, tuning);
    let p0 = initial_covariance(tuning);
    let r = tuning.measurement_sigma.powi(2);
    let n = log.u.len().min(log.y.len());
    let measured = |j: usize| log.y.get(j + latency).copied().flatten();
    let y0 = log.y.iter().flatten().next().copied().unwrap_or(0.0);
    let mut x = State::from([y0, 0.0, 0.0, 0.0, 0.0]);
    // The prior covariance of the current tick (while no cycle holds).
    let mut p = p0;
    let mut course = Course::new();
    let mut play = 0.0;
    // The tick the filter (re)started at: commands before it count as level.
    let mut start = 0usize;
    let mut since_start = latency;
    let mut unmeasured = 0usize;
    let (mut sum, mut count) = (0.0, 0usize);
    let d = m.delay_ticks;
    for j in 0..n.saturating_sub(latency) {
        let z = measured(j);
        if let Some(z) = z {
            if unmeasured > latency + 1 {
                x = State::from([z, 0.0, 0.0, 0.0, 0.0]);
                p = p0;
                course.clear();
                play = 0.0;
                start = j;
                since_start = 0;
            }
            unmeasured = 0;
        } else {
            unmeasured += 1;
        }
        let cycled = course.next(z.is_some());
        if cycled.is_none()
            && let Some(prior) = course.leave()
        {
            p = prior;
        }
        let gain = match (&cycled, z) {
            (Some(phase), _) => phase.gain,
            (None, Some(_)) => p.column(0) / (p[(0, 0)] + r),
            (None, None) => State::zeros(),
        };
        if let Some(z) = z {
            let e = z - x[0];
            if since_start >= SETTLE {
                sum += e * e;
                count += 1;
            }
            x += gain * e;
        }
        if cycled.is_none() {
            let prior = p;
            let mut post = prior;
            if z.is_some() {
                let mut i_kh = Matrix5::identity();
                for row in 0..5 {
                    i_kh[(row, 0)] -= gain[row];
                }
                post = symmetric(i_kh * prior * i_kh.transpose() + gain * gain.transpose() * r);
            }
            p = symmetric(m.phi * post * m.phi.transpose() + q);
            course.record(Phase {
                measured: z.is_some(),
                gain,
                prior,
            });
        }
        // The state to the next tick with the command applied over this one.
        let ago = |k: usize| {
            let u = if j >= start + k { log.u[j - k] } else { 0.0 };
            if u.is_finite() { u } else { 0.0 }
        };
        let mut next = m.phi * x + m.input(ago(d), ago(d + 1));
        if m.backlash > 0.0 {
            let next_play = m.take_up_play(play, next[2] - x[2]);
            next += m.gamma_play * (0.5 * (play + next_play));
            play = next_play;
        }
        x = next;
        since_start += 1;
    }
    if count == 0 {
        f64::INFINITY
    } else {
        sum / count as f64
    }
}

fn converged(a: &Matrix5, b: &Matrix5) -> bool {
    let scale = b.amax();
    (a - b).amax() <= CONVERGED * scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::AxisFilter;
    use crate::rng::SplitMix64;

    /// The cost as the filter of the Estimate stage computes it, late measurements replayed
    /// (and the filter started afresh after a gap longer than the latency).
    fn replayed(
        model: &AxisModel,
        log: &AxisLog,
        period_s: f64,
        latency: usize,
        t: &FilterTuning,
    ) -> f64 {
        let discrete = model.discretise(period_s, Discretisation::ZeroOrderHold);
        let y0 = log.y.iter().flatten().next().copied().unwrap_or(0.0);
        let mut filter = AxisFilter::new(discrete, *t, y0, latency);
        let (mut sum, mut n) = (0.0, 0usize);
        let (mut since_start, mut unmeasured) = (0usize, 0usize);
        for (k, (&u, z)) in log.u.iter().zip(&log.y).enumerate() {
            match z {
                Some(z) if k >= latency => {
                    if unmeasured > latency + 1 {
                        filter = AxisFilter::new(discrete, *t, *z, latency);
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
        sum / n as f64
    }

    /// A log of `model` driven by random steps, measured with noise, `latency` ticks late.
    fn simulated_log(model: &AxisModel, latency: usize, seed: u64, gap: bool) -> AxisLog {
        let period = 0.02;
        let m = model.discretise(period, Discretisation::ZeroOrderHold);
        let mut rng = SplitMix64::new(seed);
        let mut x = State::from([0.1, 0.0, 0.0, 0.0, 0.002]);
        let (mut u, mut y, mut states) = (Vec::new(), Vec::new(), Vec::new());
        let mut command = 0.0;
        for k in 0..1500 {
            if k % 40 == 0 {
                command = 0.03 * (2.0 * rng.u01() - 1.0);
            }
            states.push(x[0]);
            u.push(command);
            x = m.step(&x, command);
        }
        for k in 0..1500 {
            // Three frames in five ticks (a 30 fps camera, a 50 Hz loop), and with `gap` a
            // ball off the board for 30 ticks.
            let off = gap && (700..730).contains(&k);
            let seen = k >= latency && k % 5 != 1 && k % 5 != 3 && !off;
            y.push(seen.then(|| states[k - latency] + 3e-4 * rng.gauss()));
        }
        AxisLog { u, y }
    }

    #[test]
    fn the_fast_cost_is_the_replaying_filters() {
        let truth = AxisModel {
            backlash_rad: 0.004,
            input_delay_s: 0.013,
            ..AxisModel::default()
        };
        let tuning = FilterTuning {
            gate_sigmas: 1e6,
            ..FilterTuning::default()
        };
        for (latency, gap) in [(0, false), (1, false), (3, false), (0, true), (2, true)] {
            let log = simulated_log(&truth, latency, 7 + latency as u64, gap);
            // After a long gap both start afresh; the replaying filter's first measurement
            // then lands a latency early, which the fast one does not copy.
            let tolerance = if gap && latency > 0 { 1e-2 } else { 1e-6 };
            for model in [
                truth,
                AxisModel {
                    a: 40.0,
                    bk: 800.0,
                    ..truth
                },
            ] {
                let fast = prediction_cost(&model, &log, 0.02, latency, &tuning);
                let slow = replayed(&model, &log, 0.02, latency, &tuning);
                assert!(
                    (fast - slow).abs() <= tolerance * slow,
                    "latency {latency}: {fast} vs {slow}"
                );
            }
        }
    }
}
