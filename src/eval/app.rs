//! The whole loop on the simulated board, headless: simulated sensing, the Kalman filter,
//! planning, the controller and the servos, with the run protocol. What `labyrinth train` runs,
//! and what tests and tools build on.

use bevy::prelude::*;

use super::plugin::RunsPlugin;
use super::run::RunRules;
use crate::app::headless_app;
use crate::control::{Mapping, PidGains};
use crate::estimation::{EstimatePlugin, EstimatorModel};
use crate::level::Level;
use crate::planning::PlannerConfig;
use crate::schedule::LoopConfig;
use crate::sim::{BoardSim, SensingConfig, SimConfig, SimError, SimPlugin, SimSensor};

/// How a headless run session is set up.
#[derive(Debug, Clone, Default)]
pub struct RunSetup {
    pub sim: SimConfig,
    pub sensing: SensingConfig,
    pub model: EstimatorModel,
    pub planner: PlannerConfig,
    pub gains: PidGains,
    pub rules: RunRules,
    /// A learning controller next to the PID; `None`: the PID alone.
    pub learner: Option<Mapping>,
}

/// A headless app that plays runs on `level`; step it with `StepTicks` and read `RunLog`.
pub fn runs_app(level: &Level, setup: RunSetup) -> Result<App, SimError> {
    let board = BoardSim::new(level, setup.sim)?;
    let mut app = headless_app(LoopConfig::default());
    app.add_plugins(SimPlugin::new(board, Some(SimSensor::new(setup.sensing))))
        .add_plugins(EstimatePlugin { model: setup.model })
        .add_plugins(RunsPlugin {
            planner: setup.planner,
            gains: setup.gains,
            rules: setup.rules,
            learner: setup.learner,
        });
    Ok(app)
}
