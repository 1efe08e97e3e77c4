//! The steel ball in a synthetic frame: a shaded sphere with its highlight and shadow, averaged
//! over the exposure's sub-frames of each image row (motion blur, the rolling shutter).

use nalgebra::{Matrix3, Vector3};

use super::{BLUR_SAMPLES, Painter};
use crate::camera::rays::PlaneView;
use crate::camera::{Frame, PixelRect};

impl Painter {
    /// Redraws the pixels around the ball: its shadow on the plate, and the sphere averaged
    /// over the exposure's sub-frames (motion blur).
    pub(super) fn draw_ball(
        &self,
        frame: &mut Frame,
        ball: &BallDraw,
        plate: &PlaneView,
        noise_offset: usize,
        rect: PixelRect,
    ) {
        let k = self.config.intrinsics;
        let camera_from_room = ball.room_from_camera.transpose();
        // The image box the ball and its shadow can cover (over every row's samples).
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        let n_rows = ball.rows.len();
        let corners = [0, n_rows / 2, n_rows.saturating_sub(1)];
        for c in corners.iter().flat_map(|&r| ball.rows[r].iter()) {
            let p = camera_from_room * (c - ball.eye);
            if p.z <= ball.radius {
                return;
            }
            let px = k.project_normalised([p.x / p.z, p.y / p.z]);
            let reach = 2.5 * k.fx * ball.radius / p.z + 3.0;
            (x0, y0) = (x0.min(px[0] - reach), y0.min(px[1] - reach));
            (x1, y1) = (x1.max(px[0] + reach), y1.max(px[1] + reach));
        }
        let (w, h) = (k.width as f64, k.height as f64);
        let clamp = |v: f64, n: f64| v.clamp(0.0, n) as usize;
        let (x0, x1, y0, y1) = (
            clamp(x0, w).max(rect.x0 as usize),
            clamp(x1, w).min(rect.x1 as usize),
            clamp(y0, h).max(rect.y0 as usize),
            clamp(y1, h).min(rect.y1 as usize),
        );
        let r2 = ball.radius * ball.radius;
        // The shadow falls away from the light, about a radius from the contact point.
        let lz = ball.light.z.max(0.2);
        let shadow = [
            (ball.board_end[0] - ball.light.x / lz * ball.board_end[2]) as f32,
            (ball.board_end[1] - ball.light.y / lz * ball.board_end[2]) as f32,
        ];
        let shadow_r = (1.1 * ball.radius) as f32;
        for py in y0..y1 {
            let samples = &ball.rows[py];
            // A ray farther than this from the samples' middle misses every sample's sphere.
            let middle = samples.iter().sum::<Vector3<f64>>() / samples.len() as f64;
            let spread = samples
                .iter()
                .map(|c| (c - middle).norm())
                .fold(0.0, f64::max);
            let reach2 = (ball.radius + spread).powi(2);
            let om = ball.eye - middle;
            for px in x0..x1 {
                let [x, y] = self.rays.normalised(px, py);
                let surface = match plate.board_point(x, y) {
                    Some(p) => {
                        let c = self.texture.at(p[0], p[1]);
                        let d = ((p[0] - shadow[0]).powi(2) + (p[1] - shadow[1]).powi(2)).sqrt()
                            / shadow_r;
                        let dark = 0.45 * (1.0 - ((d - 0.7) / 0.6).clamp(0.0, 1.0));
                        c.map(|v| (v as f32 * (1.0 - dark)) as u8)
                    }
                    None => crate::camera::board_texture::FLOOR,
                };
                let dir =
                    (ball.room_from_camera * Vector3::new(x as f64, y as f64, 1.0)).normalize();
                if om.norm_squared() - om.dot(&dir).powi(2) > reach2 {
                    self.rays.put(frame, px, py, surface, noise_offset);
                    continue;
                }
                let mut sum = [0.0f64; 3];
                for c in samples {
                    let oc = ball.eye - c;
                    let b = oc.dot(&dir);
                    let disc = b * b - (oc.norm_squared() - r2);
                    let colour = if disc > 0.0 {
                        let t = -b - disc.sqrt();
                        let n = (ball.eye + dir * t - c) / ball.radius;
                        let lambert = n.dot(&ball.light).max(0.0);
                        let reflect = dir - n * 2.0 * dir.dot(&n);
                        let spec = reflect.dot(&ball.light).max(0.0).powi(40);
                        // Polished steel: grey, a bright highlight, no tint.
                        let v = (60.0 + 120.0 * lambert + 220.0 * spec).min(255.0);
                        [v; 3]
                    } else {
                        surface.map(f64::from)
                    };
                    for (s, v) in sum.iter_mut().zip(colour) {
                        *s += v;
                    }
                }
                let n = samples.len() as f64;
                let colour = sum.map(|s| (s / n) as u8);
                self.rays.put(frame, px, py, colour, noise_offset);
            }
        }
    }
}

/// What the ball looks like over one frame.
pub(super) struct BallDraw {
    /// Ball centres over each image row's exposure, room frame.
    pub(super) rows: Vec<[Vector3<f64>; BLUR_SAMPLES]>,
    pub(super) radius: f64,
    /// The ball's centre at the exposure's end, board frame (for its shadow).
    pub(super) board_end: [f64; 3],
    pub(super) eye: Vector3<f64>,
    pub(super) room_from_camera: Matrix3<f64>,
    pub(super) light: Vector3<f64>,
}

/// Ball centres spread evenly from the exposure's start to its end.
pub(super) fn exposure_samples(start: [f64; 3], end: [f64; 3]) -> [[f64; 3]; BLUR_SAMPLES] {
    std::array::from_fn(|i| {
        let s = (i as f64 + 0.5) / BLUR_SAMPLES as f64;
        [0, 1, 2].map(|k| start[k] + s * (end[k] - start[k]))
    })
}
