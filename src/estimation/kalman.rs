//! A Kalman filter for one axis on the discrete ball + servo model, with the control signal as
//! input: predict every tick, update when a measurement arrives (possibly late by whole ticks),
//! Mahalanobis gating of outliers, Joseph-form covariance update kept symmetric.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::model::{DiscreteModel, Matrix5, State};

/// Noise and gating settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilterTuning {
    /// Standard deviation of the measured position, metres.
    pub measurement_sigma: f64,
    /// Unmodelled ball acceleration (white, per tick), m/s².
    pub ball_accel_sigma: f64,
    /// Unmodelled servo acceleration, rad/s².
    pub servo_accel_sigma: f64,
    /// Random walk of the tilt offset per second, rad/√s.
    pub offset_walk: f64,
    /// Innovations beyond this many standard deviations are rejected as outliers.
    pub gate_sigmas: f64,
    /// Ticks without an accepted measurement after which the estimate is stale.
    pub stale_after: u32,
}

impl Default for FilterTuning {
    fn default() -> Self {
        FilterTuning {
            measurement_sigma: 0.0005,
            ball_accel_sigma: 0.05,
            servo_accel_sigma: 2.0,
            offset_walk: 0.002,
            gate_sigmas: 4.0,
            stale_after: 10,
        }
    }
}

/// What became of a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasurementOutcome {
    Accepted,
    /// Rejected by the gate (an outlier).
    Gated,
    /// Beyond the gate again and again: taken as the ball's position, its velocity forgotten.
    Reacquired,
    /// Older than the filter's memory.
    TooLate,
    /// Not finite: ignored.
    Invalid,
}

impl MeasurementOutcome {
    /// Whether the measurement went into the estimate.
    pub fn is_used(self) -> bool {
        matches!(
            self,
            MeasurementOutcome::Accepted | MeasurementOutcome::Reacquired
        )
    }
}

/// Gated measurements in a row after which the filter takes the next as the ball's position:
/// an outlier of the camera lasts a frame, but a ball that hit a wall or was nudged stays
/// where the model does not expect it, and a filter that gated it forever would never find it
/// again (seen on the realistic board: a ball bouncing off the border, the estimate 10 cm
/// behind and the run lost).
const GATED_BEFORE_REACQUIRING: u32 = 3;
/// Velocity uncertainty after reacquiring, m/s (a ball rolls at most about this fast).
const REACQUIRED_VELOCITY_SIGMA: f64 = 0.3;

#[derive(Debug, Clone, Copy)]
struct Snapshot {
    tick: u64,
    x: State,
    p: Matrix5,
    /// What the commands added from this tick to the next (Γ u, delays included).
    input: State,
    /// The plate's offset from the horn at this tick, radians (within the play).
    play: f64,
}

/// The filter of one axis.
#[derive(Debug, Clone)]
pub struct AxisFilter {
    model: DiscreteModel,
    tuning: FilterTuning,
    q: Matrix5,
    x: State,
    p: Matrix5,
    tick: u64,
    history: VecDeque<Snapshot>,
    /// The last commands, newest last (for the model's input delay).
    commands: VecDeque<f64>,
    /// The plate's offset from the horn (the servo state), radians: where it stands in the play.
    play: f64,
    max_latency: usize,
    since_accepted: u32,
    /// Measurements gated one after another.
    gated_in_a_row: u32,
    last_innovation: Option<f64>,
    /// The innovation's predicted variance at that update.
    last_innovation_variance: f64,
}

impl AxisFilter {
    /// A filter starting at position `y0` at rest, servo level, offset unknown.
    pub fn new(
        model: DiscreteModel,
        tuning: FilterTuning,
        y0: f64,
        max_latency: usize,
    ) -> AxisFilter {
        let q = process_noise(model.period_s, &tuning);
        let p = initial_covariance(&tuning);
        AxisFilter {
            model,
            tuning,
            q,
            x: State::from([y0, 0.0, 0.0, 0.0, 0.0]),
            p,
            tick: 0,
            history: VecDeque::new(),
            commands: VecDeque::new(),
            play: 0.0,
            max_latency,
            since_accepted: 0,
            gated_in_a_row: 0,
            last_innovation: None,
            last_innovation_variance: tuning.measurement_sigma.powi(2),
        }
    }

