//! The person at the board: a fallen ball is put back at the start; on a maze (runs go from
//! start to goal) so is one at the goal, and one left elsewhere while the board is held level
//! (the loop waits for it at the start).

use crate::level::Level;
use crate::runs::Directions;
use crate::sim::{BoardSim, RunStatus};

/// A fallen ball, or one at a maze's goal, is put back at the start after this long, seconds.
pub const PUT_BACK_S: f64 = 1.0;
/// On a maze, a ball left farther than this from the start (metres) while the board is held
/// level for [`LEVEL_WAIT_S`] is put at the start.
pub const AT_START_M: f64 = 0.01;
pub const LEVEL_WAIT_S: f64 = 2.0;

/// What the person has seen so far.
#[derive(Debug, Clone)]
pub struct Person {
    start: [f64; 2],
    directions: Directions,
    /// Since when the ball has been waiting to be put back, seconds.
    done_since: Option<f64>,
    /// Since when the board has been held level, seconds.
    level_since: Option<f64>,
}

impl Person {
    pub fn new(level: &Level) -> Person {
        Person {
            start: level.start,
            directions: Directions::for_level(level),
            done_since: None,
            level_since: None,
        }
    }

    /// After the step that ended at `t` seconds with the servos at `u`: puts the ball back at
    /// the start when it is due. Whether it did.
    pub fn after_step(&mut self, sim: &mut BoardSim, t: f64, u: [f64; 2]) -> bool {
        self.level_since = if u == [0.0, 0.0] {
            self.level_since.or(Some(t))
        } else {
            None
        };
        let away = {
            let p = sim.ball().position;
            (p[0] - self.start[0]).hypot(p[1] - self.start[1]) > AT_START_M
        };
        let put_back = match sim.status() {
            RunStatus::Lost => true,
            _ if self.directions == Directions::Alternate => false,
            RunStatus::GoalReached => true,
            RunStatus::Rolling => away && self.level_since.is_some_and(|s| t - s >= LEVEL_WAIT_S),
        };
        if !put_back {
            self.done_since = None;
            return false;
        }
        let since = *self.done_since.get_or_insert(t);
        if t - since < PUT_BACK_S {
            return false;
        }
        sim.reset();
        sim.place_ball(self.start, [0.0, 0.0]);
        (self.done_since, self.level_since) = (None, None);
        true
    }
}
