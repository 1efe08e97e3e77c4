//! Camera frames: what Sense takes from a camera, and the sources that make them — a synthetic
//! camera that renders the simulated board, a folder of image files, an MJPEG stream over HTTP,
//! and a webcam (feature `webcam`) on a capture thread.

pub mod board_texture;
pub mod board_view;
pub mod capture;
pub mod checkerboard;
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

/// Anything that yields frames.
pub trait FrameSource {
    /// The next frame, or `None` when there is none (end of a recording, camera lost).
    fn next_frame(&mut self) -> Option<Frame>;
}
