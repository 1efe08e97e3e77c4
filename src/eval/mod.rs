//! Evaluation: scoring runs (`run`, plain Rust) and the run protocol in the loop (`plugin`).

pub mod plugin;
pub mod run;

pub use plugin::{Learning, RunLog, RunProtocol, RunsPlugin};
pub use run::{Outcome, RunRules, RunScore, RunTracker};
