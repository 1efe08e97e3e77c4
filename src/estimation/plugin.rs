//! The Estimate stage: one filter per axis turns measurements and the applied control into the
//! ball state that Plan and Control read.

use std::path::Path;

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use super::kalman::{AxisFilter, FilterTuning};
use super::model::{AxisModel, Discretisation};
use super::sign_bank::{SignTolerantFilter, SignTuning};
use super::sign_map::{SignMap, SignMapTuning};
use crate::level::{ActiveLevel, BALL_RADIUS_M, Level, WallMap};
use crate::ron_file::FileError;
use crate::schedule::{LoopConfig, LoopSystems, LoopTick};
use crate::signals::{BallMeasurement, BallPlaced, BallState, ControlSignal};

/// The estimator's model of both axes, as `labyrinth sysid` writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimatorModel {
    pub format: String,
    pub version: u32,
    /// Outer axis (moves the ball along x), inner axis (along y).
    pub outer: AxisModel,
    pub inner: AxisModel,
    pub tuning: FilterTuning,
    /// Ticks between a position and its measurement beyond the lag the measurement's stamp gives
    /// (identified: nobody tells the estimator the camera's latency).
    pub latency_ticks: usize,
    /// Run each axis as a sign-tolerant pair of filters (the command may act negated on part
    /// of the board, as in scenario 2b). On by default everywhere: one estimator for every
    /// level (model files without the field get it too).
    #[serde(default = "sign_tolerant_by_default")]
    pub sign_tolerant: bool,
    /// How the pair weighs its evidence (files without the field get the default).
    #[serde(default)]
    pub sign: SignTuning,
    /// How the sign map is kept (files without the field get the default).
    #[serde(default)]
    pub sign_map: SignMapTuning,
}

/// The estimator's settings that are chosen, not identified: how the filters weigh the model
/// against the measurements, and how the sign-tolerant pair weighs its evidence. A protocol
/// carries them; [`EstimatorSettings::apply`] puts them on an identified model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorSettings {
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
    pub sign: SignTuning,
    /// The sign map's cells, counts and verdict lag.
    pub sign_map: SignMapTuning,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        let t = FilterTuning::default();
        EstimatorSettings {
            ball_accel_sigma: t.ball_accel_sigma,
            servo_accel_sigma: t.servo_accel_sigma,
            offset_walk: t.offset_walk,
            gate_sigmas: t.gate_sigmas,
            stale_after: t.stale_after,
            sign: SignTuning::default(),
            sign_map: SignMapTuning::default(),
        }
    }
}

impl EstimatorSettings {
    /// `model` with these settings; its identified parts (the axes, the measurement noise, the
    /// latency) as they were.
    pub fn apply(&self, model: &EstimatorModel) -> EstimatorModel {
        EstimatorModel {
            tuning: FilterTuning {
                ball_accel_sigma: self.ball_accel_sigma,
                servo_accel_sigma: self.servo_accel_sigma,
                offset_walk: self.offset_walk,
                gate_sigmas: self.gate_sigmas,
                stale_after: self.stale_after,
                ..model.tuning
            },
            sign: self.sign,
            sign_map: self.sign_map,
            ..model.clone()
        }
    }

    /// What no estimator can run by, named by its entry.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [
            ("ball_accel_sigma", self.ball_accel_sigma),
            ("servo_accel_sigma", self.servo_accel_sigma),
            ("offset_walk", self.offset_walk),
            ("gate_sigmas", self.gate_sigmas),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} is {v}; it must be a positive number"));
            }
        }
        if self.stale_after == 0 {
            return Err("stale_after is 0; it must be at least one tick".into());
        }
        self.sign.check()?;
        self.sign_map.check()
    }
}

const FORMAT: &str = "labyrinth-estimator";

fn sign_tolerant_by_default() -> bool {
    true
}

