//! The rectified top view: each of its pixels is a board point, sampled from the camera frame
//! through the homography (and the lens, when the camera is calibrated) in the channel the ball
//! stands out in. Only the rows and columns asked for are sampled.

use nalgebra::Vector3;

use super::homography::Homography;
use crate::camera::{Frame, Intrinsics, PixelRect};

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
/// the luminance keeps the ball apart from the black holes. The colour comes in 1/256 grey
/// levels (sub-level precision from interpolation).
#[inline(always)]
pub fn ball_channel([r, g, b]: [i32; 3]) -> u8 {
    let luma = (r * 77 + g * 150 + b * 29) >> 8;
    ((128 * 256 + ((luma - 128 * 256) >> 2) - (r - b)) >> 8).clamp(0, 255) as u8
}

/// Rectified pixels between exact mappings along a row. Between them the frame position is
/// interpolated: homography and lens bend smoothly over a few millimetres of board (under a
/// fiftieth of a pixel off with a lens four times as strong as a webcam's; see
/// `interpolated_rows_match_the_exact_mapping`), and the division and the lens polynomial are
/// most of a pixel's cost.
const SPAN: usize = 8;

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
    for ry in region.y0..region.y1 {
        let row = &mut out[ry * grid.width..(ry + 1) * grid.width];
        along_row(h, lens, grid, ry, region.x0..region.x1, SPAN, |rx, p| {
            row[rx] = sample(frame, p)
        });
    }
}