    pub fn state(&self) -> &State {
        &self.x
    }

    pub fn covariance(&self) -> &Matrix5 {
        &self.p
    }

    /// No measurement accepted for `stale_after` ticks.
    pub fn is_stale(&self) -> bool {
        self.since_accepted >= self.tuning.stale_after
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The plate's tilt as the filter sees it: the horn's angle plus its place in the play.
    pub fn plate_angle(&self) -> f64 {
        self.x[2] + self.play
    }

    /// Advances one tick with the command `u` that was applied over it.
    pub fn predict(&mut self, u: f64) {
        let u = if u.is_finite() { u } else { 0.0 };
        let n = self.model.delay_ticks;
        self.commands.push_back(u);
        while self.commands.len() > n + 2 {
            self.commands.pop_front();
        }
        // Before the filter has seen enough commands, the board was level.
        let ago = |k: usize| {
            let len = self.commands.len();
            if k < len {
                self.commands[len - 1 - k]
            } else {
                0.0
            }
        };
        let input = self.model.input(ago(n), ago(n + 1));
        self.history.push_back(Snapshot {
            tick: self.tick,
            x: self.x,
            p: self.p,
            input,
            play: self.play,
        });
        while self.history.len() > self.max_latency + 1 {
            self.history.pop_front();
        }
        let (x, p, play) = self.propagate(&self.x, &self.p, &input, self.play);
        self.x = x;
        self.p = p;
        self.play = play;
        self.tick += 1;
        self.since_accepted = self.since_accepted.saturating_add(1);
    }

    /// One tick on from (x, p) with the plate `play` off the horn: the new state, covariance
    /// and play. The play is a known input to the ball (its mean over the tick), not a state.
    fn propagate(&self, x: &State, p: &Matrix5, input: &State, play: f64) -> (State, Matrix5, f64) {
        let phi = &self.model.phi;
        let mut next = phi * x + input;
        let mut next_play = 0.0;
        if self.model.backlash > 0.0 {
            next_play = self.model.take_up_play(play, next[2] - x[2]);
            next += self.model.gamma_play * (0.5 * (play + next_play));
        }
        (
            next,
            symmetric(phi * p * phi.transpose() + self.q),
            next_play,
        )
    }

    /// Replaces the ball's position and velocity by what `f` makes of them (an obstacle the
    /// model does not know); the covariance stays, which errs on the cautious side.
    pub fn constrain_ball(&mut self, f: impl Fn(f64, f64) -> (f64, f64)) {
        let (y, v) = f(self.x[0], self.x[1]);
        if y.is_finite() && v.is_finite() {
            self.x[0] = y;
            self.x[1] = v;
        }
    }

    /// A measured position `z` of the ball at tick `tick` (≤ the current tick).
    pub fn update(&mut self, z: f64, tick: u64) -> MeasurementOutcome {
        if !z.is_finite() {
            return MeasurementOutcome::Invalid;
        }
        if tick == self.tick {
            let (x0, p0) = (self.x, self.p);
            let (x, p, outcome) = self.correct(&x0, &p0, z);
            self.x = x;
            self.p = p;
            if outcome.is_used() {
                self.since_accepted = 0;
            }
            return outcome;
        }
        // A late measurement: correct the state it belongs to, then replay the commands since.
        let Some(at) = self.history.iter().position(|s| s.tick == tick) else {
            return MeasurementOutcome::TooLate;
        };
        let s = self.history[at];
        let (mut x, mut p, outcome) = self.correct(&s.x, &s.p, z);
        if !outcome.is_used() {
            return outcome;
        }
        let mut play = s.play;
        for k in at..self.history.len() {
            let input = self.history[k].input;
            self.history[k].x = x;
            self.history[k].p = p;
            self.history[k].play = play;
            (x, p, play) = self.propagate(&x, &p, &input, play);
        }
        self.x = x;
        self.p = p;
        self.play = play;
        self.since_accepted = 0;
        outcome
    }

    /// The innovation (measured minus predicted position) of the last update that got that far.
    pub fn last_innovation(&self) -> Option<f64> {
        self.last_innovation
    }

    /// The variance the filter predicted for that innovation.
    pub fn last_innovation_variance(&self) -> f64 {
        self.last_innovation_variance
    }

    /// Forgets the last innovation (so a caller can tell whether the next update produced one).
    pub fn clear_innovation(&mut self) {
        self.last_innovation = None;
    }

    fn correct(&mut self, x: &State, p: &Matrix5, z: f64) -> (State, Matrix5, MeasurementOutcome) {
        let r = self.tuning.measurement_sigma.powi(2);
        let innovation = z - x[0];
        self.last_innovation = Some(innovation);
        let s = p[(0, 0)] + r;
        self.last_innovation_variance = s;
        if innovation * innovation > self.tuning.gate_sigmas.powi(2) * s {
            self.gated_in_a_row += 1;
            if self.gated_in_a_row < GATED_BEFORE_REACQUIRING {
                return (*x, *p, MeasurementOutcome::Gated);
            }
            self.gated_in_a_row = 0;
            let mut x = *x;
            let mut p = *p;
            x[0] = z;
            for k in 0..5 {
                for row in [0, 1] {
                    p[(row, k)] = 0.0;
                    p[(k, row)] = 0.0;
                }
            }
            p[(0, 0)] = r;
            p[(1, 1)] = REACQUIRED_VELOCITY_SIGMA.powi(2);
            return (x, p, MeasurementOutcome::Reacquired);
        }
        self.gated_in_a_row = 0;
        let k: State = p.column(0) / s;
        let mut i_kh = Matrix5::identity();
        for row in 0..5 {
            i_kh[(row, 0)] -= k[row];
        }
        let p = i_kh * p * i_kh.transpose() + k * k.transpose() * r;
        (
            x + k * innovation,
            symmetric(p),
            MeasurementOutcome::Accepted,
        )
    }

    /// Normalised estimation error squared of `truth` against the estimate of the states given.
    pub fn nees(&self, truth: &[f64], states: &[usize]) -> f64 {
        let n = states.len();
        let mut e = nalgebra::DVector::zeros(n);
        let mut p = nalgebra::DMatrix::zeros(n, n);
        for (i, &a) in states.iter().enumerate() {
            e[i] = truth[i] - self.x[a];
            for (j, &b) in states.iter().enumerate() {
                p[(i, j)] = self.p[(a, b)];
            }
        }
        match p.try_inverse() {
            Some(inv) => (e.transpose() * inv * &e)[(0, 0)],
            None => f64::INFINITY,
        }
    }
}

/// The process noise over a tick of `t` seconds: accelerations held over a tick enter position
/// and velocity as T²/2, T; the offset walks.
pub(super) fn process_noise(t: f64, tuning: &FilterTuning) -> Matrix5 {
    let mut q = Matrix5::zeros();
    let mut add = |i: usize, j: usize, s: f64| {
        let g = [t * t / 2.0, t];
        for (a, ga) in g.iter().enumerate() {
            for (b, gb) in g.iter().enumerate() {
                q[(i + a, j + b)] += ga * gb * s * s;
            }
        }
    };
    add(0, 0, tuning.ball_accel_sigma);
    add(2, 2, tuning.servo_accel_sigma);
    q[(4, 4)] = tuning.offset_walk * tuning.offset_walk * t;
    q
}

/// The covariance a filter starts with: position from its first measurement, the rest unknown
/// within a rolling ball's and a servo's range.
pub(super) fn initial_covariance(tuning: &FilterTuning) -> Matrix5 {
    Matrix5::from_diagonal(&State::from([
        tuning.measurement_sigma.powi(2) * 4.0,
        0.05f64.powi(2),
        0.02f64.powi(2),
        0.5f64.powi(2),
        0.02f64.powi(2),
    ]))
}

pub(super) fn symmetric(p: Matrix5) -> Matrix5 {
    (p + p.transpose()) * 0.5
}
