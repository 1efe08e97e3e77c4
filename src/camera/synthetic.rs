//! A software renderer of the simulated board as a webcam above it sees it: the board painted
//! once ([`BoardTexture`]) and warped per frame onto the tilted plate's plane, the steel ball as
//! a shaded sphere with a highlight and a shadow, blurred over the exposure, seen through a lens
//! with radial distortion, with uneven lighting, sensor noise and a little camera shake. CPU
//! only, deterministic per seed.

use std::sync::Arc;

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use self::ball::{BallDraw, exposure_samples};
use super::board_texture::BoardTexture;
pub use super::board_texture::{MARKER_COLOURS, MARKER_HEIGHT, MARKER_RADIUS};
pub use super::board_view::{BallPath, BoardView, PATH_LEN};
use super::develop::LazyFrame;
use super::pinhole::{CameraPose, Intrinsics};
use super::rays::{PlaneView, Rays, SPAN, TexelGrid};
use super::webcam_model::{Formed, ImageFormation, WebcamModel, WebcamPreset, jpeg_round_trip};
use super::{Frame, PixelRect};
use crate::level::Level;
use crate::rng::SplitMix64;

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
    /// The printed markers' colours, in the level's order (default: red, green, blue, yellow).
    #[serde(default = "standard_marker_colours")]
    pub marker_colours: [[u8; 3]; 4],
    /// How a webcam forms the image (rolling shutter, flicker, drift, light-dependent noise,
    /// MJPEG); `None`: a global shutter and `noise` grey levels of fixed noise.
    #[serde(default)]
    pub webcam: Option<WebcamModel>,
}

fn standard_marker_colours() -> [[u8; 3]; 4] {
    MARKER_COLOURS
}

impl Default for SyntheticConfig {
    /// A typical webcam (its lens distortion included) half a metre above the board.
    fn default() -> Self {
        SyntheticConfig {
            intrinsics: Intrinsics::webcam(),
            pose: CameraPose::default(),
            noise: 3.0,
            shake: 0.0005,
            vignette: 0.25,
            seed: 1,
            marker_colours: MARKER_COLOURS,
            webcam: None,
        }
    }
}

impl SyntheticConfig {
    /// The default camera forming its image as `preset` does.
    pub fn webcam(preset: WebcamPreset, seed: u64) -> SyntheticConfig {
        SyntheticConfig {
            seed,
            webcam: Some(preset.model()),
            ..SyntheticConfig::default()
        }
    }
}

mod ball;

/// Sub-frames the ball is drawn at over an exposure.
const BLUR_SAMPLES: usize = 6;
/// Direction toward the light, room frame.
const LIGHT: [f64; 3] = [-0.3, 0.4, 1.0];

/// A camera over one level: what it paints with, shared by the frames it takes, and its random
/// draws.
pub struct SyntheticCamera {
    painter: Arc<Painter>,
    rng: SplitMix64,
    /// The webcam's drift, drawn frame by frame.
    formation: Option<ImageFormation>,
}

/// What a synthetic camera paints with: the board painted once, its rays through the lens, the
/// webcam's image formation.
pub struct Painter {
    config: SyntheticConfig,
    surface: [f64; 2],
    texture: BoardTexture,
    markers: Vec<[f64; 2]>,
    rays: Rays,
    formation: Option<ImageFormation>,
}

impl std::ops::Deref for SyntheticCamera {
    type Target = Painter;

    fn deref(&self) -> &Painter {
        &self.painter
    }
}

impl SyntheticCamera {
    pub fn new(level: &Level, config: SyntheticConfig) -> SyntheticCamera {
        let formation = config.webcam.map(|m| ImageFormation::new(m, config.seed));
        let painter = Painter {
            config,
            surface: level.surface,
            texture: BoardTexture::paint(level),
            markers: level.markers.clone(),
            rays: Rays::new(
                &config.intrinsics,
                config.vignette,
                // A webcam's noise depends on the light: its image formation adds it.
                if config.webcam.is_some() {
                    0.0
                } else {
                    config.noise
                },
                config.seed,
            ),
            formation: formation.clone(),
        };
        SyntheticCamera {
            painter: Arc::new(painter),
            rng: SplitMix64::new(config.seed),
            formation,
        }
    }

    /// Takes a frame of `view`, to be painted as it is read.
    pub fn take(&mut self, view: &BoardView) -> LazyFrame {
        let exposure = self.expose(view);
        LazyFrame::new(self.painter.clone(), exposure)
    }

