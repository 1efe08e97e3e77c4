//! The approximate median background model: each pixel steps one grey level toward the current
//! image per frame. Pixels under the ball are not updated, so a ball that stands still is never
//! swallowed into the background (the problem the paper's design must solve).

/// Updates during which the model adapts fast, to start from the scene.
pub const FAST_START_FRAMES: u32 = 20;

#[derive(Debug, Clone)]
pub struct Background {
    pub width: usize,
    pub height: usize,
    model: Vec<u8>,
    frames: u32,
}

impl Background {
    pub fn new(width: usize, height: usize) -> Background {
        Background {
            width,
            height,
            model: Vec::new(),
            frames: 0,
        }
    }

    pub fn is_initialised(&self) -> bool {
        !self.model.is_empty()
    }

    pub fn frames(&self) -> u32 {
        self.frames
    }

    pub fn model(&self) -> &[u8] {
        &self.model
    }

    /// Steps toward `image`, except inside the circle (x, y, radius) in pixels, if any. Until
    /// the model has seen a few frames it adapts faster so that it starts from the scene.
    pub fn update(&mut self, image: &[u8], keep_out: Option<(f64, f64, f64)>) {
        self.update_rows(image, 0..self.height, keep_out);
    }

    /// As [`Background::update`], for `rows` only (the rest of `image` is not read).
    pub fn update_rows(
        &mut self,
        image: &[u8],
        rows: std::ops::Range<usize>,
        keep_out: Option<(f64, f64, f64)>,
    ) {
        self.frames = self.frames.saturating_add(1);
        if self.model.is_empty() {
            self.model = image.to_vec();
            return;
        }
        let step = if self.frames < FAST_START_FRAMES {
            8
        } else {
            1
        };
        for y in rows.start..rows.end.min(self.height) {
            let row = y * self.width;
            let skip = keep_out.and_then(|(cx, cy, r)| {
                let dy = y as f64 + 0.5 - cy;
                (dy.abs() < r).then(|| {
                    let half = (r * r - dy * dy).sqrt();
                    (
                        (cx - half).floor().max(0.0) as usize,
                        ((cx + half).ceil() as usize).min(self.width),
                    )
                })
            });
            for x in 0..self.width {
                if let Some((a, b)) = skip
                    && x >= a
                    && x < b
                {
                    continue;
                }
                let (m, v) = (&mut self.model[row + x], image[row + x]);
                *m = if v > *m {
                    m.saturating_add(step.min(v - *m))
                } else {
                    m.saturating_sub(step.min(*m - v))
                };
            }
        }
    }
}
