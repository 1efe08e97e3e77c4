//! Per-pixel tables of a camera, computed once: the ray each pixel sees (the lens distortion
//! taken out), the light's fall-off and the sensor noise, so that a frame costs a texture look-up
//! and a few multiplications per pixel.

use nalgebra::Matrix3;

use super::Frame;
use super::pinhole::Intrinsics;
use crate::rng::SplitMix64;

/// Length of the table of noise values (indexed pseudo-randomly per pixel and frame).
pub const NOISE_LEN: usize = 1 << 16;

pub struct Rays {
    width: usize,
    height: usize,
    /// Normalised image point (z = 1) per pixel, row-major.
    normalised: Vec<[f32; 2]>,
    /// Brightness factor per pixel.
    light: Vec<f32>,
    noise: Vec<f32>,
}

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
                light.push((1.0 - vignette * (u * u + v * v) * 2.0) as f32);
            }
        }
        let mut rng = SplitMix64::new(seed ^ 0x006e_6f69_7365);
        let noise = (0..NOISE_LEN)
            .map(|_| (rng.gauss() * noise_sigma) as f32)
            .collect();
        Rays {
            width,
            height,
            normalised,
            light,
            noise,
        }
    }

    #[inline]
    pub fn normalised(&self, px: usize, py: usize) -> [f32; 2] {
        self.normalised[py * self.width + px]
    }

    /// Fills the whole frame with `colour(x, y)` of each pixel's normalised point, lit and
    /// noisy.
    pub fn fill(
        &self,
        frame: &mut Frame,
        noise_offset: usize,
        colour: impl Fn(f32, f32) -> [u8; 3],
    ) {
        for py in 0..self.height {
            for px in 0..self.width {
                let [x, y] = self.normalised(px, py);
                self.put(frame, px, py, colour(x, y), noise_offset);
            }
        }
    }

    /// As [`Rays::fill`], with each pixel the mean of `n` × `n` samples over its area (sharp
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

    /// Writes one pixel's colour, lit and with its noise.
    #[inline]
    pub fn put(
        &self,
        frame: &mut Frame,
        px: usize,
        py: usize,
        colour: [u8; 3],
        noise_offset: usize,
    ) {
        let i = py * self.width + px;
        let light = self.light[i];
        let n = self.noise[(noise_offset + i * 7919) % NOISE_LEN];
        let out = &mut frame.rgb[i * 3..i * 3 + 3];
        for (o, c) in out.iter_mut().zip(colour) {
            *o = (c as f32 * light + n).clamp(0.0, 255.0) as u8;
        }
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
    #[inline]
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
