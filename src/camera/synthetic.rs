//! A software renderer of the simulated board as a camera above it sees it: the light plate,
//! dark walls (their footprints), black holes, the four coloured markers, the steel ball as a
//! shaded sphere, the frame around the plate, uneven lighting, sensor noise and a little camera
//! shake. CPU only, deterministic per seed.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::Frame;
use super::pinhole::{CameraPose, Intrinsics};
use crate::level::Level;
use crate::rng::SplitMix64;

/// Colours of the red, green, blue and yellow markers.
pub const MARKER_COLOURS: [[u8; 3]; 4] =
    [[215, 35, 35], [35, 170, 60], [40, 70, 215], [235, 205, 35]];
/// Radius of a printed marker, metres.
pub const MARKER_RADIUS: f64 = 0.005;

/// Texture resolution of the plate, metres per texel.
const TEXEL: f64 = 0.00025;
const PLATE: [u8; 3] = [222, 192, 142];
const WALL: [u8; 3] = [92, 62, 38];
const HOLE: [u8; 3] = [12, 10, 8];
const FRAME_WOOD: [u8; 3] = [120, 82, 50];
const FLOOR: [u8; 3] = [40, 40, 44];
/// Width of the wooden frame around the surface, metres.
const FRAME: f64 = crate::level::validate::FRAME_WIDTH;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SyntheticConfig {
    pub intrinsics: Intrinsics,
    pub pose: CameraPose,
    /// Standard deviation of the per-pixel sensor noise, grey levels.
    pub noise: f64,
    /// Standard deviation of the per-frame camera shake, radians.
    pub shake: f64,
    /// Strength of the light's fall-off across the image (0: even).
    pub vignette: f64,
    pub seed: u64,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        SyntheticConfig {
            intrinsics: Intrinsics::default(),
            pose: CameraPose::default(),
            noise: 3.0,
            shake: 0.0005,
            vignette: 0.25,
            seed: 1,
        }
    }
}

/// What there is to see: the plate's tilt and the ball (board frame; `None` once it fell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardView {
    pub tilt: [f64; 2],
    /// Ball centre in the board frame, including its height above the plate.
    pub ball: Option<[f64; 3]>,
    pub ball_radius: f64,
    pub time_s: f64,
}

pub struct SyntheticCamera {
    config: SyntheticConfig,
    surface: [f64; 2],
    texture: Vec<[u8; 3]>,
    tex_w: usize,
    tex_h: usize,
    noise: Vec<f32>,
    rng: SplitMix64,
}

impl SyntheticCamera {
    pub fn new(level: &Level, config: SyntheticConfig) -> SyntheticCamera {
        let [w, d] = level.surface;
        // The texture covers the frame around the surface too (the markers sit there).
        let (tex_w, tex_h) = (
            ((w + 2.0 * FRAME) / TEXEL).ceil() as usize,
            ((d + 2.0 * FRAME) / TEXEL).ceil() as usize,
        );
        let mut texture = vec![PLATE; tex_w * tex_h];
        let mut rng = SplitMix64::new(config.seed);
        // Wood grain: faint stripes along x.
        for ty in 0..tex_h {
            let grain = (8.0 * ((ty as f64 * 0.05).sin() + (ty as f64 * 0.013).sin())) as i32;
            for tx in 0..tex_w {
                let (x, y) = (tx as f64 * TEXEL - FRAME, ty as f64 * TEXEL - FRAME);
                let on_surface = x >= 0.0 && y >= 0.0 && x < w && y < d;
                texture[ty * tex_w + tx] = if on_surface {
                    shade(PLATE, 1.0, grain)
                } else {
                    FRAME_WOOD
                };
            }
        }
        let mut paint =
            |centre: [f64; 2], radius: f64, colour: [u8; 3], inside: &dyn Fn(f64, f64) -> bool| {
                let (x0, x1) = (
                    ((centre[0] - radius + FRAME) / TEXEL).floor().max(0.0) as usize,
                    (((centre[0] + radius + FRAME) / TEXEL).ceil() as usize).min(tex_w),
                );
                let (y0, y1) = (
                    ((centre[1] - radius + FRAME) / TEXEL).floor().max(0.0) as usize,
                    (((centre[1] + radius + FRAME) / TEXEL).ceil() as usize).min(tex_h),
                );
                for ty in y0..y1 {
                    for tx in x0..x1 {
                        let (x, y) = (
                            (tx as f64 + 0.5) * TEXEL - FRAME,
                            (ty as f64 + 0.5) * TEXEL - FRAME,
                        );
                        if inside(x, y) {
                            texture[ty * tex_w + tx] = colour;
                        }
                    }
                }
            };
        for wall in &level.walls {
            let (a, b, half) = (wall.from, wall.to, wall.thickness / 2.0);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let centre = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            paint(centre, len / 2.0 + half, WALL, &|x, y| {
                crate::level::geometry::point_segment_distance([x, y], a, b) <= half
            });
        }
        for hole in &level.holes {
            let (c, r) = (hole.centre, hole.radius);
            paint(c, r, HOLE, &|x, y| {
                (x - c[0]).powi(2) + (y - c[1]).powi(2) <= r * r
            });
        }
        for (m, colour) in level.markers.iter().zip(MARKER_COLOURS) {
            let c = *m;
            paint(c, MARKER_RADIUS, colour, &|x, y| {
                (x - c[0]).powi(2) + (y - c[1]).powi(2) <= MARKER_RADIUS * MARKER_RADIUS
            });
        }
        let noise = (0..65_536).map(|_| rng.gauss() as f32).collect();
        SyntheticCamera {
            config,
            surface: level.surface,
            texture,
            tex_w,
            tex_h,
            noise,
            rng,
        }
    }

