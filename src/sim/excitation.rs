//! The excitation run on the simulated board: the estimator's excitation signal drives the
//! board (its plate) and a sensor of it records the log that identification reads, as a real
//! recording would hold it.

use crate::estimation::EstimatorModel;
use crate::estimation::excitation::{Excitation, ExcitationSignal, identified_model, plate_of};
use crate::estimation::sysid::{AxisLog, SysidError, SysidLog};
use crate::level::Level;

use super::{BoardSim, RunStatus, SensingConfig, SimConfig, SimError, SimSensor};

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

/// Why a board could not be identified.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Sysid(#[from] SysidError),
}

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
    let mut signal = ExcitationSignal::new(level, seed, loop_hz);
    let centre = signal.centre();
    sim.place_ball(centre, [0.0, 0.0]);
    let period = signal.period_s();
    let ticks = (seconds * loop_hz).round() as usize;
    let mut log = SysidLog {
        period_s: period,
        latency_ticks,
        outer: AxisLog::default(),
        inner: AxisLog::default(),
    };
    for k in 0..ticks {
        let z = sensor.sense(&sim);
        let u = signal.command(k, z);
        log.outer.u.push(u[0]);
        log.inner.u.push(u[1]);
        log.outer.y.push(z.map(|p| p[0]));
        log.inner.y.push(z.map(|p| p[1]));
        sim.advance(u, period);
        if sim.status() != RunStatus::Rolling {
            sim.reset();
            sim.place_ball(centre, [0.0, 0.0]);
            signal.restart();
        }
    }
    Ok(log)
}

/// The estimator's model identified on a board as a person would find it: an excitation run of
/// `seconds` (its own `seed`) through the board's sensing, identified by
/// [`identified_model`]. What `eval`, `train` and `play` use unless given a model file.
pub fn identify_board(
    level: &Level,
    sim_config: SimConfig,
    sensing: SensingConfig,
    seconds: f64,
    seed: u64,
) -> Result<EstimatorModel, IdentifyError> {
    let log = excitation_run(level, sim_config, sensing, 50.0, seconds, seed)?;
    Ok(identified_model(&log)?)
}

/// [`identify_board`] seen through any sensor of the plate, e.g. the camera and the vision
/// pipeline a session will run with: the measurement noise is then the pipeline's.
pub fn identify_board_through(
    level: &Level,
    sim_config: SimConfig,
    sensor: &mut dyn BoardSensor,
    excitation: Excitation,
) -> Result<EstimatorModel, IdentifyError> {
    let log = excitation_run_through(level, sim_config, sensor, excitation)?;
    Ok(identified_model(&log)?)
}
