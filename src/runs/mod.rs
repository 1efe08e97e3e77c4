//! The run protocol: runs along the level's path, forward and reverse, scored by RMSOE, ended
//! by the finish and failure rules (`rules`, plain Rust), the protocol in the loop (`plugin`),
//! and the headless app that plays runs on the simulated board (`app`).

pub mod app;
pub mod plugin;
pub mod rules;

pub use app::{RunSetup, SensingMode, runs_app, switch_level};
pub use plugin::{RUN_COLUMNS, RunLog, RunProtocol, RunRecord, RunsPlugin};
pub use rules::{Directions, Outcome, RunRules, RunScore, RunTracker};
