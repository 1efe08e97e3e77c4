//! The emulator's clock: the wall clock for a board people and `labyrinth hardware` play in
//! real time, or a stepped one that is always on time, for tests that do not wait.

use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

/// Seconds since the session started, and waiting for a later time.
pub trait Clock: Send + Sync {
    /// Seconds since the start.
    fn now_s(&self) -> f64;
    /// Waits until `t` seconds after the start (returns at once when that has passed).
    fn sleep_until(&self, t: f64);
    /// The wall-clock time of the start (frames are stamped from it).
    fn started(&self) -> SystemTime;
}

/// Real time.
pub struct WallClock {
    start: Instant,
    started: SystemTime,
}

impl WallClock {
    pub fn start() -> WallClock {
        WallClock {
            start: Instant::now(),
            started: SystemTime::now(),
        }
    }
}

impl Clock for WallClock {
    fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn sleep_until(&self, t: f64) {
        let due = self.start + Duration::from_secs_f64(t);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }

    fn started(&self) -> SystemTime {
        self.started
    }
}

/// A clock that jumps to whatever time is waited for: never late, never sleeping.
pub struct SteppedClock {
    now: Mutex<f64>,
    started: SystemTime,
}

impl SteppedClock {
    /// At 0 s, started at `started`.
    pub fn new(started: SystemTime) -> SteppedClock {
        SteppedClock {
            now: Mutex::new(0.0),
            started,
        }
    }

    /// Moves the clock to `t` seconds (never back).
    pub fn set(&self, t: f64) {
        let mut now = self.now.lock().unwrap_or_else(|e| e.into_inner());
        *now = now.max(t);
    }
}

impl Clock for SteppedClock {
    fn now_s(&self) -> f64 {
        *self.now.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn sleep_until(&self, t: f64) {
        self.set(t);
    }

    fn started(&self) -> SystemTime {
        self.started
    }
}
