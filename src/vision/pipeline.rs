//! The paper's pipeline from pixels to the ball's position: markers → homography → rectified top
//! view → approximate median background → background subtraction → ball blob → correction for
//! the ball's centre standing a radius above the plate → board coordinates. The ball is tracked:
//! the next frame is searched in a window around where it is heading, and the whole board only
//! when it is not found there; the background model is updated a stripe of rows per frame.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::background::{Background, FAST_START_FRAMES};
use super::ball::{BallSearch, Blob, Foreground, median, paint_out};
use super::homography::Homography;
use super::markers::{MarkerColours, MarkerState, MarkerTracker};
use super::rectify::{RectGrid, Region, frame_pixels_read, rectify};
use crate::camera::{Frame, FramePixels, Intrinsics};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisionConfig {
    /// The camera's calibration (`labyrinth calibrate camera`). Without one, the focal length
    /// is estimated from the markers' homography (square pixels, principal point at the image
    /// centre) and the lens is taken to be free of distortion.
    #[serde(default)]
    pub intrinsics: Option<Intrinsics>,
    /// Resolution of the rectified top view, metres per pixel.
    pub metres_per_pixel: f64,
    pub ball_radius: f64,
    /// Height of the markers above the playing surface, metres (on a board's frame they stand
    /// higher than the surface the ball rolls on; measure yours).
    #[serde(default = "default_marker_height")]
    pub marker_height_m: f64,
    /// Grey-level difference from the background that counts as foreground.
    pub threshold: u8,
    /// Background contrast (sum of central differences) above which a pixel is a maze edge and
    /// its differences are ignored.
    pub edge_contrast: i32,
    /// Frames a homography may be reused while markers are missing.
    pub max_homography_age: u32,
    /// The markers' colours (default: red, green, blue, yellow).
    #[serde(default)]
    pub markers: MarkerColours,
}

impl Default for VisionConfig {
    fn default() -> Self {
        VisionConfig {
            intrinsics: None,
            metres_per_pixel: 0.001,
            ball_radius: 0.006,
            marker_height_m: default_marker_height(),
            threshold: 22,
            edge_contrast: 30,
            max_homography_age: 50,
            markers: MarkerColours::Standard,
        }
    }
}

/// On the frame of the game's board and of the synthetic camera's, 12 mm above the surface.
fn default_marker_height() -> f64 {
    crate::camera::synthetic::MARKER_HEIGHT
}

/// What the pipeline made of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Ball centre in the board frame, metres; `None` when not seen.
    pub position: Option<[f64; 2]>,
    /// Share of the ball's disc that was foreground, 0–1.
    pub confidence: f64,
    pub markers: [MarkerState; 4],
    /// Frames since the homography was last computed from four markers (0: this frame).
    pub homography_age: u32,
}

/// Stripes the background model's rows are updated in, one per frame.
const BACKGROUND_STRIPES: usize = 8;
/// Homographies the focal length estimate averages before it is kept.
const FOCAL_SAMPLES: u32 = 100;

/// Where the ball was seen last frame and how far it moved since the frame before (rectified
/// pixels).
#[derive(Debug, Clone, Copy)]
struct Track {
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
}

pub struct Vision {
    config: VisionConfig,
    markers_board: Vec<[f64; 2]>,
    surface: [f64; 2],
    tracker: MarkerTracker,
    homography: Option<Homography>,
    homography_age: u32,
    background: Background,
    rectified: Vec<u8>,
    grid: RectGrid,
    search: BallSearch,
    track: Option<Track>,
    stripe: usize,
    /// Sum and count of the focal lengths estimated from homographies (no calibration).
    focal: (f64, u32),
    image_size: [f64; 2],
}

impl Vision {
    /// A pipeline for a board of `surface` size with markers at `markers` (board frame).
    pub fn new(config: VisionConfig, surface: [f64; 2], markers: &[[f64; 2]]) -> Vision {
        let margin = (0.010 / config.metres_per_pixel).ceil() as usize;
        let grid = RectGrid {
            width: (surface[0] / config.metres_per_pixel).round() as usize + 2 * margin,
            height: (surface[1] / config.metres_per_pixel).round() as usize + 2 * margin,
            metres_per_pixel: config.metres_per_pixel,
            margin,
        };
        Vision {
            config,
            markers_board: markers.to_vec(),
            surface,
            tracker: MarkerTracker {
                colours: config.markers,
                ..MarkerTracker::new()
            },
            homography: None,
            homography_age: 0,
            background: Background::new(grid.width, grid.height),
            rectified: vec![0; grid.width * grid.height],
            grid,
            search: BallSearch::default(),
            track: None,
            stripe: 0,
            focal: (0.0, 0),
            image_size: [0.0; 2],
        }
    }