    pub fn config(&self) -> &SyntheticConfig {
        &self.config
    }

    /// Renders one frame.
    pub fn render(&mut self, view: &BoardView) -> Frame {
        let cfg = self.config;
        let k = cfg.intrinsics;
        let mut frame = Frame::new(k.width, k.height, view.time_s);
        let shake = Rotation3::from_euler_angles(
            cfg.shake * self.rng.gauss(),
            cfg.shake * self.rng.gauss(),
            cfg.shake * self.rng.gauss(),
        );
        let room_from_camera = cfg.pose.room_from_camera() * shake;
        let eye = Vector3::from(cfg.pose.position);
        // Plate pose: room = R·(board − pivot), R = R_y(outer)·R_x(−inner), as in the simulation.
        let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), view.tilt[0])
            * Rotation3::from_axis_angle(&Vector3::x_axis(), -view.tilt[1]);
        let pivot = Vector3::new(self.surface[0] / 2.0, self.surface[1] / 2.0, 0.0);
        let normal = rot * Vector3::z();
        let ball = view.ball.map(|b| rot * (Vector3::from(b) - pivot));
        let r2 = view.ball_radius * view.ball_radius;
        let light = Vector3::new(-0.3, 0.4, 1.0).normalize();
        let offset = (self.rng.next_u64() % 65_536) as usize;
        let (w, h) = (k.width as usize, k.height as usize);
        for py in 0..h {
            for px in 0..w {
                let dir_cam = Vector3::new(
                    (px as f64 + 0.5 - k.cx) / k.fx,
                    (py as f64 + 0.5 - k.cy) / k.fy,
                    1.0,
                );
                let dir = (room_from_camera * dir_cam).normalize();
                let mut colour = FLOOR;
                let mut hit_ball = false;
                if let Some(c) = ball {
                    let oc = eye - c;
                    let b = oc.dot(&dir);
                    let disc = b * b - (oc.norm_squared() - r2);
                    if disc > 0.0 {
                        let t = -b - disc.sqrt();
                        let n = (eye + dir * t - c) / view.ball_radius;
                        let lambert = n.dot(&light).max(0.0);
                        let reflect = dir - n * 2.0 * dir.dot(&n);
                        let spec = reflect.dot(&light).max(0.0).powi(40);
                        let v = 70.0 + 120.0 * lambert + 200.0 * spec;
                        colour = [
                            v.min(255.0) as u8,
                            v.min(255.0) as u8,
                            (v * 1.05).min(255.0) as u8,
                        ];
                        hit_ball = true;
                    }
                }
                if !hit_ball {
                    let denom = dir.dot(&normal);
                    if denom.abs() > 1e-9 {
                        let t = -eye.dot(&normal) / denom;
                        if t > 0.0 {
                            let p = rot.inverse() * (eye + dir * t) + pivot;
                            colour = self.surface_colour(p.x, p.y);
                        }
                    }
                }
                // Light falls off toward the image corners.
                let (u, v) = ((px as f64 / w as f64) - 0.4, (py as f64 / h as f64) - 0.45);
                let light_level = 1.0 - cfg.vignette * (u * u + v * v) * 2.0;
                let n = self.noise[(offset + (py * w + px) * 7919) % 65_536] as f64 * cfg.noise;
                let i = (py * w + px) * 3;
                for (out, c) in frame.rgb[i..i + 3].iter_mut().zip(colour) {
                    *out = (c as f64 * light_level + n).clamp(0.0, 255.0) as u8;
                }
            }
        }
        frame
    }

    fn surface_colour(&self, x: f64, y: f64) -> [u8; 3] {
        let [w, d] = self.surface;
        if x > -FRAME && y > -FRAME && x < w + FRAME && y < d + FRAME {
            let (tx, ty) = (
                (((x + FRAME) / TEXEL) as usize).min(self.tex_w - 1),
                (((y + FRAME) / TEXEL) as usize).min(self.tex_h - 1),
            );
            self.texture[ty * self.tex_w + tx]
        } else {
            FLOOR
        }
    }
}

fn shade(c: [u8; 3], f: f64, add: i32) -> [u8; 3] {
    c.map(|v| ((v as f64 * f) as i32 + add).clamp(0, 255) as u8)
}