/// The frame's pixels that sampling `region` reads (of a `width` × `height` frame): around the
/// image of the region's outline, which bounds the image of its inside (the homography and the
/// lens keep inside inside), with room for the bilinear neighbours and the interpolation.
pub fn frame_pixels_read(
    h: &Homography,
    lens: Option<&Intrinsics>,
    grid: &RectGrid,
    region: Region,
    [width, height]: [u32; 2],
) -> PixelRect {
    if region.is_empty() {
        return PixelRect::whole(0, 0);
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut add = |p: [i32; 2]| {
        if p[0] != i32::MIN {
            let (x, y) = (p[0] as f64 / 65536.0, p[1] as f64 / 65536.0);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
    };
    let last = region.y1 - 1;
    for ry in region.y0..region.y1 {
        if ry == region.y0 || ry == last {
            along_row(h, lens, grid, ry, region.x0..region.x1, SPAN, |_, p| add(p));
        } else {
            // The outline's sides: the first and last pixel of the row.
            along_row(h, lens, grid, ry, region.x0..region.x0 + 1, 1, |_, p| {
                add(p)
            });
            along_row(h, lens, grid, ry, region.x1 - 1..region.x1, 1, |_, p| {
                add(p)
            });
        }
    }
    if x0 > x1 {
        return PixelRect::whole(0, 0);
    }
    PixelRect::around(x0 - 2.0, y0 - 2.0, x1 + 3.0, y1 + 3.0, width, height)
}

/// Calls `f(rx, p)` for the rectified pixels `xs` of row `ry` with the frame position p (pixel
/// centres at integers, 16.16 fixed point; far outside the frame where the mapping fails) each
/// samples, mapped exactly every `span` pixels and interpolated between.
#[inline(always)]
fn along_row(
    h: &Homography,
    lens: Option<&Intrinsics>,
    grid: &RectGrid,
    ry: usize,
    xs: std::ops::Range<usize>,
    span: usize,
    mut f: impl FnMut(usize, [i32; 2]),
) {
    let (m, s, margin) = (h.0, grid.metres_per_pixel, grid.margin as f64);
    let lens = lens.filter(|k| k.k1 != 0.0 || k.k2 != 0.0);
    let by = (ry as f64 + 0.5 - margin) * s;
    let exact = |rx: usize| {
        let v = m * Vector3::new((rx as f64 + 0.5 - margin) * s, by, 1.0);
        let ideal = [v.x / v.z, v.y / v.z];
        let p = match lens {
            Some(k) => k.distort(ideal),
            None => ideal,
        }
        .map(|c| c - 0.5);
        // Beyond this the fixed point would overflow (and no frame is this large).
        p.iter().all(|c| c.abs() < 30_000.0).then_some(p)
    };
    let fixed = |v: f64| (v * 65536.0) as i32;
    let mut x0 = xs.start;
    let mut start = exact(x0);
    while x0 < xs.end {
        let x1 = (x0 + span).min(xs.end);
        let end = exact(x1);
        match (start, end) {
            (Some(a), Some(b)) => {
                let n = (x1 - x0) as f64;
                let step = [fixed((b[0] - a[0]) / n), fixed((b[1] - a[1]) / n)];
                let mut p = [fixed(a[0]), fixed(a[1])];
                for rx in x0..x1 {
                    f(rx, p);
                    p = [p[0] + step[0], p[1] + step[1]];
                }
            }
            _ => (x0..x1).for_each(|rx| f(rx, [i32::MIN; 2])),
        }
        start = end;
        x0 = x1;
    }
}

/// The ball channel at frame position `p` (16.16 fixed point, pixel centres at integers),
/// bilinearly; 0 outside the frame.
#[inline(always)]
fn sample(frame: &Frame, [u, t]: [i32; 2]) -> u8 {
    let (w, h) = (frame.width as usize, frame.height as usize);
    if u < 0 || t < 0 {
        return 0;
    }
    let (x0, y0) = ((u >> 16) as usize, (t >> 16) as usize);
    if x0 + 1 >= w || y0 + 1 >= h {
        return 0;
    }
    // Bilinear weights in 8-bit fixed point.
    let (fx, fy) = ((u >> 8) & 255, (t >> 8) & 255);
    let i = (y0 * w + x0) * 3;
    let (top, bottom) = (&frame.rgb[i..i + 6], &frame.rgb[i + w * 3..i + w * 3 + 6]);
    // The colour interpolated first, in 1/256 grey levels, then its channel: the channel is
    // linear in the colour, so this is the channel interpolated, for one conversion, not four.
    let mix = |c: usize| {
        let row = |p: &[u8]| p[c] as i32 * (256 - fx) + p[c + 3] as i32 * fx;
        (row(top) * (256 - fy) + row(bottom) * fy) >> 8
    };
    ball_channel([mix(0), mix(1), mix(2)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tilted view of a 0.3 m board through a lens that distorts four times as much as a
    /// webcam's.
    fn view() -> (Homography, Intrinsics, RectGrid) {
        let board = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.25], [0.0, 0.25]];
        let image = [[70.0, 420.0], [590.0, 440.0], [540.0, 60.0], [110.0, 40.0]];
        let lens = Intrinsics {
            k1: -0.3,
            k2: 0.1,
            ..Intrinsics::webcam()
        };
        let grid = RectGrid {
            width: 320,
            height: 270,
            metres_per_pixel: 0.001,
            margin: 10,
        };
        (Homography::from_points(&board, &image).unwrap(), lens, grid)
    }

    #[test]
    fn interpolated_rows_match_the_exact_mapping() {
        let (h, lens, grid) = view();
        let mut worst: f64 = 0.0;
        for ry in 0..grid.height {
            let mut exact = vec![[0; 2]; grid.width];
            along_row(&h, Some(&lens), &grid, ry, 0..grid.width, 1, |rx, p| {
                exact[rx] = p
            });
            along_row(&h, Some(&lens), &grid, ry, 0..grid.width, SPAN, |rx, p| {
                let e = exact[rx];
                let off = [0, 1].map(|k| (p[k] - e[k]) as f64 / 65536.0);
                worst = worst.max(off[0].hypot(off[1]));
            });
        }
        assert!(worst < 0.02, "{worst} px off");
    }

    /// Every pixel sampling reads (a sample's four bilinear neighbours) is in the rect said.
    #[test]
    fn the_pixels_read_hold_every_sample_of_a_region() {
        let (h, lens, grid) = view();
        let regions = [
            grid.all(),
            Region {
                x0: 30,
                y0: 40,
                x1: 75,
                y1: 61,
            },
            Region {
                x0: 0,
                y0: 100,
                x1: grid.width,
                y1: 134,
            },
        ];
        for region in regions {
            let r = frame_pixels_read(&h, Some(&lens), &grid, region, [640, 480]);
            assert!(!r.is_empty());
            for ry in region.y0..region.y1 {
                along_row(
                    &h,
                    Some(&lens),
                    &grid,
                    ry,
                    region.x0..region.x1,
                    SPAN,
                    |_, p| {
                        let (x, y) = ((p[0] >> 16) as i64, (p[1] >> 16) as i64);
                        if p[0] >= 0 && p[1] >= 0 && x + 1 < 640 && y + 1 < 480 {
                            assert!(
                                x >= r.x0 as i64
                                    && x + 1 < r.x1 as i64
                                    && y >= r.y0 as i64
                                    && y + 1 < r.y1 as i64,
                                "({x}, {y}) outside {r:?}"
                            );
                        }
                    },
                );
            }
        }
    }

    #[test]
    fn a_region_is_sampled_where_the_homography_puts_it() {
        // A frame bright in the right half: the rectified view is bright where the board maps
        // to the right half.
        let mut frame = Frame::new(640, 480, 0.0);
        for (i, p) in frame.rgb.chunks_exact_mut(3).enumerate() {
            if i % 640 >= 320 {
                p.copy_from_slice(&[40, 40, 200]);
            }
        }
        let (h, _, grid) = view();
        let mut out = vec![0u8; grid.width * grid.height];
        rectify(&frame, &h, None, &grid, grid.all(), &mut out);
        for (ry, rx) in [(50, 40), (200, 290), (135, 160), (20, 300)] {
            let [u, _] = h.apply(grid.board_point(rx as f64 + 0.5, ry as f64 + 0.5));
            let bright = out[ry * grid.width + rx] > 200;
            assert_eq!(bright, u > 320.5, "({rx}, {ry}) maps to u = {u}");
        }
    }
}
