//! Per-pixel tables of a camera, computed once: the ray each pixel sees (the lens distortion
//! taken out), the light's fall-off and the sensor noise, so that a frame costs a texture look-up
//! and a few multiplications per pixel.

use nalgebra::Matrix3;

use super::Frame;
use super::board_texture::{BoardTexture, FLOOR};
use super::pinhole::Intrinsics;
use crate::rng::SplitMix64;

/// Length of the table of noise values (indexed pseudo-randomly per pixel and frame).
pub const NOISE_LEN: usize = 1 << 16;

pub struct Rays {
    width: usize,
    height: usize,
    /// Normalised image point (z = 1) per pixel, row-major.
    normalised: Vec<[f32; 2]>,
    /// Brightness factor per pixel, 8-bit fixed point.
    light: Vec<u16>,
    /// Sensor noise, grey levels.
    noise: Vec<i16>,
}

/// Pixels between exact ray casts along a row; the board point between them is interpolated
/// (the plane's image is a homography bent a little by the lens: smooth over a few pixels).
const SPAN: usize = 16;

impl Rays {
    pub fn new(k: &Intrinsics, vignette: f64, noise_sigma: f64, seed: u64) -> Rays {
        let (width, height) = (k.width as usize, k.height as usize);
        let mut normalised = Vec::with_capacity(width * height);
        let mut light = Vec::with_capacity(width * height);
        for py in 0..height {
            for px in 0..width {
                let n = k.normalise([px as f64 + 0.5, py as f64 + 0.5]);
                normalised.push([n[0] as f32, n[1] as f32]);
                // Light falls off toward the image corners.
                let (u, v) = (
                    (px as f64 / width as f64) - 0.4,
                    (py as f64 / height as f64) - 0.45,
                );
                let level = (1.0 - vignette * (u * u + v * v) * 2.0).max(0.0);
                light.push((level * 256.0).round() as u16);
            }
        }
        let mut rng = SplitMix64::new(seed ^ 0x006e_6f69_7365);
        let noise = (0..NOISE_LEN)
            .map(|_| (rng.gauss() * noise_sigma).round() as i16)
            .collect();
        Rays {
            width,
            height,
            normalised,
            light,
            noise,
        }
    }

    #[inline(always)]
    pub fn normalised(&self, px: usize, py: usize) -> [f32; 2] {
        self.normalised[py * self.width + px]
    }

    /// Fills the whole frame with `colour(x, y)` of each pixel's normalised point, lit and
    /// noisy, each pixel the mean of `n` × `n` samples over its area (sharp
    /// edges come out as a real sensor sees them, partly covered pixels grey).
    pub fn fill_supersampled(
        &self,
        frame: &mut Frame,
        noise_offset: usize,
        n: usize,
        colour: impl Fn(f32, f32) -> [u8; 3],
    ) {
        for py in 0..self.height {
            for px in 0..self.width {
                let here = self.normalised(px, py);
                // The rays across the pixel, from its neighbours' (the lens bends slowly).
                let right = self.normalised((px + 1).min(self.width - 1), py);
                let down = self.normalised(px, (py + 1).min(self.height - 1));
                let (dx, dy) = (
                    [right[0] - here[0], right[1] - here[1]],
                    [down[0] - here[0], down[1] - here[1]],
                );
                let mut sum = [0u32; 3];
                for j in 0..n {
                    for i in 0..n {
                        let (a, b) = (
                            (i as f32 + 0.5) / n as f32 - 0.5,
                            (j as f32 + 0.5) / n as f32 - 0.5,
                        );
                        let c = colour(
                            here[0] + a * dx[0] + b * dy[0],
                            here[1] + a * dx[1] + b * dy[1],
                        );
                        for (s, v) in sum.iter_mut().zip(c) {
                            *s += v as u32;
                        }
                    }
                }
                let mean = sum.map(|s| (s / (n * n) as u32) as u8);
                self.put(frame, px, py, mean, noise_offset);
            }
        }
    }

