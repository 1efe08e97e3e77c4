//! What a camera sees of the simulated board: the plate's tilt and the ball (none once it
//! fell). Here, so that the renderers (the vision plugin's, `board-sim`'s) need not read the
//! simulator's own parameters.

use super::board::{BoardSim, RunStatus};
use crate::camera::BoardView;

impl BoardSim {
    /// The board as a camera would see it now, after an exposure of `exposure_s` seconds
    /// (the ball blurs over the way it rolled in that time).
    pub fn camera_view(&self, exposure_s: f64) -> BoardView {
        let b = self.ball();
        let seen = self.status() != RunStatus::Lost;
        let start = self.position_ago(exposure_s);
        BoardView {
            tilt: self.tilt(),
            ball: seen.then_some([b.position[0], b.position[1], b.height]),
            ball_exposure_start: (seen && exposure_s > 0.0)
                .then_some([start[0], start[1], b.height]),
            ball_radius: self.config().ball_radius,
            time_s: self.time(),
        }
    }
}
