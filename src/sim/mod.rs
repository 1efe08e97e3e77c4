//! The simulated labyrinth: the Sense and Actuate backends for a board that exists only in
//! software. `board` holds the physics (plain Rust), `servo` the servo model, `sensing` the
//! simulated measurement, `camera` the synthetic camera's frames (Sense for the vision
//! pipeline), `excitation` the identification's run on the board, `plugin` the thin Bevy shell.

pub mod bench;
pub mod board;
pub mod camera;
mod clearance;
pub mod config;
pub mod error_model;
pub mod excitation;
mod handover;
pub mod imperfections;
pub mod plate;
pub mod plugin;
pub mod rolling;
pub mod sensing;
pub mod servo;
mod view;
pub mod wander;
mod world;

pub use crate::level::Imperfections;
pub use board::{BallTruth, BoardSim, RunStatus, SimError};
pub use camera::{CameraFeed, CameraSensor, VisionPlugin, calibrated_camera};
pub use config::SimConfig;
pub use imperfections::DrawnBoard;
pub use plugin::{
    BallLost, GoalReached, ResetRun, SimBoard, SimPlugin, SimSensing, put_back_at_centre,
};
pub use sensing::{SensingConfig, SimSensor};
pub use servo::{Servo, ServoParams};

/// Which simulated board a command plays on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum BoardKind {
    /// Every imperfection at its sourced default, drawn from the session's seed, and a webcam's
    /// latency and exposure: the stand-in for a real board.
    #[default]
    Realistic,
    /// The exact servo model, a flat even surface, an instantaneous camera one tick late.
    Ideal,
}

impl BoardKind {
    /// The board of `seed` (one seed, one physical board), with `level`'s own imperfections.
    pub fn sim(self, seed: u64, level: &crate::level::Level) -> SimConfig {
        match self {
            BoardKind::Realistic => SimConfig::realistic(seed).for_level(level),
            BoardKind::Ideal => SimConfig::ideal(),
        }
    }

    /// The webcam its synthetic camera forms its image as (`None`: the plain synthetic camera).
    pub fn webcam(self) -> Option<crate::camera::WebcamPreset> {
        match self {
            BoardKind::Realistic => Some(crate::camera::WebcamPreset::Vga30),
            BoardKind::Ideal => None,
        }
    }

    /// Its camera (or simulated sensor), noise drawn from `seed`.
    pub fn sensing(self, seed: u64) -> SensingConfig {
        match self {
            BoardKind::Realistic => SensingConfig::realistic(seed),
            BoardKind::Ideal => SensingConfig {
                seed,
                ..SensingConfig::default()
            },
        }
    }
}
