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
            // Full scan (every second row and column) for the markers not tracked.
            let mut sums = [(0.0, 0.0, 0usize); 4];
            for y in (0..frame.height).step_by(2) {
                for x in (0..frame.width).step_by(2) {
                    if let Some(k) = classify(frame.pixel(x, y))
                        && self.last[k].is_none()
                    {
                        let s = &mut sums[k];
                        s.0 += x as f64;
                        s.1 += y as f64;
                        s.2 += 1;
                    }
                }
            }
            for k in 0..4 {
                let (sx, sy, n) = sums[k];
                if self.last[k].is_none() && n * 4 >= self.min_pixels {
                    // Refine in a window at full resolution.
                    found[k] = self.refine(frame, k, [sx / n as f64, sy / n as f64]);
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
