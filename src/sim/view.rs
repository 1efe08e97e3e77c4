//! What a camera sees of the simulated board: the plate's tilt and the ball (none once it
//! fell). Here, so that the renderers (the vision plugin's, `board-sim`'s) need not read the
//! simulator's own parameters.

use super::board::{BoardSim, RunStatus};
use crate::camera::synthetic::PATH_LEN;
use crate::camera::{BallPath, BoardView};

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
            ball_path: seen.then(|| self.ball_path(0.0)),
        }
    }

    /// The board as a webcam's frame shows it whose last row's exposure ended `ago_s` before
    /// now (a camera not synchronised with the loop): the ball's path up to then, for the
    /// rolling shutter.
    pub fn camera_view_ago(&self, exposure_s: f64, ago_s: f64) -> BoardView {
        let mut view = self.camera_view(exposure_s);
        if let Some(path) = &mut view.ball_path {
            *path = self.ball_path(ago_s);
            let end = path.at(0.0);
            let start = path.at(exposure_s);
            view.ball = Some(end);
            view.ball_exposure_start = (exposure_s > 0.0).then_some(start);
        }
        view
    }

    /// The ball's path over the last physics steps, ending `end_ago_s` before now.
    pub fn ball_path(&self, end_ago_s: f64) -> BallPath {
        let dt = self.physics_dt();
        let shift = (end_ago_s / dt).round().max(0.0) as usize;
        BallPath {
            points: std::array::from_fn(|j| {
                self.position_ago((PATH_LEN - 1 - j + shift) as f64 * dt)
            }),
            height: self.ball().height,
            dt_s: dt,
        }
    }
}
