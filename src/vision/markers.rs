//! The four coloured markers: colour classification, search near the last positions (the whole
//! image when lost), sub-pixel centroids.

use serde::{Deserialize, Serialize};

use crate::camera::{Frame, FramePixels, PixelRect};

/// The four markers' colours, in the order of the level's markers.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum MarkerColours {
    /// Red, green, blue and yellow, as the level files mark the boards ([`classify`]).
    #[default]
    Standard,
    /// Whatever the builder had: each marker's hue, degrees (0 red, 120 green, 240 blue), within
    /// `tolerance_deg`, at least `min_saturation` (0–1) and `min_value` (0–255) bright.
    Hues {
        hues_deg: [f64; 4],
        tolerance_deg: f64,
        min_saturation: f64,
        min_value: f64,
    },
}

impl MarkerColours {
    /// The marker a pixel's colour belongs to, if any.
    #[inline]
    pub fn classify(&self, p: [u8; 3]) -> Option<usize> {
        match self {
            MarkerColours::Standard => classify(p),
            MarkerColours::Hues {
                hues_deg,
                tolerance_deg,
                min_saturation,
                min_value,
            } => {
                let (hue, saturation, value) = hsv(p);
                if saturation < *min_saturation || value < *min_value {
                    return None;
                }
                let off = |h: f64| {
                    let d = (hue - h).rem_euclid(360.0);
                    d.min(360.0 - d)
                };
                (0..4)
                    .filter(|&k| off(hues_deg[k]) <= *tolerance_deg)
                    .min_by(|&a, &b| off(hues_deg[a]).total_cmp(&off(hues_deg[b])))
            }
        }
    }

    /// The hue ranges are usable: finite, a tolerance within (0, 90] degrees.
    pub fn check(&self) -> Result<(), String> {
        match self {
            MarkerColours::Standard => Ok(()),
            MarkerColours::Hues {
                hues_deg,
                tolerance_deg,
                min_saturation,
                min_value,
            } => {
                let finite = hues_deg
                    .iter()
                    .chain([tolerance_deg, min_saturation, min_value])
                    .all(|v| v.is_finite());
                if !(finite && *tolerance_deg > 0.0 && *tolerance_deg <= 90.0) {
                    return Err(format!(
                        "marker hues need finite numbers and a tolerance within (0, 90] degrees, \
                         got {hues_deg:?} ± {tolerance_deg}"
                    ));
                }
                Ok(())
            }
        }
    }
}

/// Hue (degrees), saturation (0–1) and value (0–255) of an RGB pixel.
pub(super) fn hsv(p: [u8; 3]) -> (f64, f64, f64) {
    let [r, g, b] = p.map(f64::from);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let chroma = max - min;
    let saturation = if max > 0.0 { chroma / max } else { 0.0 };
    let hue = if chroma == 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / chroma).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / chroma + 2.0)
    } else {
        60.0 * ((r - g) / chroma + 4.0)
    };
    (hue, saturation, max)
}

/// What became of a marker in the latest frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerState {
    Seen,
    #[default]
    Missing,
    /// Seen, but where the other three say it cannot be (a bad detection); left out.
    Rejected,
}

/// Colour class of a pixel: 0 red, 1 green, 2 blue, 3 yellow.
#[inline]
pub fn classify(p: [u8; 3]) -> Option<usize> {
    let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
    if r > 110 && r > g + 70 && r > b + 70 {
        Some(0)
    } else if g > 90 && g > r + 55 && g > b + 35 {
        Some(1)
    } else if b > 110 && b > r + 65 && b > g + 45 {
        Some(2)
    } else if r > 150 && g > 140 && r > b + 60 && g > b + 60 && (g > b + 85 || r < g + 18) {
        // Yellow: far more green over blue than the light wood of the plate (50 grey levels,
        // which a webcam's white balance drifts by up to 25), or, washed out by strong light
        // toward (240, 230, 160), nearly as much green as red, where the wood has 30 less.
        Some(3)
    } else {
        None
    }
}

/// Cells of the scan for lost markers, pixels (a marker spans a few).
const CELL: u32 = 16;

/// Tracks the markers from frame to frame.
#[derive(Debug, Clone, Default)]
pub struct MarkerTracker {
    pub last: [Option<[f64; 2]>; 4],
    /// Markers whose last position is where the others put them, not where one was seen:
    /// searched in a window three times as wide.
    pub wide: [bool; 4],
    /// Half-size of the search window around a marker's last position, pixels.
    pub window: i64,
    pub min_pixels: usize,
    pub colours: MarkerColours,
}

impl MarkerTracker {
    pub fn new() -> MarkerTracker {
        MarkerTracker {
            last: [None; 4],
            wide: [false; 4],
            window: 28,
            min_pixels: 12,
            colours: MarkerColours::Standard,
        }
    }

    /// Finds the markers; returns their image positions (None where not seen).
    pub fn detect(&mut self, frame: &Frame) -> [Option<[f64; 2]>; 4] {
        let mut frame = frame;
        self.detect_in(&mut frame)
    }

