//! Following the level's fixed path: the desired point is picked on the path from the ball's
//! current position (nearest point plus a look-ahead along the path, in the run's direction),
//! and the desired state is a velocity toward that point, of the speed the path's profile
//! gives there (the top speed on straights, slower into corners and past holes).

use serde::{Deserialize, Serialize};

use super::clearance::{ClearanceConfig, clear_of_holes};
use super::profile::{ProfileConfig, SpeedProfile};
use crate::level::geometry::{distance, nearest_on_polyline_within, point_at_arc_length};
use crate::level::{BALL_RADIUS_M, Level, WallMap};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannerConfig {
    /// Distance along the path from the nearest point to the desired point, metres.
    pub look_ahead: f64,
    /// Top speed of the desired velocity, m/s (the profile slows it where the path asks).
    pub speed: f64,
    /// How the speed follows the path's corners and holes.
    #[serde(default)]
    pub profile: ProfileConfig,
    /// How far the route is moved away from the holes it passes.
    #[serde(default)]
    pub clearance: ClearanceConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            look_ahead: 0.02,
            speed: 0.06,
            profile: ProfileConfig::default(),
            clearance: ClearanceConfig::default(),
        }
    }
}

/// Which way a run goes along the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Direction {
    #[default]
    Forward,
    Reverse,
}

/// The planner's output for one ball position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    pub target: [f64; 2],
    /// The path's point nearest to the ball.
    pub nearest: [f64; 2],
    pub desired_velocity: [f64; 2],
    /// Arc length travelled along the path in the run's direction, metres.
    pub progress: f64,
    /// Distance of the ball from the path, metres (its orthogonal deviation).
    pub deviation: f64,
}

/// A path, the holes beside it, and the way along it.
#[derive(Debug, Clone)]
pub struct PathFollower {
    path: Vec<[f64; 2]>,
    length: f64,
    profile: SpeedProfile,
    pub config: PlannerConfig,
}

impl PathFollower {
    /// Follows `path` on an open board (no holes).
    pub fn new(path: &[[f64; 2]], config: PlannerConfig) -> Self {
        PathFollower::build(path, &[], config)
    }

    /// Follows a level's path past its holes, moved away from them where the walls leave room.
    pub fn for_level(level: &Level, config: PlannerConfig) -> Self {
        let holes = level.hole_circles();
        let walls = WallMap::for_level(level, BALL_RADIUS_M);
        let path = clear_of_holes(&level.path, &holes, &walls, &config.clearance);
        PathFollower::build(&path, &holes, config)
    }

    /// The route the follower tracks (the level's, moved away from holes).
    pub fn path(&self) -> &[[f64; 2]] {
        &self.path
    }

    fn build(path: &[[f64; 2]], holes: &[([f64; 2], f64)], config: PlannerConfig) -> Self {
        let length = path.windows(2).map(|w| distance(w[0], w[1])).sum();
        PathFollower {
            path: path.to_vec(),
            length,
            profile: SpeedProfile::new(path, holes, &config.profile),
            config,
        }
    }

    /// Seconds a run in `direction` takes at the profile's speed.
    pub fn nominal_duration_s(&self, direction: Direction) -> f64 {
        self.profile
            .duration_s(direction == Direction::Forward, self.config.speed)
    }

    /// The profile's speed where the ball is at `progress` in `direction`, m/s.
    pub fn speed_at(&self, progress: f64, direction: Direction) -> f64 {
        let (s, forward) = match direction {
            Direction::Forward => (progress, true),
            Direction::Reverse => (self.length - progress, false),
        };
        self.profile.speed_at(s, forward, self.config.speed)
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    /// Where a run in `direction` starts.
    pub fn start(&self, direction: Direction) -> [f64; 2] {
        match direction {
            Direction::Forward => self.path[0],
            Direction::Reverse => *self.path.last().expect("a path has points"),
        }
    }

    /// Where `ball` is on the path: its nearest point, looked for on the part of the path
    /// between progress `within[0]` and `within[1]` (in the run's direction), or on all of it.
    pub fn locate(
        &self,
        ball: [f64; 2],
        direction: Direction,
        within: Option<[f64; 2]>,
    ) -> Located {
        let [lo, hi] = within.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
        let (from, to) = match direction {
            Direction::Forward => (lo, hi),
            Direction::Reverse => (self.length - hi, self.length - lo),
        };
        let (nearest, deviation, s) =
            nearest_on_polyline_within(ball, &self.path, from, to).expect("a path has points");
        let progress = match direction {
            Direction::Forward => s,
            Direction::Reverse => self.length - s,
        };
        Located {
            nearest,
            deviation,
            progress,
        }
    }

    /// The plan for `ball`, placed on the nearest point of the whole path.
    pub fn plan(&self, ball: [f64; 2], direction: Direction) -> Plan {
        self.plan_at(ball, direction, self.locate(ball, direction, None))
    }

    /// The plan for `ball` where it was located on the path.
    pub fn plan_at(&self, ball: [f64; 2], direction: Direction, at: Located) -> Plan {
        let target_progress = (at.progress + self.config.look_ahead).min(self.length);
        let target_s = match direction {
            Direction::Forward => target_progress,
            Direction::Reverse => self.length - target_progress,
        };
        let target = point_at_arc_length(&self.path, target_s).expect("a path has points");
        let (dx, dy) = (target[0] - ball[0], target[1] - ball[1]);
        let d = (dx * dx + dy * dy).sqrt();
        // Slow down onto the final point instead of overshooting it.
        let speed = self.speed_at(at.progress, direction) * (d / self.config.look_ahead).min(1.0);
        let desired_velocity = if d > 1e-9 {
            [speed * dx / d, speed * dy / d]
        } else {
            [0.0, 0.0]
        };
        Plan {
            target,
            nearest: at.nearest,
            desired_velocity,
            progress: at.progress,
            deviation: at.deviation,
        }
    }
}

/// Where a ball is on the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// The path's point taken as the ball's.
    pub nearest: [f64; 2],
    /// Distance of the ball from that point, metres.
    pub deviation: f64,
    /// Arc length from the run's start to that point, metres.
    pub progress: f64,
}

