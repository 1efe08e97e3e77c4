//! The whole loop on the simulated board, headless: simulated sensing, the Kalman filter,
//! planning, the controller and the servos, with the run protocol. What `labyrinth train` runs,
//! and what tests and tools build on.

use crate::control::exploration::LEARNER_EXPLORATION;
use bevy::prelude::*;

use super::plugin::{RunLog, RunProtocol, RunsPlugin};
use super::rules::RunRules;
use crate::app::headless_app;
use crate::control::{ControlPlugin, Controllers, Learner, LqrAxis, LqrWeights, PidGains, Teacher};
use crate::estimation::plugin::Estimator;
use crate::estimation::{EstimatePlugin, EstimatorModel};
use crate::learning::{Learning, LearningPlugin};
use crate::level::{ActiveLevel, Level};
use crate::planning::{Planner, PlannerConfig, PlanningPlugin};
use crate::schedule::LoopConfig;
use crate::sim::VisionPlugin;
use crate::sim::{BoardSim, SensingConfig, SimBoard, SimConfig, SimError, SimPlugin, SimSensor};

/// Where the loop's ball measurements come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum SensingMode {
    /// The simulator's position with noise, latency and dropouts.
    #[default]
    Sim,
    /// A synthetic camera image every tick through the vision pipeline (about 12× slower).
    Vision,
}

/// How a headless run session is set up.
#[derive(Debug, Clone)]
pub struct RunSetup {
    pub sim: SimConfig,
    pub sensing: SensingConfig,
    pub sensing_mode: SensingMode,
    pub model: EstimatorModel,
    pub planner: PlannerConfig,
    pub gains: PidGains,
    pub rules: RunRules,
    /// A learning controller next to the PID (fresh or pretrained); `None`: the PID alone.
    pub learner: Option<Learner>,
    /// A scripted teacher for the first runs.
    pub teacher: Option<Teacher>,
    /// Exploration added to the learner's commands, radians (see `control::exploration`).
    pub exploration: f64,
    /// The LQR baseline in the PID's place, designed on `model` with these weights.
    pub lqr: Option<LqrWeights>,
    /// The PID or LQR alone follows the estimator's sign map (`ControlPlugin::follow_sign_map`).
    pub follow_sign_map: bool,
}

impl Default for RunSetup {
    fn default() -> Self {
        RunSetup {
            sim: SimConfig::default(),
            sensing: SensingConfig::default(),
            sensing_mode: SensingMode::default(),
            model: EstimatorModel::default(),
            planner: PlannerConfig::default(),
            gains: PidGains::default(),
            rules: RunRules::default(),
            learner: None,
            teacher: None,
            exploration: LEARNER_EXPLORATION,
            lqr: None,
            follow_sign_map: false,
        }
    }
}

/// A headless app that plays runs on `level`; step it with `StepTicks` and read `RunLog`.
pub fn runs_app(level: &Level, setup: RunSetup) -> Result<App, SimError> {
    let mut app = headless_app(LoopConfig::default());
    add_run_plugins(&mut app, level, setup)?;
    Ok(app)
}

/// Adds the simulated board, sensing, the Estimate stage and the run protocol to an app that
/// has the loop's stages (headless or windowed).
pub fn add_run_plugins(app: &mut App, level: &Level, setup: RunSetup) -> Result<(), SimError> {
    let board = BoardSim::new(level, setup.sim)?;
    app.insert_resource(ActiveLevel(level.clone()));
    match setup.sensing_mode {
        SensingMode::Sim => {
            app.add_plugins(SimPlugin::new(board, Some(SimSensor::new(setup.sensing))));
        }
        SensingMode::Vision => {
            app.add_plugins(SimPlugin::new(board, None)).add_plugins(
                VisionPlugin::calibrated(&setup.sensing).map_err(|e| {
                    SimError::Config(format!("calibrating the synthetic camera: {e}"))
                })?,
            );
        }
    }
    let lqr = match &setup.lqr {
        Some(weights) => Some(lqr_axes(&setup.model, app, weights)?),
        None => None,
    };
    app.add_plugins(EstimatePlugin { model: setup.model })
        .add_plugins(PlayPlugins {
            planner: setup.planner,
            gains: setup.gains,
            lqr,
            follow_sign_map: setup.follow_sign_map,
            rules: setup.rules,
            learner: setup.learner,
            teacher: setup.teacher,
            exploration: setup.exploration,
        });
    Ok(())
}

/// Both axes' LQR on the estimator's model at the loop's period.
fn lqr_axes(
    model: &EstimatorModel,
    app: &App,
    weights: &LqrWeights,
) -> Result<[LqrAxis; 2], SimError> {
    let period = app.world().resource::<LoopConfig>().period_s();
    crate::control::lqr::design_pair(&model.outer, &model.inner, period, weights)
        .map_err(|e| SimError::Config(format!("LQR: {e}")))
}

/// The stages between the estimate and the servos, the same on every board: Plan, Control,
/// Learn, and the run protocol (needs the `ActiveLevel`; the simulated board when there is one).
pub struct PlayPlugins {
    pub planner: PlannerConfig,
    pub gains: PidGains,
    /// An LQR per axis in the PID's place.
    pub lqr: Option<[LqrAxis; 2]>,
    /// The PID or LQR alone follows the estimator's sign map.
    pub follow_sign_map: bool,
    pub rules: RunRules,
    /// A learning controller that acts where it is confident (the PID elsewhere), fresh or
    /// pretrained; `None`: the PID alone.
    pub learner: Option<Learner>,
    /// A scripted teacher that plays the first runs instead of the PID and the learner.
    pub teacher: Option<Teacher>,
    /// Amplitude of the exploration added to the learner's commands, radians (0: none).
    pub exploration: f64,
}

impl Plugin for PlayPlugins {
    fn build(&self, app: &mut App) {
        app.add_plugins(PlanningPlugin {
            config: self.planner,
        })
        .add_plugins(ControlPlugin {
            gains: self.gains,
            lqr: self.lqr,
            follow_sign_map: self.follow_sign_map,
            teacher: self.teacher,
            exploration: self.exploration,
        })
        .add_plugins(LearningPlugin {
            learner: self.learner.clone(),
        })
        .add_plugins(RunsPlugin { rules: self.rules });
    }
}

/// Moves a running session to another level: a new simulated board (same settings), the new
/// path from its start, a fresh estimate and run log, and the learners started afresh (their
/// position fields belong to the old board). The current run ends unscored.
pub fn switch_level(world: &mut World, level: &Level) -> Result<(), SimError> {
    let config = world.resource::<SimBoard>().0.config().clone();
    let sim = BoardSim::new(level, config)?;
    world.resource_mut::<SimBoard>().0 = sim;
    world.insert_resource(ActiveLevel(level.clone()));
    world.resource_mut::<Planner>().set_level(level);
    world.resource_mut::<Controllers>().set_level(level);
    {
        let mut protocol = world.resource_mut::<RunProtocol>();
        protocol.restart = true;
        protocol.follow_level(level);
    }
    {
        let mut estimator = world.resource_mut::<Estimator>();
        estimator.reset();
        estimator.set_level(level);
    }
    world.resource_mut::<RunLog>().runs.clear();
    world.resource_mut::<Learning>().restart_learners();
    Ok(())
}