    /// Renders one frame.
    pub fn render(&mut self, view: &BoardView) -> Frame {
        let exposure = self.expose(view);
        let k = self.config.intrinsics;
        let mut frame = Frame::new(k.width, k.height, view.time_s);
        self.paint(&exposure, &mut frame, PixelRect::whole(k.width, k.height));
        if let Some(m) = &self.config.webcam {
            jpeg_round_trip(&mut frame, m.jpeg_quality);
        }
        frame
    }

    /// Takes a frame of `view`: its random draws (the shake, the noise's phase, the webcam's
    /// drift) and what it shows, to be painted whole or in parts ([`SyntheticCamera::paint`]).
    pub fn expose(&mut self, view: &BoardView) -> Exposure {
        let cfg = self.config;
        let k = cfg.intrinsics;
        let shake = Rotation3::from_euler_angles(
            cfg.shake * self.rng.gauss(),
            cfg.shake * self.rng.gauss(),
            cfg.shake * self.rng.gauss(),
        );
        let room_from_camera = cfg.pose.room_from_camera() * shake;
        let eye = Vector3::from(cfg.pose.position);
        let (plate, plate_view) = self.plate_view(view.tilt, &room_from_camera);
        let pivot = self.pivot();
        let noise_offset = (self.rng.next_u64() % super::rays::NOISE_LEN as u64) as usize;
        let grid = self.rays.texel_grid(&plate_view, &self.texture, SPAN);
        let ball = view.ball.map(|end| BallDraw {
            rows: (0..k.height as usize)
                .map(|row| {
                    self.row_samples(view, row, end)
                        .map(|b| plate * (Vector3::from(b) - pivot))
                })
                .collect(),
            radius: view.ball_radius,
            board_end: end,
            eye,
            room_from_camera: *room_from_camera.matrix(),
            light: Vector3::from(LIGHT).normalize(),
        });
        let formed = self.formation.as_mut().map(|f| f.draw());
        Exposure {
            time_s: view.time_s,
            plate_view,
            grid,
            noise_offset,
            ball,
            formed,
        }
    }
}

impl Painter {
    pub fn config(&self) -> &SyntheticConfig {
        &self.config
    }

    /// Paints `rect` of `exposure` into `frame` (of the camera's size) as the webcam forms it,
    /// before its JPEG round trip: the same pixels there whatever else is painted.
    pub fn paint(&self, exposure: &Exposure, frame: &mut Frame, rect: PixelRect) {
        let e = exposure;
        self.rays.fill_plane(
            frame,
            e.noise_offset,
            (&e.plate_view, &e.grid),
            &self.texture,
            rect,
        );
        self.draw_markers(frame, &e.plate_view, e.noise_offset, rect);
        if let Some(ball) = &e.ball {
            self.draw_ball(frame, ball, &e.plate_view, e.noise_offset, rect);
        }
        if let (Some(formation), Some(formed)) = (&self.formation, &e.formed) {
            formation.apply(formed, frame, e.time_s, rect);
        }
    }

    /// The ball's centres over row `row`'s exposure (board frame): with a rolling shutter and a
    /// path, the row's own window; otherwise the exposure's start to `end`.
    fn row_samples(&self, view: &BoardView, row: usize, end: [f64; 3]) -> [[f64; 3]; BLUR_SAMPLES] {
        match (&self.config.webcam, &view.ball_path) {
            (Some(m), Some(path)) => {
                let rows = self.config.intrinsics.height as usize;
                // The row's exposure ends this long before the last row's.
                let end_ago = m.readout_s - m.row_start_s(row, rows);
                std::array::from_fn(|i| {
                    let s = (i as f64 + 0.5) / BLUR_SAMPLES as f64;
                    path.at(end_ago + m.exposure_s * (1.0 - s))
                })
            }
            _ => exposure_samples(view.ball_exposure_start.unwrap_or(end), end),
        }
    }

    /// Where the frame shows the ball on average (board frame; `None`: not shown): with a
    /// rolling shutter, the mean over the exposure of the row the ball's centre is imaged on.
    pub fn drawn_ball(&self, view: &BoardView) -> Option<[f64; 2]> {
        let end = view.ball?;
        if self.config.webcam.is_none() || view.ball_path.is_none() {
            return view.drawn_ball();
        }
        let room_from_camera = self.config.pose.room_from_camera();
        let (_, plane) = self.plate_view(view.tilt, &room_from_camera);
        let rows = self.config.intrinsics.height as usize;
        let row = self.pixel_of(&plane, end).map_or(rows / 2, |(p, _)| {
            p[1].clamp(0.0, (rows - 1) as f64) as usize
        });
        let samples = self.row_samples(view, row, end);
        let n = samples.len() as f64;
        Some([0, 1].map(|i| samples.iter().map(|s| s[i]).sum::<f64>() / n))
    }