    /// The rectified top view (grey, `rect_size()`): the parts sampled in recent frames.
    pub fn rectified(&self) -> &[u8] {
        &self.rectified
    }

    pub fn rect_size(&self) -> (usize, usize) {
        (self.grid.width, self.grid.height)
    }

    /// The focal length in use when there is no calibration (estimated from the markers), or
    /// `None` when calibrated or not estimated yet.
    pub fn estimated_focal_length(&self) -> Option<f64> {
        (self.config.intrinsics.is_none() && self.focal.1 > 0)
            .then(|| self.focal.0 / self.focal.1 as f64)
    }

    pub fn process(&mut self, frame: &Frame) -> Detection {
        let mut frame = frame;
        self.process_pixels(&mut frame)
    }

    /// As [`Vision::process`], asking `frame` for each part of it before reading it (a camera
    /// that renders may paint only those).
    pub fn process_pixels(&mut self, frame: &mut dyn FramePixels) -> Detection {
        let size = [frame.frame().width, frame.frame().height];
        self.image_size = size.map(f64::from);
        let mut seen = self.tracker.detect_in(frame);
        if let Some(k) = &self.config.intrinsics {
            // The homography maps the board to an ideal pinhole image.
            seen = seen.map(|p| p.map(|p| k.undistort(p)));
        }
        let mut states = seen.map(|p| {
            if p.is_some() {
                MarkerState::Seen
            } else {
                MarkerState::Missing
            }
        });
        if let Some(bad) = self.bad_marker(&seen) {
            seen[bad] = None;
            states[bad] = MarkerState::Rejected;
            self.tracker.last[bad] = None;
        }
        if let Some((bad, at)) = self.out_of_place_marker(&seen) {
            seen[bad] = None;
            states[bad] = MarkerState::Rejected;
            let at = match &self.config.intrinsics {
                Some(k) => k.distort(at),
                None => at,
            };
            self.tracker.last[bad] = Some(at);
            self.tracker.wide[bad] = true;
        }
        self.update_homography(&seen);
        let nothing = Detection {
            position: None,
            confidence: 0.0,
            markers: states,
            homography_age: self.homography_age,
        };
        let Some(h) = self
            .homography
            .filter(|_| self.homography_age <= self.config.max_homography_age)
        else {
            return nothing;
        };
        let blob = if self.background.is_initialised() {
            self.track_ball(frame, &h)
        } else {
            self.start_background(frame, &h)
        };
        let Some(blob) = blob else {
            return nothing;
        };
        let on_plate = self.grid.board_point(blob.x, blob.y);
        Detection {
            position: Some(self.correct_height(&h, on_plate)),
            confidence: blob.fill,
            markers: states,
            homography_age: self.homography_age,
        }
    }

    fn update_homography(&mut self, seen: &[Option<[f64; 2]>; 4]) {
        let all: Option<Vec<[f64; 2]>> = seen.iter().copied().collect();
        match all.and_then(|image| Homography::from_points(&self.markers_board, &image)) {
            Some(h) => {
                self.homography = Some(h);
                self.homography_age = 0;
                if self.config.intrinsics.is_none() && self.focal.1 < FOCAL_SAMPLES {
                    let centre = [self.image_size[0] / 2.0, self.image_size[1] / 2.0];
                    if let Some(f) = h.focal_length(centre) {
                        self.focal = (self.focal.0 + f, self.focal.1 + 1);
                    }
                }
            }
            None => {
                self.homography_age = self.homography_age.saturating_add(1);
                // With three markers, the missing one is put where the last homography had it,
                // moved as the other three moved: the plate's tilt and the camera's shake show
                // in the image mostly as such shifts.
                if let Some(old) = self.homography
                    && seen.iter().filter(|p| p.is_some()).count() == 3
                {
                    let shifts: Vec<[f64; 2]> = seen
                        .iter()
                        .zip(&self.markers_board)
                        .filter_map(|(p, b)| p.map(|p| (p, old.apply(*b))))
                        .map(|(p, q)| [p[0] - q[0], p[1] - q[1]])
                        .collect();
                    let mean = [
                        shifts.iter().map(|s| s[0]).sum::<f64>() / 3.0,
                        shifts.iter().map(|s| s[1]).sum::<f64>() / 3.0,
                    ];
                    let image: Vec<[f64; 2]> = seen
                        .iter()
                        .zip(&self.markers_board)
                        .map(|(p, b)| {
                            p.unwrap_or_else(|| {
                                let q = old.apply(*b);
                                [q[0] + mean[0], q[1] + mean[1]]
                            })
                        })
                        .collect();
                    if let Some(h) = Homography::from_points(&self.markers_board, &image) {
                        self.homography = Some(h);
                    }
                }
            }
        }
    }

