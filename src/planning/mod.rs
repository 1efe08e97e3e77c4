//! Planning: the desired point and velocity on the level's path (`path`, plain Rust), the speed along it (`profile`), race
//! mode's top speed (`race`), and the Plan stage that runs them (`plugin`).

pub mod clearance;
pub mod path;
pub mod plugin;
pub mod profile;
pub mod race;

pub use clearance::ClearanceConfig;
pub use path::{Direction, Located, PathFollower, PathTracker, Plan, PlannerConfig};
pub use plugin::{Planner, PlanningPlugin};
pub use profile::{ProfileConfig, SpeedProfile};
pub use race::{BestRun, Race, RaceEnd, TopSpeed};
