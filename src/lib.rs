//! `labyrinth` plays the BRIO labyrinth by vision, estimation and learning control, after
//! Öfjäll & Felsberg, "Combining Vision, Machine Learning and Automatic Control to Play the
//! Labyrinth Game".
//!
//! The control loop is one chain of stages in `FixedUpdate` ([`schedule::LoopSystems`]); each
//! module joins a stage with a thin plugin around a plain-Rust core. Units are SI throughout, in
//! the board frame: origin at the lower-left corner of the playing surface, x to the right, y away
//! from the player, z up.

pub mod app;
pub mod camera;
pub mod control;
pub mod estimation;
pub mod eval;
#[cfg(feature = "render")]
pub mod game;
#[cfg(feature = "servo")]
pub mod hardware;
pub mod learning;
pub mod level;
pub mod planning;
pub mod record;
pub mod rng;
pub mod ron_file;
pub mod runs;
pub mod schedule;
pub mod signals;
pub mod sim;
mod sync;
pub mod table;
pub mod vision;

pub use app::{StepTicks, headless_app};
pub use schedule::{LoopConfig, LoopPlugin, LoopSystems, LoopTick};
