//! The Plan stage: from the estimated ball position, the target on the level's path and the
//! desired velocity toward it.

use bevy::prelude::*;

use super::path::{Direction, PathFollower, PathTracker, PlannerConfig};
use crate::level::ActiveLevel;
use crate::schedule::{LoopConfig, LoopSystems};
use crate::signals::{BallState, Target};

/// The path being followed, which way (the run protocol sets the direction), and how far the
/// ball has come along it this run.
#[derive(Resource, Debug, Clone)]
pub struct Planner {
    pub follower: PathFollower,
    pub direction: Direction,
    pub tracker: PathTracker,
}

impl Planner {
    /// Follows another level's path, forward from its start.
    pub fn set_level(&mut self, level: &crate::level::Level) {
        self.follower = PathFollower::for_level(level, self.follower.config);
        self.direction = Direction::Forward;
        self.tracker.reset();
    }

    /// A new run (in the direction set): the ball is looked for from its start again.
    pub fn new_run(&mut self) {
        self.tracker.reset();
    }

    /// Where a run in the current direction starts.
    pub fn start(&self) -> [f64; 2] {
        self.follower.start(self.direction)
    }
}

/// The Plan stage on the `ActiveLevel`'s path (the level is inserted first).
pub struct PlanningPlugin {
    pub config: PlannerConfig,
}

impl Plugin for PlanningPlugin {
    fn build(&self, app: &mut App) {
        let follower = app
            .world()
            .get_resource::<ActiveLevel>()
            .map(|l| PathFollower::for_level(&l.0, self.config))
            .expect("PlanningPlugin needs the ActiveLevel first");
        app.insert_resource(Planner {
            follower,
            direction: Direction::Forward,
            tracker: PathTracker::default(),
        })
        .init_resource::<Target>()
        .add_systems(FixedUpdate, plan.in_set(LoopSystems::Plan));
    }
}

fn plan(
    mut planner: ResMut<Planner>,
    state: Res<BallState>,
    config: Res<LoopConfig>,
    mut target: ResMut<Target>,
) {
    let planner = &mut *planner;
    planner.tracker.advance(config.period_s());
    let at = planner
        .tracker
        .locate(&planner.follower, state.position, planner.direction);
    let p = planner
        .follower
        .plan_at(state.position, planner.direction, at);
    *target = Target {
        point: p.target,
        nearest: p.nearest,
        velocity: p.desired_velocity,
    };
}
