//! board-sim's servo controller: a pseudo-terminal decoding the chosen protocol into the axes'
//! pulses, cut and brought back under the same path when the fault plan says so.

use std::io::{Read, Write};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use labyrinth::hardware::decode::Decoder;
use labyrinth::hardware::{Calibration, Protocol};
use serialport::{SerialPort, TTYPort};

use super::{ARDUINO_SILENCE_S, OUTAGE_S};

/// What the controller side has received.
#[derive(Default)]
pub struct Received {
    pub pulses: [Option<f64>; 2],
    pub last: Option<Instant>,
    pub commands: u64,
}

/// The tilt the servos are commanded to, radians (level where nothing was received yet, or, for
/// the Arduino, after half a second without a command).
pub fn commanded(
    received: &Mutex<Received>,
    calibration: &Calibration,
    protocol: Protocol,
) -> [f64; 2] {
    let r = received
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let silent = r
        .last
        .is_none_or(|at| at.elapsed().as_secs_f64() > ARDUINO_SILENCE_S);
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

/// A new pseudo-terminal, its device linked at `link` (replacing the old link).
pub fn open_pair(link: &Path, protocol: Protocol) -> anyhow::Result<(TTYPort, TTYPort)> {
    let (mut master, slave) = TTYPort::pair().context("creating a pseudo-terminal")?;
    master.set_timeout(Duration::from_millis(50))?;
    let device = slave.name().context("the pseudo-terminal has no name")?;
    let tmp = link.with_extension("new");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(&device, &tmp)
        .with_context(|| format!("linking {}", tmp.display()))?;
    std::fs::rename(&tmp, link).with_context(|| format!("linking {}", link.display()))?;
    if protocol.encoder().ready_line().is_some() {
        // The sketch's greeting after the reset that opening the port causes.
        master.write_all(b"READY\n")?;
    }
    Ok((master, slave))
}

/// The controller's side of the line: decodes what arrives into the axes' pulses (by the
/// calibration's `channels`, outer and inner); cuts the line when told to, and brings it back
/// under the same path.
pub fn serve_serial(
    mut port: (TTYPort, TTYPort),
    link: &Path,
    protocol: Protocol,
    channels: [u8; 2],
    received: &Mutex<Received>,
    cut: &AtomicBool,
    stop: &AtomicBool,
) {
    let mut decoder = Decoder::new(protocol);
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::SeqCst) {
        if cut.swap(false, Ordering::SeqCst) {
            drop(port);
            eprintln!("board-sim: serial line cut for {OUTAGE_S} s");
            std::thread::sleep(Duration::from_secs_f64(OUTAGE_S));
            port = match open_pair(link, protocol) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("board-sim: the serial line stays down: {e:#}");
                    return;
                }
            };
            decoder = Decoder::new(protocol);
            eprintln!("board-sim: serial line back");
        }
        match port.0.read(&mut buf) {
            Ok(0) => std::thread::sleep(Duration::from_millis(5)),
            Ok(n) => {
                let targets = decoder.feed(&buf[..n]);
                if !targets.is_empty() {
                    let mut r = received
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner);
                    for t in targets {
                        for (axis, c) in channels.iter().enumerate() {
                            if *c == t.channel {
                                r.pulses[axis] = Some(t.pulse_us);
                            }
                        }
                    }
                    r.last = Some(Instant::now());
                    r.commands += 1;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}
