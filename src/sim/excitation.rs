//! The excitation run on the simulated board: the estimator's excitation signal drives the
//! board (its plate) and a sensor of it records the log that identification reads, as a real
//! recording would hold it.

use crate::estimation::AxisModel;
use crate::estimation::EstimatorModel;
use crate::estimation::excitation::{Excitation, ExcitationSignal, identified_model, plate_of};
use crate::estimation::sysid::{AxisLog, IdentifiedBoard, SysidError, SysidLog};
use crate::level::Level;

use super::{BoardSim, DrawnBoard, RunStatus, SensingConfig, SimConfig, SimError, SimSensor};

/// What an excitation run sees the ball through: the simulated sensor, or a camera and the
/// vision pipeline (whose noise the identified measurement noise should be).
pub trait BoardSensor {
    /// This tick's measurement of the ball on `board`, if any.
    fn sense(&mut self, board: &BoardSim) -> Option<[f64; 2]>;
    /// Ticks between the ball it sees and its last report of it, as its stamp gives it (a
    /// camera's frames; 0 for a sensor that stamps nothing): the log holds each measurement at
    /// its stamped tick, and the identification finds the rest.
    fn lag_ticks(&self) -> usize;
}

impl BoardSensor for SimSensor {
    /// It stamps nothing: its latency is for the identification to find.
    fn lag_ticks(&self) -> usize {
        0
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
    let plate = plate_of(level);
    let mut sim = BoardSim::new(&plate, sim_config)?;
    let mut signal = ExcitationSignal::new(level, seed, loop_hz);
    let centre = signal.centre();
    sim.place_ball(centre, [0.0, 0.0]);
    let period = signal.period_s();
    let ticks = (seconds * loop_hz).round() as usize;
    let mut log = SysidLog {
        period_s: period,
        stamped_lag_ticks: 0,
        outer: AxisLog::default(),
        inner: AxisLog::default(),
    };
    for k in 0..ticks {
        let z = sensor.sense(&sim);
        let u = signal.command(k, z);
        log.outer.u.push(u[0]);
        log.inner.u.push(u[1]);
        log.outer.y.push(None);
        log.inner.y.push(None);
        // Each measurement at the tick its stamp gives.
        if let (Some(p), Some(at)) = (z, k.checked_sub(sensor.lag_ticks())) {
            log.outer.y[at] = Some(p[0]);
            log.inner.y[at] = Some(p[1]);
        }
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
    board: &IdentifiedBoard,
    truth: Option<&DrawnBoard>,
) -> Vec<String> {
    let IdentifiedBoard {
        outer,
        inner,
        latency_ticks,
        strays,
    } = board;
    let mut lines = vec![
        format!(
            "{} ticks at {:.0} Hz, stamped lag {} ticks, identified latency {} ticks beyond it, \
             {strays} measurements left out as stray tracks",
            log.outer.u.len(),
            1.0 / log.period_s,
            log.stamped_lag_ticks,
            latency_ticks
        ),
        format!(
            "{:<18} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8}",
            "parameter", "true out", "true in", "outer", "inner", "err out", "err in"
        ),
    ];
    let tau = |m: &AxisModel| m.a / m.bk;
    let (o, i) = (&outer.model, &inner.model);
    let true_of = |f: &dyn Fn(&DrawnBoard, usize) -> f64| truth.map(|t| [f(t, 0), f(t, 1)]);
    let rows: [(&str, Option<[f64; 2]>, f64, f64); 6] = [
        (
            "servo lag a/bK (s)",
            true_of(&|t, k| t.servos[k].a / (t.servos[k].b * t.servos[k].k)),
            tau(o),
            tau(i),
        ),
        ("a (1/s)", true_of(&|t, k| t.servos[k].a), o.a, i.a),
        (
            "bK (1/s²)",
            true_of(&|t, k| t.servos[k].b * t.servos[k].k),
            o.bk,
            i.bk,
        ),
        ("K₂", true_of(&|t, k| t.servos[k].k2), o.k2, i.k2),
        (
            "backlash (rad)",
            true_of(&|t, k| t.backlash_rad[k]),
            o.backlash_rad,
            i.backlash_rad,
        ),
        ("d (1/s)", truth.map(|_| [0.0; 2]), o.d, i.d),
    ];
    let err = |t: f64, v: f64| {
        if t == 0.0 {
            format!("{:>8}", "(abs)")
        } else {
            format!("{:>7.1}%", 100.0 * (v - t) / t)
        }
    };
    for (name, t, o, i) in rows {
        lines.push(match t {
            Some([to, ti]) => format!(
                "{name:<18} {to:>9.4} {ti:>9.4} {o:>9.4} {i:>9.4} {} {}",
                err(to, o),
                err(ti, i)
            ),
            None => format!("{name:<18} {:>9} {:>9} {o:>9.4} {i:>9.4}", "-", "-"),
        });
    }
    // The delay has no single true value on the realistic board (pulse phase, exposure).
    lines.push(format!(
        "{:<18} {:>9} {:>9} {:>9.4} {:>9.4}",
        "input delay (s)", "-", "-", o.input_delay_s, i.input_delay_s
    ));
    lines.push(format!(
        "{:<18} {:>9.4} {:>9.4} {:>9.4} {:>9.4}   (5/7·g, fixed by physics)",
        "c (m/s² per rad)", o.c, i.c, o.c, i.c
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

/// One board's identification against its truth: the latency and each axis's servo.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiedSeed {
    pub seed: u64,
    /// The camera's mean delay, ticks: from the ball's state a measurement shows to its use.
    pub camera_delay_ticks: f64,
    /// The whole ticks identified as the measurements' latency (stamped and not).
    pub latency_ticks: usize,
    /// The loop's whole delay beyond the servo's dynamics, seconds: true (the camera's and the
    /// servo's wait for its pulse) and identified (the latency and the input delay).
    pub delay_s: (f64, f64),
    /// Per axis (outer, inner): (true, identified) lag a/bK, K₂, a, bK and play.
    pub axes: [[(f64, f64); 5]; 2],
}

/// The column names of [`IdentifiedSeed::axes`].
pub const IDENTIFIED_COLUMNS: [&str; 5] = ["lag a/bK", "K₂", "a", "bK", "play"];

/// Identifies the boards of `seeds` (`board(seed)` gives each one's truth and sensing) from an
/// excitation of `seconds`, the latency not told, two boards at a time.
pub fn identification_table(
    level: &Level,
    board: &(dyn Fn(u64) -> (SimConfig, SensingConfig) + Sync),
    seeds: &[u64],
    seconds: f64,
) -> Result<Vec<IdentifiedSeed>, IdentifyError> {
    let one = |seed: u64| -> Result<IdentifiedSeed, IdentifyError> {
        let (sim, sensing) = board(seed);
        // The servo waits half a pulse frame on average for its next pulse.
        let pulse_wait = 0.5 * sim.imperfections.pulse_period_s;
        let drawn = sim.drawn(level);
        let log = excitation_run(level, sim, sensing, 50.0, seconds, seed)?;
        let found = crate::estimation::identify_both(&log)?;
        let axis = |k: usize, m: &AxisModel| {
            let s = &drawn.servos[k];
            let bk = s.b * s.k;
            [
                (s.a / bk, m.a / m.bk),
                (s.k2, m.k2),
                (s.a, m.a),
                (bk, m.bk),
                (drawn.backlash_rad[k], m.backlash_rad),
            ]
        };
        let period = log.period_s;
        let camera = sensing.mean_delay_s(period);
        let latency = log.stamped_lag_ticks + found.latency_ticks;
        let input = 0.5 * (found.outer.model.input_delay_s + found.inner.model.input_delay_s);
        Ok(IdentifiedSeed {
            seed,
            camera_delay_ticks: camera / period,
            latency_ticks: latency,
            delay_s: (camera + pulse_wait, latency as f64 * period + input),
            axes: [axis(0, &found.outer.model), axis(1, &found.inner.model)],
        })
    };
    let results: Vec<_> = std::thread::scope(|scope| {
        seeds
            .chunks(seeds.len().div_ceil(2).max(1))
            .map(|part| scope.spawn(move || part.iter().map(|&s| one(s)).collect::<Vec<_>>()))
            .collect::<Vec<_>>()
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    results.into_iter().collect()
}

/// [`identification_table`]'s rows as a Markdown table: per seed the latency and each axis's
/// identified value with its error, then the largest error per column.
pub fn identification_markdown(rows: &[IdentifiedSeed]) -> Vec<String> {
    let mut head =
        "| seed | camera delay (ticks) | latency found (ticks) | delay true / found (ms) |"
            .to_string();
    let mut rule = "|---|---|---|---|".to_string();
    for axis in ["outer", "inner"] {
        for c in IDENTIFIED_COLUMNS {
            head.push_str(&format!(" {c} {axis} |"));
            rule.push_str("---|");
        }
    }
    let mut lines = vec![head, rule];
    let error = |(t, v): (f64, f64)| 100.0 * (v - t) / t;
    let mut worst = [[0.0f64; 5]; 2];
    let mut worst_latency = 0.0f64;
    let mut worst_delay = 0.0f64;
    for r in rows {
        let mut line = format!(
            "| {} | {:.2} | {} | {:.1} / {:.1} |",
            r.seed,
            r.camera_delay_ticks,
            r.latency_ticks,
            r.delay_s.0 * 1e3,
            r.delay_s.1 * 1e3
        );
        worst_latency = worst_latency.max((r.camera_delay_ticks - r.latency_ticks as f64).abs());
        worst_delay = worst_delay.max((r.delay_s.1 - r.delay_s.0).abs());
        for (k, axis) in r.axes.iter().enumerate() {
            for (j, cell) in axis.iter().enumerate() {
                let e = error(*cell);
                worst[k][j] = worst[k][j].max(e.abs());
                line.push_str(&format!(" {:.4} ({e:+.0} %) |", cell.1));
            }
        }
        lines.push(line);
    }
    let mut last = format!(
        "| largest error | | {worst_latency:.2} ticks | {:.1} ms |",
        worst_delay * 1e3
    );
    for axis in worst {
        for w in axis {
            last.push_str(&format!(" {w:.0} % |"));
        }
    }
    lines.push(last);
    lines
}
