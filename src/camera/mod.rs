//! Camera frames: what Sense takes from a camera, and the sources that make them — a synthetic
//! camera that renders the simulated board, a folder of image files, an MJPEG stream over HTTP,
//! and a webcam (feature `webcam`) on a capture thread.

pub mod board_texture;
pub mod board_view;
pub mod capture;
pub mod checkerboard;
pub mod develop;
pub mod folder;
pub mod http;
pub mod mjpeg_server;
pub mod pinhole;
pub mod raw;
pub mod rays;
pub mod scene;
pub mod synthetic;
#[cfg(feature = "webcam")]
pub mod webcam;
pub mod webcam_model;

pub use capture::{Capture, CaptureStatus, Captured, Grab, GrabError};
pub use develop::LazyFrame;
pub use folder::{FolderCamera, ImageFolder};
pub use http::HttpCamera;
pub use mjpeg_server::MjpegServer;
pub use pinhole::{CameraPose, Intrinsics};
pub use raw::{PixelFormat, RawFrame};
pub use synthetic::{BallPath, BoardView, SyntheticCamera, SyntheticConfig};
pub use webcam_model::{WebcamModel, WebcamPreset};

/// An RGB8 frame, row-major, with the time it was taken.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    pub time_s: f64,
}

impl Frame {
    pub fn new(width: u32, height: u32, time_s: f64) -> Frame {
        Frame {
            width,
            height,
            rgb: vec![0; (width * height * 3) as usize],
            time_s,
        }
    }

    #[inline]
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// A photo (PNG, JPEG, anything `image` reads) as a frame taken at time 0.
    pub fn open(path: &std::path::Path) -> Result<Frame, image::ImageError> {
        let rgb = image::open(path)?.to_rgb8();
        Ok(Frame {
            width: rgb.width(),
            height: rgb.height(),
            rgb: rgb.into_raw(),
            time_s: 0.0,
        })
    }

    pub fn save_png(&self, path: &std::path::Path) -> Result<(), image::ImageError> {
        image::save_buffer(
            path,
            &self.rgb,
            self.width,
            self.height,
            image::ColorType::Rgb8,
        )
    }
}

/// A rectangle of a frame's pixels, `x0..x1` × `y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelRect {
    /// Every pixel of a `width` × `height` frame.
    pub fn whole(width: u32, height: u32) -> PixelRect {
        PixelRect {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// The pixels within `x0..=x1` × `y0..=y1` (any reals, rounded outward) in a `width` ×
    /// `height` frame.
    pub fn around(x0: f64, y0: f64, x1: f64, y1: f64, width: u32, height: u32) -> PixelRect {
        let clip = |v: f64, n: u32| {
            if v.is_nan() {
                0
            } else {
                v.clamp(0.0, n as f64) as u32
            }
        };
        PixelRect {
            x0: clip(x0.floor(), width),
            y0: clip(y0.floor(), height),
            x1: clip(x1.floor() + 1.0, width),
            y1: clip(y1.floor() + 1.0, height),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.x1 <= self.x0 || self.y1 <= self.y0
    }
}

/// A frame whose pixels may be made only as they are read: the synthetic camera renders just
/// what the pipeline reads; a frame from a real camera has them all.
pub trait FramePixels {
    /// Makes the pixels of `rect` the frame's own before they are read.
    fn need(&mut self, rect: PixelRect);
    /// The frame; only the pixels of rects passed to [`FramePixels::need`] are sure to be set.
    fn frame(&self) -> &Frame;
    /// The frame as it is (to show it).
    fn into_frame(self: Box<Self>) -> Frame;
}

impl FramePixels for Frame {
    fn need(&mut self, _: PixelRect) {}

    fn frame(&self) -> &Frame {
        self
    }

    fn into_frame(self: Box<Self>) -> Frame {
        *self
    }
}

impl FramePixels for &Frame {
    fn need(&mut self, _: PixelRect) {}

    fn frame(&self) -> &Frame {
        self
    }

    fn into_frame(self: Box<Self>) -> Frame {
        (*self).clone()
    }
}

/// Anything that yields frames.
pub trait FrameSource {
    /// The next frame, or `None` when there is none (end of a recording, camera lost).
    fn next_frame(&mut self) -> Option<Frame>;
}
