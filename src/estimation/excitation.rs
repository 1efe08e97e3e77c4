//! The excitation that identification data are recorded under: a gentle PD hold toward a
//! target that wanders slowly over the middle of the plate, plus a multisine on each axis. The
//! wandering spreads the data over the surface, so that no one dent's slope biases the servo's
//! parameters (held at one spot, a dent there biased them by up to 25 %). Plain Rust, of
//! measurements in and commands out: the board it drives is another room's (the simulated
//! board's run is `sim::excitation`).

use crate::level::Level;
use crate::rng::SplitMix64;

use super::EstimatorModel;
use super::sysid::{SysidError, SysidLog, estimator_from, identify_both};

/// The level as the excitation run plays it: the plate, without the maze's walls and holes. The
/// servos and the ball are the same, but a ball stopped by walls breaks the fit
/// (docs/tuning.md#plate_of).
pub fn plate_of(level: &Level) -> Level {
    Level {
        walls: Vec::new(),
        holes: Vec::new(),
        ..level.clone()
    }
}

/// PD gains of the hold, rad/m and rad·s/m.
const HOLD_GAIN: f64 = 1.0;
const HOLD_DAMPING: f64 = 0.5;

/// Share of the plate's size either side of the centre that the hold's target wanders over,
/// and the periods of its two axes' sweeps, seconds (incommensurate: a Lissajous figure).
/// 0.2 rather than 0.3, at which the ball rolled off the flat plate about once in 90 s.
const WANDER_SHARE: f64 = 0.2;
const WANDER_PERIODS_S: [f64; 2] = [37.0, 23.0];

/// Frequencies (Hz) of the multisine: from the ball's slow drift to past the servo's corner.
const FREQUENCIES: [f64; 7] = [0.3, 0.7, 1.3, 2.1, 3.4, 5.5, 8.0];

/// How long and how an excitation run plays (the measurements' lag is the sensor's to tell).
#[derive(Debug, Clone, Copy)]
pub struct Excitation {
    pub loop_hz: f64,
    pub seconds: f64,
    pub seed: u64,
}

/// The excitation's commands, tick by tick, from the measurements of the ball.
#[derive(Debug, Clone)]
pub struct ExcitationSignal {
    phases: Vec<[f64; 2]>,
    centre: [f64; 2],
    surface: [f64; 2],
    period: f64,
    /// The measurements since the ball was last put at the centre.
    recent: Vec<[f64; 2]>,
}

impl ExcitationSignal {
    /// The signal of `seed` on `level`'s plate at `loop_hz`.
    pub fn new(level: &Level, seed: u64, loop_hz: f64) -> ExcitationSignal {
        let mut rng = SplitMix64::new(seed ^ 0x5EED);
        let phases: Vec<[f64; 2]> = FREQUENCIES
            .iter()
            .map(|_| [rng.u01(), rng.u01()].map(|p| p * std::f64::consts::TAU))
            .collect();
        ExcitationSignal {
            phases,
            centre: [level.surface[0] / 2.0, level.surface[1] / 2.0],
            surface: level.surface,
            period: 1.0 / loop_hz,
            recent: Vec::new(),
        }
    }

    /// Where the ball is put at the start and after it left the plate.
    pub fn centre(&self) -> [f64; 2] {
        self.centre
    }

    /// Seconds between ticks.
    pub fn period_s(&self) -> f64 {
        self.period
    }

    /// The command of tick `k`, radians per axis, given this tick's measurement `z`.
    pub fn command(&mut self, k: usize, z: Option<[f64; 2]>) -> [f64; 2] {
        // PD on the measurements keeps the ball near the target (velocity over three ticks).
        if let Some(z) = z {
            self.recent.push(z);
        }
        let t = k as f64 * self.period;
        let target: [f64; 2] = std::array::from_fn(|axis| {
            let sweep = (std::f64::consts::TAU * t / WANDER_PERIODS_S[axis]).sin();
            self.centre[axis] + WANDER_SHARE * self.surface[axis] * sweep
        });
        let recent = &self.recent;
        let mut u = [0.0; 2];
        for axis in 0..2 {
            let hold = match (recent.len(), recent.last()) {
                (n, Some(last)) if n > 3 => {
                    let v = (last[axis] - recent[n - 4][axis]) / (3.0 * self.period);
                    -HOLD_GAIN * (last[axis] - target[axis]) - HOLD_DAMPING * v
                }
                _ => 0.0,
            };
            let multisine: f64 = FREQUENCIES
                .iter()
                .zip(&self.phases)
                .map(|(f, p)| amplitude(*f) * (std::f64::consts::TAU * f * t + p[axis]).sin())
                .sum();
            u[axis] = (hold + multisine).clamp(-0.1, 0.1);
        }
        u
    }

    /// The ball was put back at the centre: the hold forgets where it was.
    pub fn restart(&mut self) {
        self.recent.clear();
    }
}

/// Amplitude (rad) of one multisine component: more near the servo's corner, where its
/// dynamics show, while the summed tilt rate stays well under the servo's limit.
fn amplitude(f: f64) -> f64 {
    // Summed over 2.1–8 Hz the worst-case rate is about 2.5 rad/s, under the 3 rad/s limit.
    if f < 2.0 { 0.006 } else { 0.021 }
}

/// The estimator's model from an excitation log: each axis identified by `identify_both` from
/// a start far from any servo, and the measurement noise taken as the identified model's
/// one-step prediction error (an upper bound: it holds the process noise too).
pub fn identified_model(log: &SysidLog) -> Result<EstimatorModel, SysidError> {
    Ok(estimator_from(&identify_both(log)?))
}

/// One line on an identified model, as the commands print it before their runs.
pub fn describe(model: &EstimatorModel) -> String {
    let (o, i) = (&model.outer, &model.inner);
    format!(
        "estimator: identified (a={:.1}/{:.1} 1/s, bK={:.0}/{:.0} 1/s², K₂={:.3}/{:.3}, delay {:.1}/{:.1} ms, play {:.1}/{:.1} mrad outer/inner, latency {} ticks beyond the stamps, σ {:.2} mm)",
        o.a,
        i.a,
        o.bk,
        i.bk,
        o.k2,
        i.k2,
        o.input_delay_s * 1e3,
        i.input_delay_s * 1e3,
        o.backlash_rad * 1e3,
        i.backlash_rad * 1e3,
        model.latency_ticks,
        model.tuning.measurement_sigma * 1e3
    )
}
