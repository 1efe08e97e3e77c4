//! The simulated board behind the real board's interfaces (what `labyrinth board-sim` runs): a
//! servo controller on a pseudo-terminal decoding the chosen protocol into servo targets
//! (`serial`), the board stepped in time with a clock, a person at the board putting the ball
//! back (`person`), and frames of the board stamped with when they were exposed, for a camera
//! that serves them (MJPEG over HTTP in `board-sim`). The clock is injectable: with a
//! [`SteppedClock`] the emulator runs as fast as it computes, for tests that do not wait.

pub mod clock;
pub mod person;
pub mod serial;

use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use image::codecs::jpeg::JpegEncoder;

pub use clock::{Clock, SteppedClock, WallClock};
pub use person::Person;
pub use serial::{ControllerSide, Received, commanded, open_pair, serve_serial};

use super::{Calibration, Protocol};
use crate::camera::{BoardView, Frame, SyntheticCamera};
use crate::level::Level;
use crate::ron_file::FileError;
use crate::sim::BoardSim;

/// The simulation's step, seconds (the camera's frame period at 50 fps).
pub const STEP_S: f64 = 0.02;
/// The longest simulated camera latency, seconds (frames queue for it in memory).
pub const LONGEST_SIMULATED_LATENCY_S: f64 = 2.0;
/// How long the serial line stays down, and the camera frozen, when the fault plan says so.
pub const OUTAGE_S: f64 = 2.0;
/// The Arduino sketch levels the board after this long without a command.
pub const ARDUINO_SILENCE_S: f64 = 0.5;

/// Why the emulator stopped early.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    #[error(transparent)]
    Truth(#[from] FileError),
    #[error("encoding a camera frame: {0}")]
    Jpeg(#[from] image::ImageError),
}

/// When the fault plan cuts the serial line and freezes the camera, seconds on the clock.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// Cut the serial line at S seconds, for [`OUTAGE_S`] (the port's path stays the same).
    pub drop_serial_at: Option<f64>,
    /// Send no frames from S seconds on, for [`OUTAGE_S`].
    pub freeze_camera_at: Option<f64>,
}

impl Faults {
    /// Whether the camera is frozen at `t` seconds.
    pub fn frozen(&self, t: f64) -> bool {
        self.freeze_camera_at
            .is_some_and(|s| (s..s + OUTAGE_S).contains(&t))
    }
}

/// A frame on its way out: sent at its step, stamped with its exposure's wall-clock time.
pub type FrameSink = Box<dyn FnMut(Vec<u8>, SystemTime) + Send + Sync>;

/// Where the board's frames go.
pub enum Frames {
    /// Rendered here as JPEG and handed to `send` `latency_steps` after their exposure.
    Synthetic {
        camera: Box<SyntheticCamera>,
        exposure_s: f64,
        latency_steps: u64,
        in_flight: VecDeque<(u64, Vec<u8>, SystemTime)>,
        send: FrameSink,
    },
    /// Handed to another renderer (the game's 3D scene), which draws the newest when ready.
    Shared {
        latest: Arc<Mutex<Option<(BoardView, SystemTime)>>>,
    },
}

impl Frames {
    /// Step `k` ended with the board as `sim` has it, at the wall-clock time `exposed_at`.
    fn exposed(
        &mut self,
        sim: &BoardSim,
        k: u64,
        exposed_at: SystemTime,
    ) -> Result<(), EmulatorError> {
        match self {
            Frames::Synthetic {
                camera,
                exposure_s,
                latency_steps,
                in_flight,
                ..
            } => {
                let frame = jpeg(&camera.render(&sim.camera_view(*exposure_s)))?;
                in_flight.push_back((k + 1 + *latency_steps, frame, exposed_at));
            }
            Frames::Shared { latest } => {
                if let Ok(mut slot) = latest.lock() {
                    *slot = Some((sim.camera_view(0.0), exposed_at));
                }
            }
        }
        Ok(())
    }

