//! The whole loop on the simulated board, headless: simulated sensing, the Kalman filter,
//! planning, the controller and the servos, with the run protocol. What `labyrinth train` runs,
//! and what tests and tools build on.

use bevy::prelude::*;

use super::plugin::{RunLog, RunProtocol};
use crate::app::{BoardSetup, BuildError, PlayConfig, Shell, build_loop};
use crate::control::Controllers;
use crate::estimation::EstimatorModel;
use crate::estimation::plugin::Estimator;
use crate::learning::Learning;
use crate::level::{ActiveLevel, Level};
use crate::planning::Planner;
use crate::schedule::LoopConfig;
use crate::sim::{BoardSim, SensingConfig, SimBoard, SimConfig, SimError};

/// Where the loop's ball measurements come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum SensingMode {
    /// The simulator's position with noise, latency and dropouts.
    #[default]
    Sim,
    /// A synthetic camera image every tick through the vision pipeline (about 12× slower).
    Vision,
}

/// How a headless run session on the simulated board is set up.
#[derive(Debug, Clone, Default)]
pub struct RunSetup {
    pub sim: SimConfig,
    pub sensing: SensingConfig,
    pub sensing_mode: SensingMode,
    pub model: EstimatorModel,
    pub play: PlayConfig,
}

impl RunSetup {
    /// The simulated board this set-up drives.
    pub fn board(&self) -> BoardSetup {
        BoardSetup::Simulated {
            sim: self.sim.clone(),
            sensing: self.sensing,
            mode: self.sensing_mode,
        }
    }
}

/// A headless app that plays runs on `level`; step it with `StepTicks` and read `RunLog`.
pub fn runs_app(level: &Level, setup: RunSetup) -> Result<App, BuildError> {
    build_loop(
        Shell::Stepped(LoopConfig::default()),
        level,
        setup.board(),
        setup.model,
        setup.play,
    )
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