    fn rectify(&mut self, frame: &mut dyn FramePixels, h: &Homography, region: Region) {
        let lens = self.config.intrinsics.as_ref();
        let size = [frame.frame().width, frame.frame().height];
        frame.need(frame_pixels_read(h, lens, &self.grid, region, size));
        rectify(
            frame.frame(),
            h,
            lens,
            &self.grid,
            region,
            &mut self.rectified,
        );
    }

    fn ball_side(&self) -> usize {
        ((2.0 * self.config.ball_radius / self.config.metres_per_pixel).round() as usize).max(3)
    }

    /// The first frame: the background model starts from it, with a ball that already lies on
    /// the board found by its look (brighter than the board in this channel) and painted out.
    fn start_background(&mut self, frame: &mut dyn FramePixels, h: &Homography) -> Option<Blob> {
        self.rectify(frame, h, self.grid.all());
        let level = median(&self.rectified) as i32 + 2 * self.config.threshold as i32;
        let blob = self.search.find(
            &self.rectified,
            &self.grid,
            self.grid.all(),
            self.ball_side(),
            &Foreground::Level(level),
        );
        let mut first = self.rectified.clone();
        if let Some(b) = blob {
            let radius = 1.6 * self.config.ball_radius / self.config.metres_per_pixel;
            paint_out(&mut first, &self.grid, b.x, b.y, radius);
        }
        self.background.update(&first, None);
        self.track = blob.map(|b| Track {
            x: b.x,
            y: b.y,
            vx: 0.0,
            vy: 0.0,
        });
        blob
    }

    /// Background subtraction, near the ball's predicted position first, then over the whole
    /// board; then this frame's share of the background update.
    fn track_ball(&mut self, frame: &mut dyn FramePixels, h: &Homography) -> Option<Blob> {
        let side = self.ball_side();
        let all = self.grid.all();
        let mut whole_done = false;
        let mut blob = None;
        if let Some(t) = self.track {
            let reach = (2 * side + 8) as f64;
            let (px, py) = (t.x + t.vx, t.y + t.vy);
            let clip = |v: f64, n: usize| v.clamp(0.0, n as f64) as usize;
            let window = Region {
                x0: clip(px - reach, all.x1),
                y0: clip(py - reach, all.y1),
                x1: clip(px + reach, all.x1),
                y1: clip(py + reach, all.y1),
            };
            self.rectify(frame, h, window);
            blob = self.find(window, side);
        }
        if blob.is_none() {
            self.rectify(frame, h, all);
            whole_done = true;
            blob = self.find(all, side);
        }
        self.track = blob.map(|b| {
            let (vx, vy) = self.track.map_or((0.0, 0.0), |t| (b.x - t.x, b.y - t.y));
            Track {
                x: b.x,
                y: b.y,
                vx,
                vy,
            }
        });
        let keep_out = blob.map(|b| {
            (
                b.x,
                b.y,
                1.6 * self.config.ball_radius / self.config.metres_per_pixel,
            )
        });
        let rows = if self.background.frames() < FAST_START_FRAMES {
            0..all.y1
        } else {
            let n = all.y1.div_ceil(BACKGROUND_STRIPES);
            self.stripe = (self.stripe + 1) % BACKGROUND_STRIPES;
            (self.stripe * n).min(all.y1)..((self.stripe + 1) * n).min(all.y1)
        };
        if !whole_done {
            let stripe = Region {
                y0: rows.start,
                y1: rows.end,
                ..all
            };
            self.rectify(frame, h, stripe);
        }
        self.background.update_rows(&self.rectified, rows, keep_out);
        blob
    }

    fn find(&mut self, region: Region, side: usize) -> Option<Blob> {
        let foreground = Foreground::Background {
            model: self.background.model(),
            threshold: self.config.threshold as i32,
            edge_contrast: self.config.edge_contrast,
        };
        self.search
            .find(&self.rectified, &self.grid, region, side, &foreground)
    }

