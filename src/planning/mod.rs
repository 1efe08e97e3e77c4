//! Planning: the desired point and velocity on the level's path (`path`, plain Rust) and the
//! Plan stage that runs it (`plugin`).

pub mod path;
pub mod plugin;

pub use path::{Direction, Located, PathFollower, PathTracker, Plan, PlannerConfig};
pub use plugin::{Planner, PlanningPlugin};
