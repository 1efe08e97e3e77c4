//! The whole loop on the real board: webcam, vision, Kalman, planning, control, learning and the
//! servos, in real time. Headless here; the window (feature `render`) adds its view on top.

use std::time::Duration;

use bevy::app::{ScheduleRunnerPlugin, TerminalCtrlCHandlerPlugin};
use bevy::prelude::*;

use super::config::HardwareConfig;
use super::link::ServoLink;
use super::plugin::HardwarePlugin;
use crate::app::single_threaded_fixed_schedules;
use crate::camera::Capture;
use crate::control::{Learner, PidGains};
use crate::estimation::{EstimatePlugin, EstimatorModel};
use crate::level::{ActiveLevel, Level};
use crate::planning::PlannerConfig;
use crate::runs::{PlayPlugins, RunRules};
use crate::schedule::{LoopConfig, LoopPlugin};
use crate::vision::PerceivePlugin;

/// How a session on the real board is set up.
pub struct HardwareSetup {
    pub config: HardwareConfig,
    pub model: EstimatorModel,
    pub planner: PlannerConfig,
    pub gains: PidGains,
    pub rules: RunRules,
    /// A learning controller next to the PID; `None`: the PID alone.
    pub learner: Option<Learner>,
    /// An LQR per axis in the PID's place (designed on `model`).
    pub lqr: Option<[crate::control::LqrAxis; 2]>,
    pub capture: Capture,
    /// `None`: a dry run without servos.
    pub servos: Option<ServoLink>,
}

/// A headless real-time app for the real board; `app.run()` plays until Ctrl-C or `AppExit`.
pub fn headless_hardware_app(level: &Level, setup: HardwareSetup) -> App {
    let config = LoopConfig::default();
    let mut app = App::new();
    // The runner wakes twice a loop period; Time<Fixed> decides when a tick is due.
    let wake = Duration::from_secs_f64(config.period_s() / 2.0);
    app.add_plugins((
        MinimalPlugins.set(ScheduleRunnerPlugin::run_loop(wake)),
        TerminalCtrlCHandlerPlugin,
        LoopPlugin { config },
    ));
    single_threaded_fixed_schedules(&mut app);
    add_hardware_plugins(&mut app, level, setup);
    app
}

/// Adds the real board's stages to an app that has the loop (headless or windowed).
pub fn add_hardware_plugins(app: &mut App, level: &Level, setup: HardwareSetup) {
    app.insert_resource(ActiveLevel(level.clone()))
        .add_plugins(HardwarePlugin::new(
            setup.capture,
            setup.servos,
            setup.config.clone(),
        ))
        .add_plugins(PerceivePlugin {
            vision: setup.config.vision,
            surface: level.surface,
            markers: level.markers.clone(),
        })
        .add_plugins(EstimatePlugin { model: setup.model })
        .add_plugins(PlayPlugins {
            planner: setup.planner,
            gains: setup.gains,
            lqr: setup.lqr,
            // The paper's sign-blind traditional controller (the flag is the simulator's).
            follow_sign_map: false,
            rules: setup.rules,
            learner: setup.learner,
            teacher: None,
            exploration: crate::control::exploration::LEARNER_EXPLORATION,
        });
}
