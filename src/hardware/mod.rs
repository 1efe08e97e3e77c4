//! The real board's servos (feature `servo`): protocol encoders (`protocol`), the servo output
//! with calibration, clamping and rate limits over any byte stream (`servos`), the servo thread
//! that reconnects (`link`), the process-wide safety switch (`safety`), and the calibration file
//! (`config`). Plain Rust; the serial port is just a `Read + Write`.

pub mod app;
pub mod config;
pub mod decode;
pub mod emulator;
pub mod link;
pub mod plugin;
pub mod protocol;
pub mod safety;
pub mod servos;
pub mod session;

pub use app::{HardwareSetup, headless_hardware_app};
pub use config::HardwareConfig;
pub use link::{LinkStatus, Port, PortOpener, ServoLink, Wanted};
pub use plugin::{CameraInput, HardwarePlugin, HardwareStatus, Hold, Paused, ServoOutput};
pub use protocol::{Protocol, ServoEncoder};
pub use servos::{AxisCalibration, Calibration, Servos};
pub use session::{Say, SessionEnd, add_session};
