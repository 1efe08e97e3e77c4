//! The four coloured markers: colour classification, search near the last positions (the whole
//! image when lost), sub-pixel centroids.

use crate::camera::Frame;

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
    } else if r > 150 && g > 140 && r > b + 60 && g > b + 60 {
        // Yellow: a strongly lit yellow marker washes out toward (240, 230, 160); the light
        // wood of the plate has far less green over blue.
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
    /// Half-size of the search window around a marker's last position, pixels.
    pub window: i64,
    pub min_pixels: usize,
}

impl MarkerTracker {
    pub fn new() -> MarkerTracker {
        MarkerTracker {
            last: [None; 4],
            window: 28,
            min_pixels: 12,
        }
    }

    /// Finds the markers; returns their image positions (None where not seen).
    pub fn detect(&mut self, frame: &Frame) -> [Option<[f64; 2]>; 4] {
        let mut found = [None; 4];
        let lost = self.last.iter().any(|p| p.is_none());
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
                if let Some(k) = classify(frame.pixel(x, y)) {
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

    fn refine(&self, frame: &Frame, k: usize, around: [f64; 2]) -> Option<[f64; 2]> {
        let (w, h) = (frame.width as i64, frame.height as i64);
        let (cx, cy) = (around[0].round() as i64, around[1].round() as i64);
        let (x0, x1) = ((cx - self.window).max(0), (cx + self.window).min(w - 1));
        let (y0, y1) = ((cy - self.window).max(0), (cy + self.window).min(h - 1));
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        for y in y0..=y1 {
            for x in x0..=x1 {
                if classify(frame.pixel(x as u32, y as u32)) == Some(k) {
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
