//! A synthetic frame developed as it is read: the pipeline asks for the pixels it will read
//! (the markers' windows, the ball's, a stripe of the background) and only those are painted,
//! a lost ball asking for the whole frame. Painted in 16-pixel tiles aligned to the frame, so
//! that the webcam's JPEG blocks (8×8, colour not subsampled) fall as in a whole frame and each
//! tile comes out as the whole render has it.

use std::sync::Arc;

use super::synthetic::{Exposure, Painter};
use super::webcam_model::jpeg_round_trip;
use super::{Frame, FramePixels, PixelRect};

/// Pixels of a tile's side: a multiple of the JPEG block.
const TILE: u32 = 16;

/// A frame taken by a synthetic camera and painted tile by tile as it is read.
pub struct LazyFrame {
    painter: Arc<Painter>,
    exposure: Exposure,
    frame: Frame,
    /// The painting before the JPEG round trip.
    scratch: Frame,
    done: Vec<bool>,
    tiles: [u32; 2],
}

impl LazyFrame {
    /// A frame of `exposure` painted by `painter` (the camera's that took it), nothing painted
    /// yet.
    pub fn new(painter: Arc<Painter>, exposure: Exposure) -> LazyFrame {
        let k = painter.config().intrinsics;
        let tiles = [k.width.div_ceil(TILE), k.height.div_ceil(TILE)];
        LazyFrame {
            frame: Frame::new(k.width, k.height, exposure.time_s()),
            scratch: Frame::new(k.width, k.height, exposure.time_s()),
            painter,
            exposure,
            done: vec![false; (tiles[0] * tiles[1]) as usize],
            tiles,
        }
    }

    /// Stamps the frame with `time_s` (as its camera's driver does).
    pub fn set_time(&mut self, time_s: f64) {
        self.frame.time_s = time_s;
    }

    /// The time the frame is stamped with, seconds.
    pub fn time_s(&self) -> f64 {
        self.frame.time_s
    }

    /// The share of the frame's tiles painted so far.
    pub fn painted_share(&self) -> f64 {
        self.done.iter().filter(|d| **d).count() as f64 / self.done.len() as f64
    }

    fn paint(&mut self, rect: PixelRect) {
        let (w, h) = (self.frame.width, self.frame.height);
        let (tx0, ty0) = (rect.x0.min(w) / TILE, rect.y0.min(h) / TILE);
        let (tx1, ty1) = (rect.x1.min(w).div_ceil(TILE), rect.y1.min(h).div_ceil(TILE));
        let missing =
            |lazy: &LazyFrame, tx: u32, ty: u32| !lazy.done[(ty * lazy.tiles[0] + tx) as usize];
        // The bounding box of the missing tiles, painted (and compressed) at once.
        let (mut bx0, mut by0, mut bx1, mut by1) = (u32::MAX, u32::MAX, 0, 0);
        for ty in ty0..ty1 {
            for tx in tx0..tx1 {
                if missing(self, tx, ty) {
                    (bx0, by0) = (bx0.min(tx), by0.min(ty));
                    (bx1, by1) = (bx1.max(tx + 1), by1.max(ty + 1));
                }
            }
        }
        if bx0 >= bx1 {
            return;
        }
        let region = PixelRect {
            x0: bx0 * TILE,
            y0: by0 * TILE,
            x1: (bx1 * TILE).min(w),
            y1: (by1 * TILE).min(h),
        };
        self.painter
            .paint(&self.exposure, &mut self.scratch, region);
        let (rw, rh) = (region.x1 - region.x0, region.y1 - region.y0);
        let mut part = Frame::new(rw, rh, self.frame.time_s);
        for y in 0..rh {
            let from = (((region.y0 + y) * w + region.x0) * 3) as usize;
            let to = (y * rw * 3) as usize;
            part.rgb[to..to + (rw * 3) as usize]
                .copy_from_slice(&self.scratch.rgb[from..from + (rw * 3) as usize]);
        }
        if let Some(m) = &self.painter.config().webcam {
            jpeg_round_trip(&mut part, m.jpeg_quality);
        }
        for ty in by0..by1 {
            for tx in bx0..bx1 {
                if !missing(self, tx, ty) {
                    continue;
                }
                let (x0, x1) = (tx * TILE, ((tx + 1) * TILE).min(w));
                for y in ty * TILE..((ty + 1) * TILE).min(h) {
                    let to = ((y * w + x0) * 3) as usize;
                    let from = (((y - region.y0) * rw + x0 - region.x0) * 3) as usize;
                    let n = ((x1 - x0) * 3) as usize;
                    self.frame.rgb[to..to + n].copy_from_slice(&part.rgb[from..from + n]);
                }
                self.done[(ty * self.tiles[0] + tx) as usize] = true;
            }
        }
    }
}

impl FramePixels for LazyFrame {
    fn need(&mut self, rect: PixelRect) {
        if !rect.is_empty() {
            self.paint(rect);
        }
    }

    fn frame(&self) -> &Frame {
        &self.frame
    }

    fn into_frame(self: Box<Self>) -> Frame {
        self.frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{BoardView, SyntheticCamera, SyntheticConfig, WebcamPreset};
    use crate::level::find_level;

    /// Windows painted one by one, overlapping, at odd places and the frame's edges, hold the
    /// very pixels of the whole render, through the webcam's JPEG round trip.
    #[test]
    fn painted_windows_are_the_whole_renders_pixels() {
        let level = find_level("brio-medium").unwrap();
        let view = BoardView {
            tilt: [0.05, -0.03],
            ball: Some([0.1, 0.12, 0.006]),
            ball_exposure_start: Some([0.098, 0.12, 0.006]),
            ball_radius: 0.006,
            time_s: 0.37,
            ball_path: None,
        };
        for config in [
            SyntheticConfig::webcam(WebcamPreset::Vga30, 5),
            SyntheticConfig::default(),
        ] {
            let mut whole_camera = SyntheticCamera::new(&level, config);
            let mut camera = SyntheticCamera::new(&level, config);
            for frame in 0..2 {
                let whole = whole_camera.render(&view);
                let mut lazy = camera.take(&view);
                let windows = [
                    PixelRect {
                        x0: 37,
                        y0: 51,
                        x1: 90,
                        y1: 77,
                    },
                    PixelRect {
                        x0: 80,
                        y0: 60,
                        x1: 301,
                        y1: 99,
                    },
                    PixelRect {
                        x0: 600,
                        y0: 430,
                        x1: 640,
                        y1: 480,
                    },
                    PixelRect {
                        x0: 0,
                        y0: 200,
                        x1: 640,
                        y1: 211,
                    },
                ];
                for w in windows {
                    lazy.need(w);
                }
                let got = lazy.frame();
                for w in windows {
                    for y in w.y0..w.y1 {
                        for x in w.x0..w.x1 {
                            assert_eq!(
                                got.pixel(x, y),
                                whole.pixel(x, y),
                                "frame {frame} pixel ({x}, {y}), webcam {}",
                                config.webcam.is_some()
                            );
                        }
                    }
                }
                assert!(lazy.painted_share() < 0.25, "{}", lazy.painted_share());
            }
        }
    }
}