    /// As [`MarkerTracker::detect`], asking `pixels` for the pixels it reads first: a window
    /// around each marker seen last, the whole frame while one is lost.
    pub fn detect_in(&mut self, pixels: &mut dyn FramePixels) -> [Option<[f64; 2]>; 4] {
        let mut found = [None; 4];
        let lost = self.last.iter().any(|p| p.is_none());
        let (w, h) = (pixels.frame().width, pixels.frame().height);
        if lost {
            pixels.need(PixelRect::whole(w, h));
        } else {
            for (k, p) in self.last.iter().enumerate() {
                let Some(p) = p else { continue };
                let r = self.reach(k) as f64;
                let (cx, cy) = (p[0].round(), p[1].round());
                pixels.need(PixelRect::around(cx - r, cy - r, cx + r, cy + r, w, h));
            }
        }
        let frame = pixels.frame();
        if lost {
            for (k, at) in self.densest_clusters(frame).into_iter().enumerate() {
                if self.last[k].is_none()
                    && let Some(at) = at
                {
                    // Refine in a window at full resolution.
                    found[k] = self.refine(frame, k, at);
                }
            }
        }
        for (k, last) in self.last.iter().enumerate() {
            if let Some(p) = last {
                found[k] = self.refine(frame, k, *p);
            }
        }
        self.last = found;
        self.wide = [false; 4];
        found
    }

    /// For each colour, the centre of its densest cluster in a scan of every second row and
    /// column: a marker is a compact blob, while the plate's wood has stray pixels of marker
    /// colours (light wood is near washed-out yellow; JPEG smears colour at edges). A centroid
    /// of every such pixel lands between them (brio-easy from `board-sim`: the yellow marker
    /// was found on a hole's edge 100 px away).
    fn densest_clusters(&self, frame: &Frame) -> [Option<[f64; 2]>; 4] {
        let (cols, rows) = (
            frame.width.div_ceil(CELL) as usize,
            frame.height.div_ceil(CELL) as usize,
        );
        // Per class and cell: pixel count and coordinate sums.
        let mut cells = vec![[(0usize, 0.0f64, 0.0f64); 4]; cols * rows];
        for y in (0..frame.height).step_by(2) {
            for x in (0..frame.width).step_by(2) {
                if let Some(k) = self.colours.classify(frame.pixel(x, y)) {
                    let c = &mut cells[(y / CELL) as usize * cols + (x / CELL) as usize][k];
                    c.0 += 1;
                    c.1 += x as f64;
                    c.2 += y as f64;
                }
            }
        }
        std::array::from_fn(|k| {
            let mut best = (0usize, 0.0, 0.0);
            for cy in 0..rows {
                for cx in 0..cols {
                    let mut sum = (0usize, 0.0, 0.0);
                    for ny in cy.saturating_sub(1)..(cy + 2).min(rows) {
                        for nx in cx.saturating_sub(1)..(cx + 2).min(cols) {
                            let c = cells[ny * cols + nx][k];
                            sum = (sum.0 + c.0, sum.1 + c.1, sum.2 + c.2);
                        }
                    }
                    if sum.0 > best.0 {
                        best = sum;
                    }
                }
            }
            let (n, sx, sy) = best;
            (n * 4 >= self.min_pixels).then(|| [sx / n as f64, sy / n as f64])
        })
    }

    /// Half-size of marker `k`'s search window.
    fn reach(&self, k: usize) -> i64 {
        if self.wide[k] {
            3 * self.window
        } else {
            self.window
        }
    }

    fn refine(&self, frame: &Frame, k: usize, around: [f64; 2]) -> Option<[f64; 2]> {
        let (w, h) = (frame.width as i64, frame.height as i64);
        let (cx, cy) = (around[0].round() as i64, around[1].round() as i64);
        let r = self.reach(k);
        let (x0, x1) = ((cx - r).max(0), (cx + r).min(w - 1));
        let (y0, y1) = ((cy - r).max(0), (cy + r).min(h - 1));
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        for y in y0..=y1 {
            for x in x0..=x1 {
                if self.colours.classify(frame.pixel(x as u32, y as u32)) == Some(k) {
                    sx += x as f64 + 0.5;
                    sy += y as f64 + 0.5;
                    n += 1;
                }
            }
        }
        (n >= self.min_pixels).then(|| [sx / n as f64, sy / n as f64])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Light wood with stray pixels of washed-out yellow, more of them than the marker has, and
    /// a compact yellow marker: the marker is found, not the strays' centre.
    #[test]
    fn a_marker_is_found_among_stray_pixels_of_its_colour() {
        let mut frame = Frame::new(320, 240, 0.0);
        let mut paint = |x: u32, y: u32, p: [u8; 3]| {
            let i = 3 * (y * frame.width + x) as usize;
            frame.rgb[i..i + 3].copy_from_slice(&p);
        };
        for y in 0..240 {
            for x in 0..320 {
                paint(x, y, [208, 180, 132]);
            }
        }
        let stray = [230, 215, 140];
        assert_eq!(classify(stray), Some(3));
        let mut seed = 7u32;
        for _ in 0..150 {
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            let (x, y) = (100 + (seed >> 8) % 220, 60 + (seed >> 20) % 180);
            paint(x & !1, y & !1, stray);
        }
        for y in 30..40 {
            for x in 50..60 {
                paint(x, y, [214, 185, 32]);
            }
        }
        let found = MarkerTracker::new().detect(&frame);
        let yellow = found[3].expect("the yellow marker");
        assert!(
            (yellow[0] - 55.0).abs() < 1.0 && (yellow[1] - 35.0).abs() < 1.0,
            "{yellow:?}"
        );
        assert_eq!(found[..3], [None, None, None]);
    }
}
