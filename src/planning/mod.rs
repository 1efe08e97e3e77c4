//! Planning: the desired point and velocity on the level's path (`path`, plain Rust).

pub mod path;

pub use path::{Direction, PathFollower, Plan, PlannerConfig};
