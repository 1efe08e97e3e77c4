//! Views of a printed checkerboard held in front of the synthetic camera, for calibrating it
//! (`labyrinth vision render --checkerboard`, then `labyrinth calibrate camera`): the same lens,
//! lighting and noise as the camera's frames of the board.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::Frame;
use super::rays::{PlaneView, Rays};
use super::synthetic::SyntheticConfig;
use crate::rng::SplitMix64;

/// A printed checkerboard: squares of `square_m`, `columns` × `rows` of them, on white paper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Checkerboard {
    pub columns: u32,
    pub rows: u32,
    pub square_m: f64,
}

impl Default for Checkerboard {
    /// 9 × 7 squares of 20 mm (8 × 6 inner corners): fits on A4 paper.
    fn default() -> Self {
        Checkerboard {
            columns: 9,
            rows: 7,
            square_m: 0.02,
        }
    }
}

const PAPER_BORDER_M: f64 = 0.015;
const BLACK: [u8; 3] = [28, 28, 30];
const WHITE: [u8; 3] = [225, 225, 220];
const TABLE: [u8; 3] = [110, 100, 90];

impl Checkerboard {
    fn size(&self) -> [f64; 2] {
        [
            self.columns as f64 * self.square_m,
            self.rows as f64 * self.square_m,
        ]
    }

    /// The colour at board point (x, y) (metres from the first square's corner).
    fn colour(&self, x: f32, y: f32) -> [u8; 3] {
        let [w, h] = self.size().map(|v| v as f32);
        let b = PAPER_BORDER_M as f32;
        if x < -b || y < -b || x > w + b || y > h + b {
            return TABLE;
        }
        if x < 0.0 || y < 0.0 || x >= w || y >= h {
            return WHITE;
        }
        let s = self.square_m as f32;
        if ((x / s) as u32 + (y / s) as u32).is_multiple_of(2) {
            BLACK
        } else {
            WHITE
        }
    }
}

/// Renders `n` views of `board` from random poses that keep it wholly in view and spread it
/// over the image (the corners of the image are where the lens distortion shows).
pub fn render_views(config: &SyntheticConfig, board: &Checkerboard, n: usize) -> Vec<Frame> {
    let k = config.intrinsics;
    let rays = Rays::new(&k, config.vignette, config.noise, config.seed);
    let mut rng = SplitMix64::new(config.seed ^ 0xc4ec);
    let [w, h] = board.size();
    let mut frames = Vec::with_capacity(n);
    let mut tries = 0;
    while frames.len() < n && tries < 100 * n {
        tries += 1;
        let rotation = Rotation3::from_euler_angles(
            0.9 * (rng.u01() - 0.5),
            0.9 * (rng.u01() - 0.5),
            0.8 * (rng.u01() - 0.5),
        );
        let distance = 0.3 + 0.25 * rng.u01();
        // Aim the board's centre anywhere in the middle 80 % of the image.
        let aim = k.normalise([
            k.width as f64 * (0.1 + 0.8 * rng.u01()),
            k.height as f64 * (0.1 + 0.8 * rng.u01()),
        ]);
        let centre = Vector3::new(aim[0], aim[1], 1.0) * distance;
        let t = centre - rotation * Vector3::new(w / 2.0, h / 2.0, 0.0);
        let b = PAPER_BORDER_M;
        let in_view = [[-b, -b], [w + b, -b], [w + b, h + b], [-b, h + b]]
            .iter()
            .all(|c| {
                let p = rotation * Vector3::new(c[0], c[1], 0.0) + t;
                let px = k.project_normalised([p.x / p.z, p.y / p.z]);
                p.z > 0.05
                    && px[0] > 2.0
                    && px[1] > 2.0
                    && px[0] < k.width as f64 - 2.0
                    && px[1] < k.height as f64 - 2.0
            });
        if !in_view {
            continue;
        }
        // The board as seen: X_board = Rᵀ(s·d − t).
        let view = PlaneView {
            m: rotation.inverse().matrix().cast::<f32>(),
            eye: (rotation.inverse() * -t).cast::<f32>().into(),
            offset: [0.0; 2],
        };
        let mut frame = Frame::new(k.width, k.height, frames.len() as f64);
        let offset = (rng.next_u64() % super::rays::NOISE_LEN as u64) as usize;
        rays.fill_supersampled(&mut frame, offset, 4, |x, y| {
            view.board_point(x, y)
                .map_or(TABLE, |p| board.colour(p[0], p[1]))
        });
        frames.push(frame);
    }
    frames
}
