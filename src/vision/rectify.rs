//! The rectified top view: each of its pixels is a board point, sampled from the camera frame
//! through the homography (and the lens, when the camera is calibrated) in the channel the ball
//! stands out in. Only the rows and columns asked for are sampled.

use nalgebra::Vector3;

use super::homography::Homography;
use crate::camera::{Frame, Intrinsics};

/// A rectangle of rectified pixels, `x0..x1` × `y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Region {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Region {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    pub fn is_empty(&self) -> bool {
        self.x1 <= self.x0 || self.y1 <= self.y0
    }
}

/// The grid of the rectified view over the board.
#[derive(Debug, Clone, Copy)]
pub struct RectGrid {
    pub width: usize,
    pub height: usize,
    pub metres_per_pixel: f64,
    /// Pixels beyond the surface on each side, so that a ball at the rim is not cut off.
    pub margin: usize,
}

impl RectGrid {
    pub fn all(&self) -> Region {
        Region {
            x0: 0,
            y0: 0,
            x1: self.width,
            y1: self.height,
        }
    }

    /// Board point (metres) of a rectified pixel position.
    pub fn board_point(&self, x: f64, y: f64) -> [f64; 2] {
        let m = self.margin as f64;
        [
            (x - m) * self.metres_per_pixel,
            (y - m) * self.metres_per_pixel,
        ]
    }

    /// Rectified pixel position of a board point.
    pub fn pixel(&self, p: [f64; 2]) -> [f64; 2] {
        let m = self.margin as f64;
        p.map(|v| v / self.metres_per_pixel + m)
    }
}

/// The channel the ball stands out in: a steel ball is grey, the plate and walls are
/// yellow-brown, so chroma (r − b) separates them whatever the ball's shading, and a quarter of
/// the luminance keeps the ball apart from the black holes.
#[inline]
pub fn ball_channel(p: &[u8]) -> i32 {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    let luma = (r * 77 + g * 150 + b * 29) >> 8;
    (128 + ((luma - 128) >> 2) - (r - b)).clamp(0, 255)
}

/// Samples `region` of the rectified view from `frame` into `out` (the whole view's buffer),
/// bilinearly. `lens`: the calibrated camera whose distortion to follow (none: the homography
/// maps straight to pixels).
pub fn rectify(
    frame: &Frame,
    h: &Homography,
    lens: Option<&Intrinsics>,
    grid: &RectGrid,
    region: Region,
    out: &mut [u8],
) {
    let (w, hgt) = (frame.width as usize, frame.height as usize);
    let m = h.0;
    let s = grid.metres_per_pixel;
    let margin = grid.margin as f64;
    let lens = lens.filter(|k| k.k1 != 0.0 || k.k2 != 0.0);
    for ry in region.y0..region.y1 {
        let by = (ry as f64 + 0.5 - margin) * s;
        // Numerators and denominator are affine along a row.
        let row = |bx: f64| m * Vector3::new(bx, by, 1.0);
        let start = row((region.x0 as f64 + 0.5 - margin) * s);
        let step = row((region.x0 as f64 + 1.5 - margin) * s) - start;
        let mut v = start;
        for rx in region.x0..region.x1 {
            let inv = 1.0 / v.z;
            let ideal = [v.x * inv, v.y * inv];
            v += step;
            let [u, t] = match lens {
                Some(k) => k.distort(ideal),
                None => ideal,
            }
            .map(|c| c - 0.5);
            // Truncation is floor here: negative coordinates are out of view anyway.
            let value = if u >= 0.0 && t >= 0.0 && (u as usize) + 1 < w && (t as usize) + 1 < hgt {
                let (x0, y0) = (u as usize, t as usize);
                // Bilinear weights in 8-bit fixed point.
                let fx = ((u - x0 as f64) * 256.0) as i32;
                let fy = ((t - y0 as f64) * 256.0) as i32;
                let i = (y0 * w + x0) * 3;
                let row2 = w * 3;
                let px = |j: usize| ball_channel(&frame.rgb[j..j + 3]);
                let top = px(i) * (256 - fx) + px(i + 3) * fx;
                let bottom = px(i + row2) * (256 - fx) + px(i + row2 + 3) * fx;
                ((top * (256 - fy) + bottom * fy) >> 16) as u8
            } else {
                0
            };
            out[ry * grid.width + rx] = value;
        }
    }
}