impl Default for EstimatorModel {
    fn default() -> Self {
        EstimatorModel {
            format: FORMAT.into(),
            version: 1,
            outer: AxisModel::default(),
            inner: AxisModel::default(),
            tuning: FilterTuning::default(),
            latency_ticks: 1,
            sign_tolerant: true,
            sign: SignTuning::default(),
            sign_map: SignMapTuning::default(),
        }
    }
}

impl EstimatorModel {
    /// The model of a board that was not identified: both axes a nominal hobby servo
    /// ([`AxisModel::nominal_hobby_servo`]).
    pub fn nominal_hobby_servo() -> EstimatorModel {
        EstimatorModel {
            outer: AxisModel::nominal_hobby_servo(),
            inner: AxisModel::nominal_hobby_servo(),
            ..EstimatorModel::default()
        }
    }

    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("plain data serialises")
    }

    pub fn load(path: &Path) -> Result<EstimatorModel, FileError> {
        let model: EstimatorModel = crate::ron_file::read_ron(path)?;
        if model.format != FORMAT || model.version != 1 {
            return Err(FileError::invalid(
                path,
                format!(
                    "not an estimator model of version 1 (format {:?}, version {})",
                    model.format, model.version
                ),
            ));
        }
        for (name, axis) in [("outer", &model.outer), ("inner", &model.inner)] {
            if !axis.is_valid() {
                return Err(FileError::invalid(
                    path,
                    format!("the {name} axis model is not usable: {axis:?}"),
                ));
            }
        }
        let t = &model.tuning;
        for (name, v) in [
            ("measurement_sigma", t.measurement_sigma),
            ("ball_accel_sigma", t.ball_accel_sigma),
            ("servo_accel_sigma", t.servo_accel_sigma),
            ("offset_walk", t.offset_walk),
            ("gate_sigmas", t.gate_sigmas),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FileError::invalid(
                    path,
                    format!("tuning.{name} is {v}, must be a positive number"),
                ));
            }
        }
        model
            .sign
            .check()
            .and_then(|()| model.sign_map.check())
            .map_err(|what| FileError::invalid(path, what))?;
        if model.latency_ticks > MAX_LAG_TICKS {
            return Err(FileError::invalid(
                path,
                format!(
                    "latency_ticks is {}, at most {MAX_LAG_TICKS} ticks are supported",
                    model.latency_ticks
                ),
            ));
        }
        Ok(model)
    }
}

/// The oldest measurement, in ticks, the filters can still put where it belongs: 0.5 s at the
/// loop's 50 Hz. Webcams are slow, and more so on a busy machine; keeping more ticks costs a few
/// snapshots (docs/tuning.md#max_lag_ticks).
pub const MAX_LAG_TICKS: usize = 25;

/// The two filters of the Estimate stage.
#[derive(Resource)]
pub struct Estimator {
    pub axes: Option<[SignTolerantFilter; 2]>,
    model: EstimatorModel,
    /// The level's walls, which the estimate may not pass through.
    walls: Option<WallMap>,
    /// Where the command has been found acting negated (kept across runs, not boards).
    sign_map: SignMap,
}

impl Estimator {
    pub fn new(model: EstimatorModel) -> Estimator {
        Estimator {
            axes: None,
            sign_map: SignMap::new(model.sign_map),
            model,
            walls: None,
        }
    }

    /// The estimate keeps out of `level`'s walls and inside its rim; the sign map starts afresh.
    pub fn set_level(&mut self, level: &Level) {
        self.walls = Some(WallMap::for_level(level, BALL_RADIUS_M));
        self.sign_map.clear();
    }

    /// Forgets the state (for a new run); the next measurement starts the filters again.
    pub fn reset(&mut self) {
        self.axes = None;
        self.sign_map.lose_track();
    }
}

/// Adds the Estimate stage.
pub struct EstimatePlugin {
    pub model: EstimatorModel,
}

