//! Data for identification from the simulated board: a gentle PD hold that wanders slowly over
//! the middle of the plate, plus a multisine on each axis, recorded through the simulated
//! sensor or a camera and the vision pipeline ([`BoardSensor`]). The wandering spreads the data
//! over the surface, so that no one dent's slope biases the servo's parameters (held at one
//! spot, a dent there biased them by up to 25 %).

use crate::level::Level;
use crate::rng::SplitMix64;
use crate::sim::{BoardSim, RunStatus, SensingConfig, SimConfig, SimError, SimSensor};

use super::sysid::{AxisLog, SysidLog};

/// What an excitation run sees the ball through: the simulated sensor, or a camera and the
/// vision pipeline (whose noise the identified measurement noise should be).
pub trait BoardSensor {
    /// This tick's measurement of the ball on `board`, if any.
    fn sense(&mut self, board: &BoardSim) -> Option<[f64; 2]>;
}

impl BoardSensor for SimSensor {
    fn sense(&mut self, board: &BoardSim) -> Option<[f64; 2]> {
        if board.status() == RunStatus::Rolling {
            self.observe(board)
        } else {
            self.measure(None)
        }
    }
}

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

/// Runs the simulated board (its plate, [`plate_of`]) for `seconds` with excitation, seen
/// through the simulated sensor; the ball is re-placed at the centre whenever a run ends.
/// Returns the log (what a real recording would hold).
pub fn excitation_run(
    level: &Level,
    sim_config: SimConfig,
    sensing: SensingConfig,
    loop_hz: f64,
    seconds: f64,
    seed: u64,
) -> Result<SysidLog, SimError> {
    let mut sensor = SimSensor::new(SensingConfig { seed, ..sensing });
    let excitation = Excitation {
        loop_hz,
        seconds,
        seed,
        latency_ticks: sensing.latency_ticks,
    };
    excitation_run_through(level, sim_config, &mut sensor, excitation)
}

/// How long and how an excitation run plays, and the sensor's latency it is logged with.
#[derive(Debug, Clone, Copy)]
pub struct Excitation {
    pub loop_hz: f64,
    pub seconds: f64,
    pub seed: u64,
    pub latency_ticks: usize,
}

/// [`excitation_run`] seen through any sensor of the plate (`sensor` must look at
/// [`plate_of`]`(level)`).
pub fn excitation_run_through(
    level: &Level,
    sim_config: SimConfig,
    sensor: &mut dyn BoardSensor,
    excitation: Excitation,
) -> Result<SysidLog, SimError> {
    let Excitation {
        loop_hz,
        seconds,
        seed,
        latency_ticks,
    } = excitation;
    let plate = plate_of(level);
    let mut sim = BoardSim::new(&plate, sim_config)?;
    let mut rng = SplitMix64::new(seed ^ 0x5EED);
    let phases: Vec<[f64; 2]> = FREQUENCIES
        .iter()
        .map(|_| [rng.u01(), rng.u01()].map(|p| p * std::f64::consts::TAU))
        .collect();
    let centre = [level.surface[0] / 2.0, level.surface[1] / 2.0];
    sim.place_ball(centre, [0.0, 0.0]);
    let period = 1.0 / loop_hz;
    let ticks = (seconds * loop_hz).round() as usize;
    let mut log = SysidLog {
        period_s: period,
        latency_ticks,
        outer: AxisLog::default(),
        inner: AxisLog::default(),
    };
    let mut recent: Vec<[f64; 2]> = Vec::new();
    for k in 0..ticks {
        let z = sensor.sense(&sim);
        // PD on the measurements keeps the ball near the target (velocity over three ticks).
        if let Some(z) = z {
            recent.push(z);
        }
        let t = k as f64 * period;
        let target: [f64; 2] = std::array::from_fn(|axis| {
            let sweep = (std::f64::consts::TAU * t / WANDER_PERIODS_S[axis]).sin();
            centre[axis] + WANDER_SHARE * level.surface[axis] * sweep
        });
        let mut u = [0.0; 2];
        for axis in 0..2 {
            let hold = match (recent.len(), recent.last()) {
                (n, Some(last)) if n > 3 => {
                    let v = (last[axis] - recent[n - 4][axis]) / (3.0 * period);
                    -HOLD_GAIN * (last[axis] - target[axis]) - HOLD_DAMPING * v
                }
                _ => 0.0,
            };
            let multisine: f64 = FREQUENCIES
                .iter()
                .zip(&phases)
                .map(|(f, p)| amplitude(*f) * (std::f64::consts::TAU * f * t + p[axis]).sin())
                .sum();
            u[axis] = (hold + multisine).clamp(-0.1, 0.1);
        }
        log.outer.u.push(u[0]);
        log.inner.u.push(u[1]);
        log.outer.y.push(z.map(|p| p[0]));
        log.inner.y.push(z.map(|p| p[1]));
        sim.advance(u, period);
        if sim.status() != RunStatus::Rolling {
            sim.reset();
            sim.place_ball(centre, [0.0, 0.0]);
            recent.clear();
        }
    }
    Ok(log)
}

/// Amplitude (rad) of one multisine component: more near the servo's corner, where its
/// dynamics show, while the summed tilt rate stays well under the servo's limit.
fn amplitude(f: f64) -> f64 {
    // Summed over 2.1–8 Hz the worst-case rate is about 2.5 rad/s, under the 3 rad/s limit.
    if f < 2.0 { 0.006 } else { 0.021 }
}

/// The estimator's model identified on a board as a person would find it: an excitation run of
/// `seconds` (its own `seed`) through the board's sensing, each axis identified by
/// [`identify_axis`] from a start far from any servo, and the measurement noise taken as the
/// identified model's one-step prediction error (an upper bound: it holds the process noise
/// too). What `eval`, `train` and `play` use unless given a model file.
pub fn identify_board(
    level: &Level,
    sim_config: SimConfig,
    sensing: SensingConfig,
    seconds: f64,
    seed: u64,
) -> anyhow::Result<crate::estimation::EstimatorModel> {
    let log = excitation_run(level, sim_config, sensing, 50.0, seconds, seed)?;
    model_from_log(&log)
}

/// [`identify_board`] seen through any sensor of the plate, e.g. the camera and the vision
/// pipeline a session will run with: the measurement noise is then the pipeline's.
pub fn identify_board_through(
    level: &Level,
    sim_config: SimConfig,
    sensor: &mut dyn BoardSensor,
    excitation: Excitation,
) -> anyhow::Result<crate::estimation::EstimatorModel> {
    let log = excitation_run_through(level, sim_config, sensor, excitation)?;
    model_from_log(&log)
}

fn model_from_log(log: &SysidLog) -> anyhow::Result<crate::estimation::EstimatorModel> {
    let (outer, inner) = super::sysid::identify_both(log)?;
    Ok(super::sysid::estimator_from(
        &outer,
        &inner,
        log.latency_ticks,
    ))
}

/// One line on an identified model, as the commands print it before their runs.
pub fn describe(model: &crate::estimation::EstimatorModel) -> String {
    let (o, i) = (&model.outer, &model.inner);
    format!(
        "estimator: identified (a={:.1}/{:.1} 1/s, bK={:.0}/{:.0} 1/s², K₂={:.3}/{:.3}, delay {:.1}/{:.1} ms, play {:.1}/{:.1} mrad outer/inner, latency {} ticks, σ {:.2} mm)",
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