    /// The plate's pivot, board frame: the surface's centre.
    fn pivot(&self) -> Vector3<f64> {
        Vector3::new(self.surface[0] / 2.0, self.surface[1] / 2.0, 0.0)
    }

    /// The plate's rotation at `tilt` and the plane the camera sees of it.
    fn plate_view(
        &self,
        tilt: [f64; 2],
        room_from_camera: &Rotation3<f64>,
    ) -> (Rotation3<f64>, PlaneView) {
        // Plate pose: room = R·(board − pivot), R = R_y(outer)·R_x(−inner), as in the simulation.
        let plate = Rotation3::from_axis_angle(&Vector3::y_axis(), tilt[0])
            * Rotation3::from_axis_angle(&Vector3::x_axis(), -tilt[1]);
        let eye = Vector3::from(self.config.pose.position);
        let pivot = self.pivot();
        let view = PlaneView {
            m: (plate.inverse() * room_from_camera).matrix().cast::<f32>(),
            eye: (plate.inverse() * eye).cast::<f32>().into(),
            offset: [pivot.x as f32, pivot.y as f32],
        };
        (plate, view)
    }

    /// The markers, on the frame's top: a plane `MARKER_HEIGHT` above the surface.
    fn draw_markers(
        &self,
        frame: &mut Frame,
        plate: &PlaneView,
        noise_offset: usize,
        rect: PixelRect,
    ) {
        let k = self.config.intrinsics;
        let h = MARKER_HEIGHT as f32;
        let raised = PlaneView {
            m: plate.m,
            eye: [plate.eye[0], plate.eye[1], plate.eye[2] - h],
            offset: plate.offset,
        };
        let r = MARKER_RADIUS as f32;
        for (m, colour) in self.markers.iter().zip(self.config.marker_colours) {
            let (mx, my) = (m[0] as f32, m[1] as f32);
            // The marker's image box: where the plane's rays hit within reach of it.
            let Some((centre, depth)) = self.pixel_of(plate, [m[0], m[1], MARKER_HEIGHT]) else {
                continue;
            };
            // The disc's image radius with room for the slant and the lens, and a pixel's edge.
            let reach = 1.5 * k.fx * MARKER_RADIUS / (depth - MARKER_RADIUS).max(0.01) + 3.0;
            let clamp = |v: f64, n: u32| v.clamp(0.0, n as f64) as usize;
            let (y0, y1) = (
                clamp(centre[1] - reach, k.height).max(rect.y0 as usize),
                clamp(centre[1] + reach, k.height).min(rect.y1 as usize),
            );
            let (x0, x1) = (
                clamp(centre[0] - reach, k.width).max(rect.x0 as usize),
                clamp(centre[0] + reach, k.width).min(rect.x1 as usize),
            );
            for py in y0..y1 {
                for px in x0..x1 {
                    let [x, y] = self.rays.normalised(px, py);
                    if let Some(p) = raised.board_point(x, y)
                        && (p[0] - mx).powi(2) + (p[1] - my).powi(2) <= r * r
                    {
                        self.rays.put(frame, px, py, colour, noise_offset);
                    }
                }
            }
        }
    }

    /// The pixel a point in the plate's frame (board metres, z above the surface) is seen at,
    /// and its depth along the camera's axis, metres.
    fn pixel_of(&self, plate: &PlaneView, p: [f64; 3]) -> Option<([f64; 2], f64)> {
        // Plate frame → camera ray: M maps camera rays into the plate frame, so Mᵀ back.
        let m = plate.m.cast::<f64>();
        let eye = Vector3::new(
            plate.eye[0] as f64,
            plate.eye[1] as f64,
            plate.eye[2] as f64,
        );
        let offset = Vector3::new(plate.offset[0] as f64, plate.offset[1] as f64, 0.0);
        let d = m.transpose() * (Vector3::from(p) - offset - eye);
        (d.z > 1e-6).then(|| {
            let pixel = self
                .config
                .intrinsics
                .project_normalised([d.x / d.z, d.y / d.z]);
            (pixel, d.z)
        })
    }
}

