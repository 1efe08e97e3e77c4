//! Vision: from a camera frame to the ball's position on the board, as in the paper. All plain
//! Rust: `markers`, `homography`, `background` and `pipeline`.

pub mod background;
pub mod ball;
pub mod calibration;
pub mod camera_error;
pub mod corners;
pub mod homography;
pub mod locate;
pub mod marker_hues;
pub mod markers;
pub mod pipeline;
pub mod plugin;
pub mod rectify;
pub mod score;

pub use camera_error::{CameraErrorLog, CameraErrorSummary};
pub use homography::Homography;
pub use markers::{MarkerColours, MarkerState};
pub use pipeline::{Detection, Vision, VisionConfig};
pub use plugin::{
    CameraErrorRecord, DrawnBall, FrameLatency, LatestFrame, MarkerStatus, PerceivePlugin,
    Pipeline, SensedFrame,
};