impl Plugin for EstimatePlugin {
    fn build(&self, app: &mut App) {
        let mut estimator = Estimator::new(self.model.clone());
        if let Some(level) = app.world().get_resource::<ActiveLevel>() {
            estimator.set_level(&level.0);
        }
        app.insert_resource(estimator)
            .init_resource::<BallMeasurement>()
            .init_resource::<ControlSignal>()
            .init_resource::<BallState>()
            .add_message::<BallPlaced>()
            .add_systems(
                FixedUpdate,
                (forget_placed_ball, estimate)
                    .chain()
                    .in_set(LoopSystems::Estimate),
            );
    }
}

/// A ball put somewhere by hand: the estimate starts again where it is next seen.
fn forget_placed_ball(mut placed: MessageReader<BallPlaced>, mut estimator: ResMut<Estimator>) {
    if placed.read().count() > 0 {
        estimator.reset();
    }
}

fn estimate(
    mut estimator: ResMut<Estimator>,
    measurement: Res<BallMeasurement>,
    control: Res<ControlSignal>,
    (config, tick): (Res<LoopConfig>, Res<LoopTick>),
    mut state: ResMut<BallState>,
) {
    let estimator = &mut *estimator;
    let model = &estimator.model;
    match &mut estimator.axes {
        None => {
            // Start where the ball is first seen.
            let Some(p) = measurement
                .position
                .filter(|p| p.iter().all(|v| v.is_finite()))
            else {
                state.stale = true;
                return;
            };
            let period = config.period_s();
            let make = |axis: &AxisModel, y0: f64| {
                let filter = AxisFilter::new(
                    axis.discretise(period, Discretisation::ZeroOrderHold),
                    model.tuning,
                    y0,
                    model.latency_ticks.max(MAX_LAG_TICKS),
                );
                SignTolerantFilter::new(filter, model.sign_tolerant, model.sign)
            };
            estimator.axes = Some([make(&model.outer, p[0]), make(&model.inner, p[1])]);
        }
        Some(axes) => {
            for (i, f) in axes.iter_mut().enumerate() {
                f.predict(control.u[i]);
                if let Some(p) = measurement.position {
                    // The measurement belongs to the tick its stamp gives, less the latency
                    // identified beyond it; the filter counts ticks from its start.
                    let lag = tick.0.saturating_sub(measurement.tick) + model.latency_ticks as u64;
                    f.update(p[i], f.tick().saturating_sub(lag));
                }
            }
            if let Some(walls) = &estimator.walls {
                keep_out_of_walls(axes, walls);
            }
        }
    }
    if let Some(axes) = &estimator.axes {
        let (a, b) = (axes[0].state(), axes[1].state());
        let position = [a[0], b[0]];
        let stale = axes.iter().any(SignTolerantFilter::is_stale);
        if stale {
            estimator.sign_map.lose_track();
        } else {
            let negated = axes.each_ref().map(|f| f.sign() < 0.0);
            estimator.sign_map.observe(position, negated);
        }
        let negated = estimator.sign_map.sign_at(position).map(|s| s < 0.0);
        *state = BallState {
            position,
            velocity: [a[1], b[1]],
            tilt: [axes[0].plate_angle(), axes[1].plate_angle()],
            tilt_offset: [a[4], b[4]],
            tilt_rate: [a[3], b[3]],
            stale,
            negated,
        };
    }
}

/// Moves the estimate out of any wall it was predicted into and stops its motion into the wall;
/// while it touches one, the sign evidence stands still. The linear model knows no walls: without
/// this the filter predicts the ball through a wall while the camera sees it held, and the
/// controller answers a motion that is not there (docs/tuning.md#keep_out_of_walls).
fn keep_out_of_walls(axes: &mut [SignTolerantFilter; 2], walls: &WallMap) {
    let (a, b) = (axes[0].state(), axes[1].state());
    let (p, v) = ([a[0], b[0]], [a[1], b[1]]);
    let (q, w) = walls.constrain(p, v);
    if (q, w) == (p, v) {
        return;
    }
    for (i, axis) in axes.iter_mut().enumerate() {
        let (dp, moved_v) = (q[i] - p[i], w[i] != v[i]);
        axis.constrain_ball(|y, vy| (y + dp, if moved_v { w[i] } else { vy }));
        axis.hold_sign();
    }
}