    /// Sends the frames due by step `k`.
    fn send_due(&mut self, k: u64) {
        if let Frames::Synthetic {
            in_flight, send, ..
        } = self
        {
            while in_flight.front().is_some_and(|f| f.0 <= k) {
                let (_, frame, exposed_at) = in_flight.pop_front().expect("checked");
                send(frame, exposed_at);
            }
        }
    }
}

/// The simulated board in time with `clock`, its servos read from what the serial line
/// received.
pub struct BoardEmulator {
    pub sim: BoardSim,
    pub level: Level,
    pub calibration: Calibration,
    pub protocol: Protocol,
    /// Stop after this many seconds (`None`: until `over`).
    pub seconds: Option<f64>,
    pub faults: Faults,
    pub received: Arc<Mutex<Received>>,
    /// Set to cut the serial line (the serial side clears it).
    pub cut: Arc<AtomicBool>,
    pub truth: Option<TruthLog>,
    /// Set when the session is over: by the loop at its end, or from outside (Ctrl-C, a
    /// renderer whose window closed).
    pub over: Arc<AtomicBool>,
    pub clock: Arc<dyn Clock>,
}

impl BoardEmulator {
    /// Steps the board until `seconds` or `over`, a step each [`STEP_S`] of the clock.
    pub fn run(mut self, mut frames: Frames) -> Result<(), EmulatorError> {
        let mut person = Person::new(&self.level);
        let mut cut_done = false;
        let started = self.clock.started();
        for k in 0u64.. {
            let t = k as f64 * STEP_S;
            if self.seconds.is_some_and(|s| t >= s) || self.over.load(Ordering::SeqCst) {
                break;
            }
            self.clock.sleep_until(t);
            // Faults by the clock: a simulation catching up after a stall must not shorten them.
            let wall = self.clock.now_s();
            if !cut_done && self.faults.drop_serial_at.is_some_and(|s| wall >= s) {
                self.cut.store(true, Ordering::SeqCst);
                cut_done = true;
            }
            let u = commanded(&self.received, &self.calibration, self.protocol, wall);
            self.sim.advance(u, STEP_S);
            person.after_step(&mut self.sim, t, u);
            // The board as it is at the end of this step, which the clock reaches a step from
            // now: its frame is stamped with that time.
            let exposed_at = started + Duration::from_secs_f64(t + STEP_S);
            if let Some(truth) = &mut self.truth {
                truth.write(exposed_at, self.sim.ball().position)?;
            }
            // Behind by more than a frame (a loaded machine): skip this frame and catch up, as
            // a camera drops frames, rather than fall further behind.
            let late = self.clock.now_s() > t + STEP_S;
            if !self.faults.frozen(wall) && !late {
                frames.exposed(&self.sim, k, exposed_at)?;
            }
            frames.send_due(k);
        }
        Ok(())
    }
}

/// `--truth`: the ball's true position after every step, flushed as it goes (a reader may
/// follow it while the board runs).
pub struct TruthLog {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
}

impl TruthLog {
    pub fn create(path: &Path) -> Result<TruthLog, FileError> {
        let file = std::fs::File::create(path).map_err(|e| FileError::io(path, e))?;
        let mut log = TruthLog {
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(file),
        };
        log.line(format_args!("exposed_at_unix_s,x_m,y_m"))?;
        Ok(log)
    }

    fn write(&mut self, at: SystemTime, position: [f64; 2]) -> Result<(), FileError> {
        let t = at
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or_default()
            .as_secs_f64();
        self.line(format_args!("{t:.6},{:.6},{:.6}", position[0], position[1]))
    }

    fn line(&mut self, text: std::fmt::Arguments) -> Result<(), FileError> {
        writeln!(self.out, "{text}")
            .and_then(|()| self.out.flush())
            .map_err(|e| FileError::io(&self.path, e))
    }
}

/// A frame as JPEG (quality 90), as a webcam sends it.
pub fn jpeg(frame: &Frame) -> Result<Vec<u8>, image::ImageError> {
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, 90).encode(
        &frame.rgb,
        frame.width,
        frame.height,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests;
