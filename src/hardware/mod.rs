//! The real board's servos (feature `servo`): protocol encoders (`protocol`) and the servo
//! output with calibration, clamping and rate limits over any byte stream (`servos`). Plain
//! Rust; the serial port is just a `Read + Write`.

pub mod protocol;
pub mod servos;

pub use protocol::Protocol;
pub use servos::{AxisCalibration, Calibration, Servos};
