//! What a camera is shown of the board: the plate's tilt, the ball, and the ball's recent path
//! (for a rolling shutter). The simulated board fills it (`sim::view`); the synthetic camera
//! draws it.

/// Points of a [`BallPath`]: 64 ms at 1 kHz, enough for a 30 fps webcam's exposure and readout
/// and a frame's offset within a tick.
pub const PATH_LEN: usize = 64;

/// The ball's recent path (board frame), oldest first, a point every `dt_s`, the last at the end
/// of the frame's last row's exposure: what a rolling shutter draws from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallPath {
    pub points: [[f64; 2]; PATH_LEN],
    /// The ball centre's height above the surface, metres.
    pub height: f64,
    pub dt_s: f64,
}

impl BallPath {
    /// The ball `ago_s` before the path's end (linear between points, held beyond its start).
    pub fn at(&self, ago_s: f64) -> [f64; 3] {
        let k = (ago_s / self.dt_s).clamp(0.0, (PATH_LEN - 1) as f64);
        let (i, f) = (k.floor() as usize, k.fract());
        let newer = self.points[PATH_LEN - 1 - i];
        let older = self.points[PATH_LEN - 1 - (i + 1).min(PATH_LEN - 1)];
        [
            newer[0] + f * (older[0] - newer[0]),
            newer[1] + f * (older[1] - newer[1]),
            self.height,
        ]
    }
}

/// What there is to see: the plate's tilt and the ball (board frame; `None` once it fell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardView {
    pub tilt: [f64; 2],
    /// Ball centre in the board frame, including its height above the plate, at the end of the
    /// exposure.
    pub ball: Option<[f64; 3]>,
    /// Ball centre at the start of the exposure (`None`: an instant; the ball is drawn sharp).
    pub ball_exposure_start: Option<[f64; 3]>,
    pub ball_radius: f64,
    pub time_s: f64,
    /// The ball's recent path, for a rolling shutter (`None`: the ball's start and end).
    pub ball_path: Option<BallPath>,
}

impl BoardView {
    /// The level board without a ball, at time 0 (a photo of the board alone).
    pub fn empty() -> BoardView {
        BoardView {
            tilt: [0.0, 0.0],
            ball: None,
            ball_exposure_start: None,
            ball_radius: 0.006,
            time_s: 0.0,
            ball_path: None,
        }
    }

    /// Where the frame shows the ball on average (board frame x, y; `None`: not shown): the
    /// mean of [`exposure_samples`], which spread evenly from the exposure's start to its end.
    pub fn drawn_ball(&self) -> Option<[f64; 2]> {
        self.ball.map(|end| {
            let start = self.ball_exposure_start.unwrap_or(end);
            [0, 1].map(|i| 0.5 * (start[i] + end[i]))
        })
    }
}
