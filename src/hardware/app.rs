//! The whole loop on the real board: webcam, vision, Kalman, planning, control, learning and the
//! servos, in real time. Headless here; the window (feature `render`) adds its view on top.

use bevy::prelude::*;

use super::config::HardwareConfig;
use super::link::ServoLink;
use crate::app::{BoardSetup, BuildError, PlayConfig, Shell, build_loop};
use crate::camera::Capture;
use crate::estimation::EstimatorModel;
use crate::level::Level;

/// How a session on the real board is set up.
pub struct HardwareSetup {
    pub config: HardwareConfig,
    pub model: EstimatorModel,
    pub play: PlayConfig,
    pub capture: Capture,
    /// `None`: a dry run without servos.
    pub servos: Option<ServoLink>,
}

impl HardwareSetup {
    /// The loop on `level` in `shell`, driving this board.
    pub fn build(self, shell: Shell, level: &Level) -> Result<App, BuildError> {
        let board = BoardSetup::Real {
            config: self.config,
            capture: self.capture,
            servos: self.servos,
        };
        build_loop(shell, level, board, self.model, self.play)
    }
}

/// A headless real-time app for the real board; `app.run()` plays until Ctrl-C or `AppExit`.
pub fn headless_hardware_app(level: &Level, setup: HardwareSetup) -> Result<App, BuildError> {
    setup.build(Shell::RealTime, level)
}
