//! Following the level's fixed path: the desired point is picked on the path from the ball's
//! current position (nearest point plus a look-ahead along the path, in the run's direction),
//! and the desired state is a velocity of constant speed toward that point.

use serde::{Deserialize, Serialize};

use crate::level::geometry::{distance, nearest_on_polyline, point_at_arc_length};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannerConfig {
    /// Distance along the path from the nearest point to the desired point, metres.
    pub look_ahead: f64,
    /// Speed of the desired velocity, m/s.
    pub speed: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            look_ahead: 0.02,
            speed: 0.06,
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

/// A path and the way along it.
#[derive(Debug, Clone)]
pub struct PathFollower {
    path: Vec<[f64; 2]>,
    length: f64,
    pub config: PlannerConfig,
}

impl PathFollower {
    pub fn new(path: &[[f64; 2]], config: PlannerConfig) -> PathFollower {
        let length = path.windows(2).map(|w| distance(w[0], w[1])).sum();
        PathFollower {
            path: path.to_vec(),
            length,
            config,
        }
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

    pub fn plan(&self, ball: [f64; 2], direction: Direction) -> Plan {
        let (nearest, deviation, s) =
            nearest_on_polyline(ball, &self.path).expect("a path has points");
        let (progress, target_s) = match direction {
            Direction::Forward => (s, (s + self.config.look_ahead).min(self.length)),
            Direction::Reverse => (self.length - s, (s - self.config.look_ahead).max(0.0)),
        };
        let target = point_at_arc_length(&self.path, target_s).expect("a path has points");
        let (dx, dy) = (target[0] - ball[0], target[1] - ball[1]);
        let d = (dx * dx + dy * dy).sqrt();
        // Slow down onto the final point instead of overshooting it.
        let speed = self.config.speed * (d / self.config.look_ahead).min(1.0);
        let desired_velocity = if d > 1e-9 {
            [speed * dx / d, speed * dy / d]
        } else {
            [0.0, 0.0]
        };
        Plan {
            target,
            nearest,
            desired_velocity,
            progress,
            deviation,
        }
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
}
