//! Per-pixel tables of a camera, computed once: the ray each pixel sees (the lens distortion
//! taken out), the light's fall-off and the sensor noise, so that a frame costs a texture look-up
//! and a few multiplications per pixel.

use nalgebra::Matrix3;

use super::board_texture::BoardTexture;
use super::pinhole::Intrinsics;
use super::{Frame, PixelRect};
use crate::rng::SplitMix64;

/// Length of the table of noise values (indexed pseudo-randomly per pixel and frame).
pub const NOISE_LEN: usize = 1 << 16;

pub struct Rays {
    width: usize,
    height: usize,
    /// Normalised image point (z = 1) per pixel, row-major.
    normalised: Vec<[f32; 2]>,
    /// Brightness factor per pixel, 8-bit fixed point, once per colour channel (so that lighting
    /// a row is one loop over its bytes).
    light: Vec<u16>,
    /// Sensor noise, grey levels: `NOISE_LEN` values, each three times (one grey value for the
    /// three channels of a pixel), then a row's worth repeated so that a row's noise is one
    /// slice from any start.
    noise: Vec<i16>,
}

/// Pixels between exact ray casts, along rows and columns (see `Rays::along_row`).
pub(crate) const SPAN: usize = 16;

impl Rays {
    pub fn new(k: &Intrinsics, vignette: f64, noise_sigma: f64, seed: u64) -> Rays {
        let (width, height) = (k.width as usize, k.height as usize);
        let mut normalised = Vec::with_capacity(width * height);
        let mut light = Vec::with_capacity(width * height * 3);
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
                let level = (level * 256.0).round() as u16;
                light.extend([level; 3]);
            }
        }
        let mut rng = SplitMix64::new(seed ^ 0x006e_6f69_7365);
        let values: Vec<i16> = (0..NOISE_LEN)
            .map(|_| (rng.gauss() * noise_sigma).round() as i16)
            .collect();
        let noise = (0..NOISE_LEN + width)
            .flat_map(|i| [values[i % NOISE_LEN]; 3])
            .collect();
        Rays {
            width,
            height,
            normalised,
            light,
            noise,
        }
    }

    pub fn height(&self) -> usize {
        self.height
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

    /// Fills `rect` of the frame with what `plane` shows: the texel of the plane point each
    /// pixel sees (the texture's floor where it sees none), then light and noise over each row.
    /// `grid` is the plane's [`Rays::texel_grid`] at [`SPAN`]; any rect gives the pixels the whole
    /// frame has there.
    pub(crate) fn fill_plane(
        &self,
        frame: &mut Frame,
        noise_offset: usize,
        (plane, grid): (&PlaneView, &TexelGrid),
        texture: &BoardTexture,
        rect: PixelRect,
    ) {
        let mask = NOISE_LEN - 1;
        let (x0, x1) = (rect.x0 as usize, rect.x1 as usize);
        for py in rect.y0 as usize..rect.y1 as usize {
            let row = py * self.width;
            let out = &mut frame.rgb[(row + x0) * 3..(row + x1) * 3];
            self.along_row(grid, plane, texture, py, x0..x1, |px, [tx, ty]| {
                let i = (px - x0) * 3;
                out[i..i + 3].copy_from_slice(&texture.texel(tx >> 16, ty >> 16));
            });
            // Light and noise over the row's bytes, in a loop the compiler vectorises.
            let from = ((noise_offset + row * 7919) & mask) * 3;
            let noise = &self.noise[from + x0 * 3..from + x1 * 3];
            let light = &self.light[(row + x0) * 3..(row + x1) * 3];
            for ((o, &l), &n) in out.iter_mut().zip(light).zip(noise) {
                *o = ((((*o as u16 * l) >> 8) as i16) + n).clamp(0, 255) as u8;
            }
        }
    }

    /// The texel (of `texture`) of the plane point pixel (px, py) sees, if it sees one near
    /// the texture (far points would overflow the rows' fixed point).
    #[inline(always)]
    fn cast(
        &self,
        plane: &PlaneView,
        texture: &BoardTexture,
        px: usize,
        py: usize,
    ) -> Option<[f32; 2]> {
        let [x, y] = self.normalised(px, py);
        plane
            .board_point(x, y)
            .map(|p| texture.texel_of(p[0], p[1]))
            .filter(|t| t.iter().all(|v| v.abs() < 30_000.0))
    }

    /// Exact casts at every `span`-th pixel of every `span`-th row (and the last of each).
    pub(crate) fn texel_grid(
        &self,
        plane: &PlaneView,
        texture: &BoardTexture,
        span: usize,
    ) -> TexelGrid {
        let lines = |n: usize| {
            let mut v: Vec<usize> = (0..n).step_by(span).collect();
            if v.last() != Some(&(n - 1)) {
                v.push(n - 1);
            }
            v
        };
        let (xs, ys) = (lines(self.width), lines(self.height));
        let texels = ys
            .iter()
            .flat_map(|&py| xs.iter().map(move |&px| (px, py)))
            .map(|(px, py)| self.cast(plane, texture, px, py))
            .collect();
        TexelGrid { xs, ys, texels }
    }

    /// Calls `f(px, texel)` for every pixel of row `py` with the texel (16.16 fixed point) of
    /// the plane point it sees; a pixel that sees no point of the plane gets one far outside the
    /// texture. The texels are interpolated between the grid's exact casts: the plane's image is
    /// a homography bent a little by the lens, smooth over tens of pixels (0.13 of a texel
    /// off at `SPAN`, see `interpolated_texels_match_the_exact_rays`), and a cast costs as much
    /// as tens of pixels. Where the grid has no cast (the plane's horizon), every pixel is cast.
    #[inline(always)]
    pub(crate) fn along_row(
        &self,
        grid: &TexelGrid,
        plane: &PlaneView,
        texture: &BoardTexture,
        py: usize,
        xs: std::ops::Range<usize>,
        mut f: impl FnMut(usize, [i32; 2]),
    ) {
        let fixed = |v: f32| (v * 65536.0) as i32;
        let nowhere = [i32::MIN, i32::MIN];
        // The grid rows around py and py's place between them.
        let j = grid
            .ys
            .partition_point(|&y| y <= py)
            .clamp(1, grid.ys.len() - 1)
            - 1;
        let (y0, y1) = (grid.ys[j], grid.ys[j + 1]);
        let fy = (py - y0) as f32 / (y1 - y0) as f32;
        let columns = grid.xs.len();
        let at = |i: usize| match (
            grid.texels[j * columns + i],
            grid.texels[(j + 1) * columns + i],
        ) {
            (Some(a), Some(b)) => Some([a[0] + (b[0] - a[0]) * fy, a[1] + (b[1] - a[1]) * fy]),
            _ => None,
        };
        // The grid's columns whose spans meet `xs`.
        let first = grid
            .xs
            .partition_point(|&x| x <= xs.start)
            .clamp(1, columns - 1)
            - 1;
        let mut start = at(first);
        for i in first..columns - 1 {
            let (x0, x1) = (grid.xs[i], grid.xs[i + 1]);
            if x0 >= xs.end {
                break;
            }
            let last = if i + 2 == columns { x1 + 1 } else { x1 };
            let end = at(i + 1);
            let inside = x0.max(xs.start)..last.min(xs.end);
            match (start, end) {
                (Some(a), Some(b)) => {
                    // Stepped from the span's start, as the whole row is, for the same texels.
                    let n = (x1 - x0) as f32;
                    let step = [fixed((b[0] - a[0]) / n), fixed((b[1] - a[1]) / n)];
                    let mut p = [fixed(a[0]), fixed(a[1])];
                    for px in x0..inside.end {
                        if px >= inside.start {
                            f(px, p);
                        }
                        p = [p[0] + step[0], p[1] + step[1]];
                    }
                }
                _ => {
                    for px in inside {
                        let t = self.cast(plane, texture, px, py);
                        f(px, t.map_or(nowhere, |t| t.map(|v| fixed(v.floor()))));
                    }
                }
            }
            start = end;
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
        let light = self.light[i * 3] as u32;
        let n = self.noise[((noise_offset + i * 7919) & (NOISE_LEN - 1)) * 3] as i32;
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

/// Exact texels of a frame's pixels on a coarse grid: rows `ys` × columns `xs`, row-major.
pub(crate) struct TexelGrid {
    xs: Vec<usize>,
    ys: Vec<usize>,
    texels: Vec<Option<[f32; 2]>>,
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
