//! The simulated labyrinth: the Sense and Actuate backends for a board that exists only in
//! software. `board` holds the physics (plain Rust), `servo` the servo model, `sensing` the
//! simulated measurement, `plugin` the thin Bevy shell.

pub mod board;
pub mod plate;
pub mod plugin;
pub mod sensing;
pub mod servo;

pub use board::{BallTruth, BoardSim, RunStatus, SimConfig, SimError};
pub use plugin::{BallLost, GoalReached, ResetRun, SimBoard, SimPlugin, SimSensing};
pub use sensing::{SensingConfig, SimSensor};
pub use servo::{Servo, ServoParams};