/// Faster than any ball on the board, m/s: how far along the path a ball can have come since it
/// was last located.
const MAX_BALL_SPEED: f64 = 0.5;
/// Slack of the window around the last progress, metres (backwards, and beyond the reach).
const WINDOW_SLACK: f64 = 0.005;

/// A run's progress along the path, followed from tick to tick. A ball is placed on the part of
/// the path it can have reached since it was last located, not on the nearest point of the
/// whole path: where legs of a maze's path pass close to each other, the nearest point of the
/// whole path can be on another leg, and a cut corner would be scored (and steered) against
/// it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathTracker {
    progress: Option<f64>,
    unseen_s: f64,
}

impl PathTracker {
    /// Forgets the run: the next ball is located from the run's start.
    pub fn reset(&mut self) {
        *self = PathTracker::default();
    }

    /// The progress the ball was last located at (none yet this run).
    pub fn progress(&self) -> Option<f64> {
        self.progress
    }

    /// `dt` seconds pass (whether or not the ball is located).
    pub fn advance(&mut self, dt: f64) {
        self.unseen_s += dt;
    }

    /// Locates `ball` near where it was (near the run's start the first time).
    pub fn locate(
        &mut self,
        follower: &PathFollower,
        ball: [f64; 2],
        direction: Direction,
    ) -> Located {
        let last = self.progress.unwrap_or(0.0);
        let reach = MAX_BALL_SPEED * self.unseen_s + WINDOW_SLACK;
        let at = follower.locate(ball, direction, Some([last - reach, last + reach]));
        self.progress = Some(at.progress);
        self.unseen_s = 0.0;
        at
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_ahead_in_the_run_direction() {
        let f = PathFollower::new(
            &[[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]],
            PlannerConfig {
                look_ahead: 0.02,
                speed: 0.05,
                ..PlannerConfig::default()
            },
        );
        let p = f.plan([0.05, 0.003], Direction::Forward);
        assert!((p.target[0] - 0.07).abs() < 1e-12 && p.target[1] == 0.0);
        assert!((p.deviation - 0.003).abs() < 1e-12 && (p.progress - 0.05).abs() < 1e-12);
        assert!(p.desired_velocity[0] > 0.0);
        let r = f.plan([0.05, 0.003], Direction::Reverse);
        assert!((r.target[0] - 0.03).abs() < 1e-12 && (r.progress - 0.15).abs() < 1e-12);
        assert!(r.desired_velocity[0] < 0.0);
        assert_eq!(f.start(Direction::Reverse), [0.1, 0.1]);
    }

    /// A U-shaped path whose legs pass 20 mm apart.
    fn hairpin() -> PathFollower {
        PathFollower::new(
            &[[0.0, 0.0], [0.2, 0.0], [0.2, 0.02], [0.0, 0.02]],
            PlannerConfig::default(),
        )
    }

    #[test]
    fn a_tracked_ball_stays_on_its_leg_where_another_passes_closer() {
        let f = hairpin();
        let mut tracker = PathTracker::default();
        // Along the first leg, then 14 mm off it toward the second leg.
        let mut at = None;
        for k in 0..=50 {
            tracker.advance(0.02);
            let y = if k < 40 { 0.0 } else { 0.014 };
            at = Some(tracker.locate(&f, [0.002 * k as f64, y], Direction::Forward));
        }
        let at = at.unwrap();
        assert!((at.progress - 0.1).abs() < 1e-9, "{at:?}");
        assert!((at.deviation - 0.014).abs() < 1e-9);
        // The whole path's nearest point is on the other leg, 6 mm away.
        let global = f.locate([0.1, 0.014], Direction::Forward, None);
        assert!((global.deviation - 0.006).abs() < 1e-9 && global.progress > 0.3);
    }

    #[test]
    fn a_tracked_run_in_reverse_starts_at_the_far_end() {
        let f = hairpin();
        let mut tracker = PathTracker::default();
        tracker.advance(0.02);
        let at = tracker.locate(&f, [0.0, 0.019], Direction::Reverse);
        assert!(
            at.progress < 0.01 && (at.deviation - 0.001).abs() < 1e-9,
            "{at:?}"
        );
        // After a second unseen the ball may be anywhere within half a metre of path.
        tracker.advance(1.0);
        let far = tracker.locate(&f, [0.2, 0.01], Direction::Reverse);
        assert!((far.progress - 0.21).abs() < 1e-9, "{far:?}");
        tracker.reset();
        assert_eq!(tracker.progress(), None);
    }
}
