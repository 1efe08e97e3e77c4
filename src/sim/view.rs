//! What a camera sees of the simulated board: the plate's tilt and the ball (none once it
//! fell). Here, so that the renderers (the vision plugin's, `board-sim`'s) need not read the
//! simulator's own parameters.

use super::board::{BoardSim, RunStatus};
use crate::camera::BoardView;

impl BoardSim {
    /// The board as a camera would see it now.
    pub fn camera_view(&self) -> BoardView {
        let b = self.ball();
        BoardView {
            tilt: self.tilt(),
            ball: (self.status() != RunStatus::Lost).then_some([
                b.position[0],
                b.position[1],
                b.height,
            ]),
            ball_radius: self.config().ball_radius,
            time_s: self.time(),
        }
    }
}