    /// Fills the whole frame with what `plane` shows: `colour` of the plane point each pixel
    /// sees, `outside` where it sees none. Casts a ray every `SPAN` pixels and interpolates
    /// between (the cost of a frame is then the texture look-ups).
    pub(crate) fn fill_plane(
        &self,
        frame: &mut Frame,
        noise_offset: usize,
        plane: &PlaneView,
        texture: &BoardTexture,
    ) {
        // Texel coordinates of each ray's board point; stepped in 16.16 fixed point between.
        let cast = |px: usize, py: usize| {
            let [x, y] = self.normalised(px, py);
            plane
                .board_point(x, y)
                .map(|p| texture.texel_of(p[0], p[1]))
        };
        let fixed = |v: f32| (v * 65536.0) as i32;
        let mask = NOISE_LEN - 1;
        for py in 0..self.height {
            let row = py * self.width;
            let out = &mut frame.rgb[row * 3..(row + self.width) * 3];
            let light = &self.light[row..row + self.width];
            let mut noise_at = (noise_offset + row * 7919) & mask;
            // A macro rather than a closure: the hot loop must not call out per pixel.
            macro_rules! write {
                ($px:expr, $c:expr) => {{
                    let (px, c): (usize, [u8; 3]) = ($px, $c);
                    let (l, n) = (light[px] as u32, self.noise[noise_at] as i32);
                    noise_at = (noise_at + 7919) & mask;
                    let o = &mut out[px * 3..px * 3 + 3];
                    o[0] = (((c[0] as u32 * l) >> 8) as i32 + n).clamp(0, 255) as u8;
                    o[1] = (((c[1] as u32 * l) >> 8) as i32 + n).clamp(0, 255) as u8;
                    o[2] = (((c[2] as u32 * l) >> 8) as i32 + n).clamp(0, 255) as u8;
                }};
            }
            let mut x0 = 0;
            let mut start = cast(0, py);
            while x0 < self.width {
                let x1 = (x0 + SPAN).min(self.width - 1);
                let end = cast(x1, py);
                let last = if x1 == self.width - 1 { x1 + 1 } else { x1 };
                match (start, end) {
                    (Some(a), Some(b)) if a.iter().chain(&b).all(|v| v.abs() < 30_000.0) => {
                        let n = (x1 - x0).max(1) as f32;
                        let step = [fixed((b[0] - a[0]) / n), fixed((b[1] - a[1]) / n)];
                        let mut p = [fixed(a[0]), fixed(a[1])];
                        for px in x0..last {
                            write!(px, texture.texel(p[0] >> 16, p[1] >> 16));
                            p = [p[0] + step[0], p[1] + step[1]];
                        }
                    }
                    // The plane's horizon in this span (or far off): every ray on its own.
                    _ => {
                        for px in x0..last {
                            let c = cast(px, py).map_or(FLOOR, |t| {
                                texture.texel(t[0].floor() as i32, t[1].floor() as i32)
                            });
                            write!(px, c);
                        }
                    }
                }
                start = end;
                x0 = last;
            }
        }
    }

    /// Writes one pixel's colour, lit and with its noise.
    #[inline(always)]
    pub fn put(
        &self,
        frame: &mut Frame,
        px: usize,
        py: usize,
        colour: [u8; 3],
        noise_offset: usize,
    ) {
        let i = py * self.width + px;
        let light = self.light[i] as u32;
        let n = self.noise[(noise_offset + i * 7919) & (NOISE_LEN - 1)] as i32;
        lit(&mut frame.rgb[i * 3..i * 3 + 3], colour, light, n);
    }
}

/// One pixel's colour under light `light` (8-bit fixed point) with noise `n`.
#[inline(always)]
fn lit(out: &mut [u8], colour: [u8; 3], light: u32, n: i32) {
    for (o, c) in out.iter_mut().zip(colour) {
        *o = (((c as u32 * light) >> 8) as i32 + n).clamp(0, 255) as u8;
    }
}

/// A plane as one frame sees it: a camera ray d meets it at e + t·M d, t = −e_z / (M d)_z, in the
/// plane's own frame (z = 0 on the plane), shifted by `offset`.
pub(crate) struct PlaneView {
    pub m: Matrix3<f32>,
    pub eye: [f32; 3],
    pub offset: [f32; 2],
}

impl PlaneView {
    /// Point on the plane (metres) the ray through normalised image point (x, y) meets, if any.
    #[inline(always)]
    pub fn board_point(&self, x: f32, y: f32) -> Option<[f32; 2]> {
        let m = &self.m;
        let qz = m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)];
        let t = -self.eye[2] / qz;
        // Only in front of the camera (a NaN from a ray along the plane fails too).
        if t.is_nan() || t <= 0.0 {
            return None;
        }
        let qx = m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)];
        let qy = m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)];
        Some([
            self.eye[0] + t * qx + self.offset[0],
            self.eye[1] + t * qy + self.offset[1],
        ])
    }
}
