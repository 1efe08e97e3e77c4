//! The excitation run on the simulated board: the estimator's excitation signal drives the
//! board (its plate) and a sensor of it records the log that identification reads, as a real
//! recording would hold it.

use crate::estimation::AxisModel;
use crate::estimation::EstimatorModel;
use crate::estimation::excitation::{Excitation, ExcitationSignal, identified_model, plate_of};
use crate::estimation::sysid::{AxisLog, Identified, SysidError, SysidLog};
use crate::level::Level;

use super::{BoardSim, RunStatus, SensingConfig, SimConfig, SimError, SimSensor};

/// What an excitation run sees the ball through: the simulated sensor, or a camera and the
/// vision pipeline (whose noise the identified measurement noise should be).
pub trait BoardSensor {
    /// This tick's measurement of the ball on `board`, if any.
    fn sense(&mut self, board: &BoardSim) -> Option<[f64; 2]>;
    /// Ticks between the ball it sees and its report of it, as it stamps its measurements (a
    /// camera its frames); the identification's log is kept with it, nobody else's.
    fn lag_ticks(&self) -> usize;
}

impl BoardSensor for SimSensor {
    fn lag_ticks(&self) -> usize {
        self.config().latency_ticks
    }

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
    } = excitation;
    let latency_ticks = sensor.lag_ticks();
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

/// The identified axes against the simulated board's truth `truth` (`None`: a board whose truth
/// nobody knows), a line each: the parameters, the delay, the ball's gain and the one-step
/// prediction errors.
pub fn identification_report(
    log: &SysidLog,
    [outer, inner]: [&Identified; 2],
    truth: Option<&SimConfig>,
) -> Vec<String> {
    let mut lines = vec![
        format!(
            "{} ticks at {:.0} Hz, latency {} ticks",
            log.outer.u.len(),
            1.0 / log.period_s,
            log.latency_ticks
        ),
        format!(
            "{:<22} {:>10} {:>10} {:>10} {:>8} {:>8}",
            "parameter", "true", "outer", "inner", "err out", "err in"
        ),
    ];
    let tau = |m: &AxisModel| m.a / m.bk;
    let (o, i) = (&outer.model, &inner.model);
    let true_of = |f: fn(&SimConfig) -> f64| truth.map(f);
    let rows: [(&str, Option<f64>, f64, f64); 6] = [
        (
            "servo lag a/bK (s)",
            true_of(|t| t.servo.a / (t.servo.b * t.servo.k)),
            tau(o),
            tau(i),
        ),
        ("a (1/s)", true_of(|t| t.servo.a), o.a, i.a),
        ("bK (1/s²)", true_of(|t| t.servo.b * t.servo.k), o.bk, i.bk),
        ("K₂", true_of(|t| t.servo.k2), o.k2, i.k2),
        (
            "backlash (rad)",
            true_of(|t| t.imperfections.backlash_rad),
            o.backlash_rad,
            i.backlash_rad,
        ),
        ("d (1/s)", truth.map(|_| 0.0), o.d, i.d),
    ];
    for (name, t, o, i) in rows {
        lines.push(match t {
            Some(t) if t != 0.0 => format!(
                "{name:<22} {t:>10.4} {o:>10.4} {i:>10.4} {:>7.1}% {:>7.1}%",
                100.0 * (o - t) / t,
                100.0 * (i - t) / t
            ),
            Some(t) => format!(
                "{name:<22} {t:>10.4} {o:>10.4} {i:>10.4} {:>8} {:>8}",
                "(abs)", "(abs)"
            ),
            None => format!("{name:<22} {:>10} {o:>10.4} {i:>10.4}", "-"),
        });
    }
    // The delay has no single true value on the realistic board (pulse phase, exposure).
    lines.push(format!(
        "{:<22} {:>10} {:>10.4} {:>10.4}",
        "input delay (s)", "-", o.input_delay_s, i.input_delay_s
    ));
    lines.push(format!(
        "{:<22} {:>10.4} {:>10.4} {:>10.4}   (5/7·g, fixed by physics)",
        "c (m/s² per rad)", o.c, o.c, i.c
    ));
    if truth.is_some() {
        lines.push(
            "(d is viscous damping; the simulated board has none, only Coulomb rolling \
             resistance, which d absorbs)"
                .into(),
        );
    }
    lines.push(format!(
        "RMS one-step prediction error: outer {:.3} mm, inner {:.3} mm",
        outer.rms_prediction_error * 1e3,
        inner.rms_prediction_error * 1e3
    ));
    lines
}