/// A frame taken and not yet painted: its draws and what it shows.
pub struct Exposure {
    time_s: f64,
    plate_view: PlaneView,
    grid: TexelGrid,
    noise_offset: usize,
    ball: Option<BallDraw>,
    formed: Option<Formed>,
}

impl Exposure {
    /// The time the frame was taken (its first row's exposure's start), seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::level::find_level;

    /// A ball rolling fast along x: with a rolling shutter its lower rows, exposed later, show
    /// it farther on (a skew of about v · readout · rows/height); a global shutter shows none.
    #[test]
    fn a_rolling_shutter_skews_a_moving_ball() {
        let level = find_level("flat-sine").unwrap();
        let speed = 3.0;
        let dt = 0.001;
        let points: [[f64; 2]; PATH_LEN] =
            std::array::from_fn(|j| [0.02 + speed * dt * j as f64, 0.12]);
        let end = points[PATH_LEN - 1];
        let view = BoardView {
            tilt: [0.0; 2],
            ball: Some([end[0], end[1], 0.006]),
            ball_exposure_start: Some([end[0] - speed * 0.001, end[1], 0.006]),
            ball_radius: 0.006,
            time_s: 0.0,
            ball_path: Some(BallPath {
                points,
                height: 0.006,
                dt_s: dt,
            }),
        };
        let webcam = WebcamModel {
            exposure_s: 0.001,
            ..WebcamPreset::Vga30.model()
        };
        let skew = |webcam: Option<WebcamModel>| {
            let config = SyntheticConfig {
                webcam,
                noise: 0.0,
                shake: 0.0,
                ..SyntheticConfig::default()
            };
            let frame = SyntheticCamera::new(&level, config).render(&view);
            // The ball's grey pixels (the plate is tan, the ink dark): per row, their mean x.
            let rows: Vec<(f64, f64)> = (0..frame.height)
                .filter_map(|y| {
                    let xs: Vec<f64> = (0..frame.width)
                        .filter(|&x| {
                            let [r, g, b] = frame.pixel(x, y);
                            let (r, g, b) = (r as i32, g as i32, b as i32);
                            (r - b).abs() < 25 && (g - b).abs() < 25 && r > 90
                        })
                        .map(f64::from)
                        .collect();
                    (xs.len() >= 4).then(|| (y as f64, xs.iter().sum::<f64>() / xs.len() as f64))
                })
                .collect();
            assert!(rows.len() >= 10, "the ball spans {} rows", rows.len());
            let (top, bottom) = (&rows[..4], &rows[rows.len() - 4..]);
            let mean = |r: &[(f64, f64)]| r.iter().map(|p| p.1).sum::<f64>() / r.len() as f64;
            mean(bottom) - mean(top)
        };
        // The sphere's perspective and blur make its ends differ even at an instant: the rolling
        // shutter adds about v · readout · (rows apart) / height, 3 px here.
        let (rolling, global) = (skew(Some(webcam)), skew(None));
        assert!(
            (rolling - global).abs() > 1.5,
            "rolling shutter skew {rolling} px, global {global} px"
        );
    }

    #[test]
    fn interpolated_texels_match_the_exact_rays() {
        let level = find_level("brio-medium").unwrap();
        let camera = SyntheticCamera::new(&level, SyntheticConfig::default());
        let room_from_camera = camera.config.pose.room_from_camera();
        let mut worst: f64 = 0.0;
        for tilt in [[0.0, 0.0], [0.1, -0.1], [-0.17, 0.12]] {
            let (_, plane) = camera.plate_view(tilt, &room_from_camera);
            let (rays, texture) = (&camera.rays, &camera.texture);
            let every_pixel = rays.texel_grid(&plane, texture, 1);
            let coarse = rays.texel_grid(&plane, texture, SPAN);
            for py in (0..rays.height()).step_by(7) {
                let mut exact = Vec::new();
                rays.along_row(&every_pixel, &plane, texture, py, 0..usize::MAX, |_, t| {
                    exact.push(t)
                });
                rays.along_row(&coarse, &plane, texture, py, 0..usize::MAX, |px, t| {
                    let e = exact[px];
                    // Pixels beyond the plane's horizon have no texel to compare.
                    if e[0] != i32::MIN {
                        let off = (t[0] - e[0]).abs().max((t[1] - e[1]).abs());
                        worst = worst.max(off as f64 / 65536.0);
                    }
                });
            }
        }
        // Well below the half texel the nearest-texel look-up itself rounds by.
        assert!(worst < 0.15, "{worst} texels off");
    }
}
