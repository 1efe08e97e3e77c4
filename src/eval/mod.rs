//! Evaluation: scoring runs (`run`, plain Rust) and the run protocol in the loop (`plugin`).

pub mod app;
pub mod plugin;
pub mod run;

pub use app::{RunSetup, runs_app};
pub use plugin::{Learning, RunLog, RunProtocol, RunsPlugin};
pub use run::{Outcome, RunRules, RunScore, RunTracker};
