//! Finding the ball in the rectified view: foreground (brighter than the background model, or
//! than a level when there is no model yet), then the best ball-sized box of foreground with
//! little foreground around it, then the weighted centroid.

use super::rectify::{RectGrid, Region};

/// What counts as foreground.
pub enum Foreground<'a> {
    /// Above the background model by more than `threshold`, away from the model's strong edges
    /// (the maze's walls and holes).
    Background {
        model: &'a [u8],
        threshold: i32,
        edge_contrast: i32,
    },
    /// Above a grey level (the first frame, before there is a model).
    Level(i32),
}

/// Work buffers of the search, reused from frame to frame.
#[derive(Default)]
pub struct BallSearch {
    weights: Vec<u16>,
    integral: Vec<u32>,
}

/// A ball found: centre in rectified pixels and the share of its disc that was foreground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    pub x: f64,
    pub y: f64,
    pub fill: f64,
}

impl BallSearch {
    /// The best ball of `side` pixels across in `region` of `image`.
    pub fn find(
        &mut self,
        image: &[u8],
        grid: &RectGrid,
        region: Region,
        side: usize,
        foreground: &Foreground,
    ) -> Option<Blob> {
        let (w, h) = (region.width(), region.height());
        let pad = side / 2;
        if region.is_empty() || side + 2 * pad >= w || side + 2 * pad >= h {
            return None;
        }
        self.weigh(image, grid, region, foreground);
        let ii = &self.integral;
        let sum = |x0: usize, y0: usize, x1: usize, y1: usize| {
            ii[y1 * (w + 1) + x1] + ii[y0 * (w + 1) + x0]
                - ii[y0 * (w + 1) + x1]
                - ii[y1 * (w + 1) + x0]
        };
        // A ball is a ball-sized blob with little foreground around it: a hand or a shadow over
        // the board is foreground too, but not a small one. Only where the surrounding ring lies
        // wholly in the region, so a blob cut by the border cannot pass.
        let (mut best, mut bx, mut by, mut best_fill) = (0i64, 0, 0, 0.0);
        for y in pad..=h - side - pad {
            for x in pad..=w - side - pad {
                let inner = sum(x, y, x + side, y + side) as i64;
                if inner * 100 < (side * side) as i64 * 35 {
                    continue;
                }
                let ring = sum(x - pad, y - pad, x + side + pad, y + side + pad) as i64 - inner;
                let score = inner - 2 * ring;
                if score > best {
                    (best, bx, by, best_fill) = (score, x, y, inner as f64 / (side * side) as f64);
                }
            }
        }
        if best <= 0 {
            return None;
        }
        // Weighted centroid in a window around the best box.
        let margin = side / 2 + 2;
        let (x0, y0) = (bx.saturating_sub(margin), by.saturating_sub(margin));
        let (x1, y1) = ((bx + side + margin).min(w), (by + side + margin).min(h));
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for y in y0..y1 {
            for x in x0..x1 {
                let wgt = self.weights[y * w + x] as f64;
                sx += wgt * (x as f64 + 0.5);
                sy += wgt * (y as f64 + 0.5);
                sw += wgt;
            }
        }
        (sw > 0.0).then(|| Blob {
            x: sx / sw + region.x0 as f64,
            y: sy / sw + region.y0 as f64,
            fill: (best_fill / (std::f64::consts::PI / 4.0)).min(1.0),
        })
    }

    /// Each pixel's foreground weight in `region`, and the integral image of where there is
    /// foreground at all.
    fn weigh(&mut self, image: &[u8], grid: &RectGrid, region: Region, foreground: &Foreground) {
        let (gw, gh) = (grid.width, grid.height);
        let (w, h) = (region.width(), region.height());
        self.weights.resize(w * h, 0);
        self.integral.clear();
        self.integral.resize((w + 1) * (h + 1), 0);
        // Capped low, so that the shading of the ball does not pull its centre toward the
        // light; against a level (no model), all foreground weighs the same.
        let cap = match foreground {
            Foreground::Background { threshold, .. } => 2 * threshold,
            Foreground::Level(_) => 1,
        };
        for y in 0..h {
            let mut run = 0u32;
            let gy = y + region.y0;
            for x in 0..w {
                let gx = x + region.x0;
                let i = gy * gw + gx;
                let diff = match foreground {
                    // One-sided: in this channel the grey ball is always above the wood and the
                    // holes, so where the model still holds an old image of the ball (a ghost,
                    // below the current image) nothing is taken for the ball.
                    Foreground::Background {
                        model,
                        threshold,
                        edge_contrast,
                    } => {
                        let edge = if gx > 0 && gy > 0 && gx + 1 < gw && gy + 1 < gh {
                            (model[i + 1] as i32 - model[i - 1] as i32).abs()
                                + (model[i + gw] as i32 - model[i - gw] as i32).abs()
                        } else {
                            i32::MAX
                        };
                        let d = image[i] as i32 - model[i] as i32;
                        if d > *threshold && edge < *edge_contrast {
                            d
                        } else {
                            0
                        }
                    }
                    Foreground::Level(level) => (image[i] as i32 - level).max(0),
                };
                let fg = diff > 0;
                self.weights[y * w + x] = diff.min(cap) as u16;
                run += fg as u32;
                self.integral[(y + 1) * (w + 1) + x + 1] = self.integral[y * (w + 1) + x + 1] + run;
            }
        }
    }
}

/// The median grey level of `image` (a histogram's).
pub fn median(image: &[u8]) -> u8 {
    let mut histogram = [0usize; 256];
    for v in image {
        histogram[*v as usize] += 1;
    }
    let mut seen = 0;
    for (level, n) in histogram.iter().enumerate() {
        seen += n;
        if 2 * seen >= image.len() {
            return level as u8;
        }
    }
    255
}

/// Paints over a disc of `radius` pixels around (x, y) with the median of the ring just outside
/// it: the first background model must not hold a ball that lay still from the first frame.
pub fn paint_out(image: &mut [u8], grid: &RectGrid, x: f64, y: f64, radius: f64) {
    let (w, h) = (grid.width as i64, grid.height as i64);
    let reach = (1.5 * radius).ceil() as i64;
    let (cx, cy) = (x.floor() as i64, y.floor() as i64);
    let pixels = || {
        (cy - reach..=cy + reach)
            .flat_map(move |py| (cx - reach..=cx + reach).map(move |px| (px, py)))
            .filter(move |&(px, py)| px >= 0 && py >= 0 && px < w && py < h)
            .map(move |(px, py)| {
                let d = ((px as f64 + 0.5 - x).powi(2) + (py as f64 + 0.5 - y).powi(2)).sqrt();
                ((py * w + px) as usize, d)
            })
    };
    let ring: Vec<u8> = pixels()
        .filter(|(_, d)| *d > radius && *d <= 1.5 * radius)
        .map(|(i, _)| image[i])
        .collect();
    if ring.is_empty() {
        return;
    }
    let fill = median(&ring);
    for (i, d) in pixels() {
        if d <= radius {
            image[i] = fill;
        }
    }
}