    /// A marker whose image shift since the last homography disagrees with the other three's
    /// (which agree among themselves): a misdetection, e.g. something red near the red marker.
    fn bad_marker(&self, seen: &[Option<[f64; 2]>; 4]) -> Option<usize> {
        let old = self.homography?;
        let shifts: Vec<[f64; 2]> = seen
            .iter()
            .zip(&self.markers_board)
            .map(|(p, b)| {
                p.map(|p| (p, old.apply(*b)))
                    .map(|(p, q)| [p[0] - q[0], p[1] - q[1]])
            })
            .collect::<Option<Vec<_>>>()?;
        let off = |k: usize, without: &[usize]| {
            let others: Vec<&[f64; 2]> = shifts
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k && !without.contains(i))
                .map(|(_, s)| s)
                .collect();
            let n = others.len() as f64;
            let mean = [
                others.iter().map(|s| s[0]).sum::<f64>() / n,
                others.iter().map(|s| s[1]).sum::<f64>() / n,
            ];
            (shifts[k][0] - mean[0]).hypot(shifts[k][1] - mean[1])
        };
        let worst = (0..4).max_by(|&a, &b| off(a, &[]).total_cmp(&off(b, &[])))?;
        let consistent = (0..4)
            .filter(|&k| k != worst)
            .all(|k| off(k, &[worst]) < 3.0);
        (off(worst, &[]) > 8.0 && consistent).then_some(worst)
    }

    /// A marker seen inside the triangle of the other three where on the board it lies outside
    /// theirs — something else of its colour on the plate (light wood passes for yellow under a
    /// webcam's white balance) — and where the other three put it (an affine map of theirs,
    /// close enough for a wide search).
    fn out_of_place_marker(&self, seen: &[Option<[f64; 2]>; 4]) -> Option<(usize, [f64; 2])> {
        let image: Vec<[f64; 2]> = seen.iter().copied().collect::<Option<_>>()?;
        let board = &self.markers_board;
        if board.len() != 4 {
            return None;
        }
        let others = |k: usize| -> [usize; 3] {
            let o: Vec<usize> = (0..4).filter(|&i| i != k).collect();
            [o[0], o[1], o[2]]
        };
        let inside = |p: &[[f64; 2]], k: usize| {
            let [a, b, c] = others(k).map(|i| p[i]);
            let side = |u: [f64; 2], v: [f64; 2]| {
                (v[0] - u[0]) * (p[k][1] - u[1]) - (v[1] - u[1]) * (p[k][0] - u[0])
            };
            let s = [side(a, b), side(b, c), side(c, a)];
            s.iter().all(|v| *v > 0.0) || s.iter().all(|v| *v < 0.0)
        };
        let culprits: Vec<usize> = (0..4)
            .filter(|&k| inside(&image, k) && !inside(board, k))
            .collect();
        let [k] = culprits[..] else { return None };
        // The affine map of the other three: image = A · (board, 1).
        let o = others(k);
        let m = Matrix3::from_fn(|r, c| if c < 2 { board[o[r]][c] } else { 1.0 });
        let inv = m.try_inverse()?;
        let coefficients = |axis: usize| {
            inv * nalgebra::Vector3::new(image[o[0]][axis], image[o[1]][axis], image[o[2]][axis])
        };
        let (ax, ay) = (coefficients(0), coefficients(1));
        let b = nalgebra::Vector3::new(board[k][0], board[k][1], 1.0);
        Some((k, [ax.dot(&b), ay.dot(&b)]))
    }

    /// The blob's centre is where the camera's ray through the ball's centre meets the markers'
    /// plane (the homography's); the centre itself stands a radius above the surface, so
    /// `radius − marker height` above that plane, on that ray.
    fn correct_height(&self, h: &Homography, on_plate: [f64; 2]) -> [f64; 2] {
        let k: Matrix3<f64> = match (&self.config.intrinsics, self.estimated_focal_length()) {
            (Some(k), _) => k.matrix(),
            (None, Some(f)) => {
                let [w, hgt] = self.image_size;
                Matrix3::new(f, 0.0, w / 2.0, 0.0, f, hgt / 2.0, 0.0, 0.0, 1.0)
            }
            (None, None) => return on_plate,
        };
        let above = self.config.ball_radius - self.config.marker_height_m;
        match h.camera_centre(&k) {
            Some(c) if c.z > above.max(0.0) + 1e-3 => {
                let f = 1.0 - above / c.z;
                [c.x + f * (on_plate[0] - c.x), c.y + f * (on_plate[1] - c.y)]
            }
            _ => on_plate,
        }
    }

    pub fn surface(&self) -> [f64; 2] {
        self.surface
    }

    /// The homography from the board to the image the markers last gave, if any.
    pub fn homography(&self) -> Option<&Homography> {
        self.homography.as_ref()
    }

    /// The markers' last image positions, pixels (red, green, blue, yellow), for display.
    pub fn marker_pixels(&self) -> [Option<[f64; 2]>; 4] {
        self.tracker.last
    }

    /// Where a board point lies in the rectified view, pixels (x right, y rows growing with
    /// the board's y).
    pub fn rectified_pixel(&self, p: [f64; 2]) -> [f64; 2] {
        self.grid.pixel(p)
    }
}
