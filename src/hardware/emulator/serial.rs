//! The servo controller's side of the line: a pseudo-terminal decoding the chosen protocol into
//! the axes' pulses, cut and brought back under the same path when the fault plan says so.

use std::io::{Read, Write};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use serialport::{SerialPort, TTYPort};

use super::{ARDUINO_SILENCE_S, Clock, OUTAGE_S};
use crate::hardware::decode::Decoder;
use crate::hardware::{Calibration, Protocol};

/// What the controller side has received.
#[derive(Debug, Default)]
pub struct Received {
    pub pulses: [Option<f64>; 2],
    /// When the last command arrived, seconds on the emulator's clock.
    pub last_s: Option<f64>,
    pub commands: u64,
}

/// The tilt the servos are commanded to at `now_s`, radians (level where nothing was received
/// yet, or, for the Arduino, after half a second without a command).
pub fn commanded(
    received: &Mutex<Received>,
    calibration: &Calibration,
    protocol: Protocol,
    now_s: f64,
) -> [f64; 2] {
    let r = received
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let silent = r.last_s.is_none_or(|at| now_s - at > ARDUINO_SILENCE_S);
    if protocol == Protocol::Arduino && silent {
        return [0.0; 2];
    }
    let axes = [calibration.outer, calibration.inner];
    [0, 1].map(|i| {
        r.pulses[i].map_or(0.0, |p| {
            let a = axes[i];
            (p.clamp(a.min_us, a.max_us) - a.neutral_us) / a.us_per_rad
        })
    })
}

/// The decoder of the controller's side, with the channels of the outer and inner axis.
pub struct ControllerSide {
    decoder: Decoder,
    protocol: Protocol,
    channels: [u8; 2],
}

impl ControllerSide {
    pub fn new(protocol: Protocol, channels: [u8; 2]) -> ControllerSide {
        ControllerSide {
            decoder: Decoder::new(protocol),
            protocol,
            channels,
        }
    }

    /// A line brought back: what was half received is gone.
    pub fn restart(&mut self) {
        self.decoder = Decoder::new(self.protocol);
    }

    /// Decodes `bytes` that arrived at `now_s` into `received`.
    pub fn receive(&mut self, bytes: &[u8], received: &Mutex<Received>, now_s: f64) {
        let targets = self.decoder.feed(bytes);
        if targets.is_empty() {
            return;
        }
        let mut r = received
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        for t in targets {
            for (axis, c) in self.channels.iter().enumerate() {
                if *c == t.channel {
                    r.pulses[axis] = Some(t.pulse_us);
                }
            }
        }
        r.last_s = Some(now_s);
        r.commands += 1;
    }
}

/// A new pseudo-terminal, its device linked at `link` (replacing the old link).
pub fn open_pair(link: &Path, protocol: Protocol) -> std::io::Result<(TTYPort, TTYPort)> {
    let (mut master, slave) = TTYPort::pair().map_err(std::io::Error::other)?;
    master
        .set_timeout(Duration::from_millis(50))
        .map_err(std::io::Error::other)?;
    let device = slave
        .name()
        .ok_or_else(|| std::io::Error::other("the pseudo-terminal has no name"))?;
    let tmp = link.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(&device, &tmp)?;
    std::fs::rename(&tmp, link)?;
    if protocol.encoder().ready_line().is_some() {
        // The sketch's greeting after the reset that opening the port causes.
        master.write_all(b"READY\n")?;
    }
    Ok((master, slave))
}

/// The controller's side of the line until `stop`: decodes what arrives; cuts the line when
/// `cut` is set, and brings it back under the same path after [`OUTAGE_S`]. `say` hears what
/// happens to the line.
pub fn serve_serial(
    mut port: (TTYPort, TTYPort),
    link: &Path,
    mut side: ControllerSide,
    received: &Mutex<Received>,
    (cut, stop): (&AtomicBool, &AtomicBool),
    clock: &dyn Clock,
    say: fn(&str),
) {
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::SeqCst) {
        if cut.swap(false, Ordering::SeqCst) {
            drop(port);
            say(&format!("board-sim: serial line cut for {OUTAGE_S} s"));
            std::thread::sleep(Duration::from_secs_f64(OUTAGE_S));
            port = match open_pair(link, side.protocol) {
                Ok(p) => p,
                Err(e) => {
                    say(&format!("board-sim: the serial line stays down: {e}"));
                    return;
                }
            };
            side.restart();
            say("board-sim: serial line back");
        }
        match port.0.read(&mut buf) {
            Ok(0) => std::thread::sleep(Duration::from_millis(5)),
            Ok(n) => side.receive(&buf[..n], received, clock.now_s()),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}
