//! Capture on its own thread into a latest-frame slot. The loop never waits for the camera: it
//! takes the newest frame when there is one and learns from the status when there is none.
//!
//! The source is opened *on* the capture thread (a webcam handle is neither `Send` nor `Sync`),
//! and opened again after it fails, so an unplugged camera comes back by itself when replugged.
//! Decoding (MJPEG) happens here too, off the loop thread.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use super::Frame;
use super::raw::RawFrame;
use crate::sync::lock;

/// Why a source gave no frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GrabError {
    /// The device went away or failed: reopen and carry on.
    #[error("camera lost: {0}")]
    Lost(String),
    /// A finite source (files) has no more frames.
    #[error("no more frames")]
    Ended,
}

/// A camera, or anything that behaves like one. `grab` blocks until the next frame.
pub trait Grab {
    fn grab(&mut self) -> Result<RawFrame, GrabError>;

    /// When the last grabbed frame's exposure ended, if the source knows (most do not).
    fn exposed_at(&self) -> Option<SystemTime> {
        None
    }
}

/// Opens the source (on the capture thread); an error is retried after the retry interval.
pub type Opener = Box<dyn FnMut() -> Result<Box<dyn Grab>, String> + Send>;

/// A decoded frame in the slot.
#[derive(Debug, Clone)]
pub struct Captured {
    pub frame: Frame,
    /// Counts frames since the capture started (gaps: frames the loop never took).
    pub sequence: u64,
    /// When it arrived.
    pub at: Instant,
    /// How old it was when it arrived (from the source's timestamp), if the source said.
    pub age_on_arrival: Option<Duration>,
}

/// What the capture thread has been through.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaptureStatus {
    pub open: bool,
    pub frames: u64,
    /// Times the source was opened (1 when it never failed).
    pub opens: u32,
    pub failed_opens: u32,
    pub decode_errors: u64,
    /// A finite source ran out.
    pub ended: bool,
    pub last_error: Option<String>,
}

#[derive(Default)]
struct Shared {
    latest: Mutex<Option<Captured>>,
    status: Mutex<CaptureStatus>,
    stop: AtomicBool,
    /// Wakes the thread early from a retry wait when stopping.
    wake: Condvar,
}

/// The running capture thread; dropping it stops the thread.
pub struct Capture {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl Capture {
    /// Starts capturing from what `open` opens; after a failure waits `retry` and opens again.
    pub fn spawn(mut open: Opener, retry: Duration) -> Capture {
        let shared = Arc::new(Shared::default());
        let for_thread = shared.clone();
        let thread = std::thread::Builder::new()
            .name("camera".into())
            .spawn(move || run(&for_thread, &mut open, retry))
            .expect("spawning the camera thread");
        Capture {
            shared,
            thread: Some(thread),
        }
    }

    /// The newest frame not taken before, if any.
    pub fn take_new(&self) -> Option<Captured> {
        lock(&self.shared.latest).take()
    }

    pub fn status(&self) -> CaptureStatus {
        lock(&self.shared.status).clone()
    }
}

impl Drop for Capture {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.wake.notify_all();
        if let Some(t) = self.thread.take() {
            // A source blocked in `grab` returns within a frame period.
            let _ = t.join();
        }
    }
}

fn run(shared: &Shared, open: &mut Opener, retry: Duration) {
    let stopping = || shared.stop.load(Ordering::SeqCst);
    let mut sequence = 0;
    while !stopping() {
        let mut source = match open() {
            Ok(s) => {
                let mut st = lock(&shared.status);
                st.open = true;
                st.opens += 1;
                s
            }
            Err(e) => {
                let mut st = lock(&shared.status);
                st.failed_opens += 1;
                st.last_error = Some(e);
                drop(st);
                wait(shared, retry);
                continue;
            }
        };
        while !stopping() {
            match source.grab() {
                Ok(raw) => match raw.decode() {
                    Ok(frame) => {
                        sequence += 1;
                        let age_on_arrival = source
                            .exposed_at()
                            .map(|t| SystemTime::now().duration_since(t).unwrap_or_default());
                        *lock(&shared.latest) = Some(Captured {
                            frame,
                            sequence,
                            at: Instant::now(),
                            age_on_arrival,
                        });
                        lock(&shared.status).frames += 1;
                    }
                    Err(e) => {
                        let mut st = lock(&shared.status);
                        st.decode_errors += 1;
                        st.last_error = Some(e.to_string());
                    }
                },
                Err(GrabError::Ended) => {
                    let mut st = lock(&shared.status);
                    st.open = false;
                    st.ended = true;
                    return;
                }
                Err(GrabError::Lost(e)) => {
                    let mut st = lock(&shared.status);
                    st.open = false;
                    st.last_error = Some(e);
                    break;
                }
            }
        }
        drop(source);
        if !stopping() {
            wait(shared, retry);
        }
    }
}

fn wait(shared: &Shared, retry: Duration) {
    let guard = lock(&shared.status);
    let _ = shared
        .wake
        .wait_timeout_while(guard, retry, |_| !shared.stop.load(Ordering::SeqCst));
}
