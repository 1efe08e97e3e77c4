//! `labyrinth board-sim`: the simulated board behind the real board's interfaces — a servo
//! controller on a pseudo-terminal (decoding the chosen protocol into servo targets) and a
//! camera serving MJPEG over HTTP — in real time, so that `labyrinth hardware` can play it
//! exactly as it would play a real board.

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use anyhow::Context;
use clap::Args;
use image::codecs::jpeg::JpegEncoder;
use labyrinth::camera::{Frame, MjpegServer, SyntheticCamera, SyntheticConfig};
use labyrinth::hardware::decode::Decoder;
use labyrinth::hardware::{Calibration, Protocol};
use labyrinth::level::find_level;
use labyrinth::runs::Directions;
use labyrinth::sim::{BoardSim, RunStatus};
use serialport::{SerialPort, TTYPort};

use super::board::BoardArgs;
use super::hardware::load_config;

/// The simulation's step, seconds (the camera's frame period at 50 fps).
const STEP_S: f64 = 0.02;
/// A fallen ball, or one at a maze's goal, is put back at the start after this long, seconds
/// (a person would).
const PUT_BACK_S: f64 = 1.0;
/// On a maze, a ball left away from the start (farther than this, metres) while the board is
/// held level for `LEVEL_WAIT_S` is put at the start.
const AT_START_M: f64 = 0.01;
const LEVEL_WAIT_S: f64 = 2.0;
/// How long the serial line stays down, and the camera frozen, when the fault plan says so.
const OUTAGE_S: f64 = 2.0;
/// The Arduino sketch levels the board after this long without a command.
const ARDUINO_SILENCE_S: f64 = 0.5;

#[derive(Args, Debug)]
pub struct BoardSimArgs {
    #[arg(long, default_value = "brio-easy")]
    level: String,
    /// The servo controller to be.
    #[arg(long, value_enum, default_value_t = Protocol::Maestro)]
    protocol: Protocol,
    /// Serve the camera on 127.0.0.1:PORT (0: any free port; the address is printed).
    #[arg(long, value_name = "PORT", default_value_t = 0)]
    camera_http: u16,
    /// Stop after this many seconds (default: until killed).
    #[arg(long)]
    seconds: Option<f64>,
    /// Seed of the board's imperfections and the camera's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    board: BoardArgs,
    /// Calibration the pulses are read with (default: the one `hardware` uses by default).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Fault plan: cut the serial line at S seconds, for 2 s (the port's path stays the same).
    #[arg(long, value_name = "S")]
    drop_serial_at: Option<f64>,
    /// Fault plan: the camera sends no frames from S seconds on, for 2 s.
    #[arg(long, value_name = "S")]
    freeze_camera_at: Option<f64>,
}

/// What the controller side has received.
#[derive(Default)]
struct Received {
    pulses: [Option<f64>; 2],
    last: Option<Instant>,
    commands: u64,
}

pub fn run(args: BoardSimArgs) -> anyhow::Result<ExitCode> {
    let level = find_level(&args.level)?;
    let (config, _) = load_config(args.config.clone())?;
    let calibration = config.calibration;
    let mut sim = BoardSim::new(&level, args.board.sim(args.seed, &level))
        .context("building the simulated board")?;
    sim.place_ball(level.start, [0.0, 0.0]);
    let mut camera = SyntheticCamera::new(
        &level,
        SyntheticConfig {
            seed: args.seed,
            ..SyntheticConfig::default()
        },
    );
    // The board's camera: its exposure, and its latency (sensor readout and USB, in steps) on
    // top of the real one of encoding, HTTP and decoding.
    let sensing = args.board.sensing(args.seed);
    let (exposure_s, latency_steps) = (sensing.exposure_s, sensing.latency_ticks as u64);
    let mut in_flight: VecDeque<(u64, Vec<u8>, SystemTime)> = VecDeque::new();
    let server = MjpegServer::bind(&format!("127.0.0.1:{}", args.camera_http))
        .with_context(|| format!("serving the camera on port {}", args.camera_http))?;
    let dir = std::env::temp_dir().join(format!("labyrinth-board-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let link = dir.join("servo");
    let received = Arc::new(Mutex::new(Received::default()));
    let cut = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let port = open_pair(&link, args.protocol)?;
    println!("servo port: {}", link.display());
    println!("camera: {}", server.url());
    std::io::stdout().flush()?;
    let serial = {
        let (received, cut, stop) = (received.clone(), cut.clone(), stop.clone());
        let (link, protocol) = (link.clone(), args.protocol);
        let channels = [calibration.outer.channel, calibration.inner.channel];
        std::thread::spawn(move || {
            serve_serial(port, &link, protocol, channels, &received, &cut, &stop)
        })
    };
    let (start, start_clock) = (Instant::now(), SystemTime::now());
    let (mut done_since, mut level_since): (Option<f64>, Option<f64>) = (None, None);
    let directions = Directions::for_level(&level);
    let mut cut_done = false;
    for k in 0u64.. {
        let t = k as f64 * STEP_S;
        if args.seconds.is_some_and(|s| t >= s) {
            break;
        }
        let due = start + Duration::from_secs_f64(t);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        // Faults by the wall clock: a simulation catching up after a stall must not shorten
        // them.
        let wall = start.elapsed().as_secs_f64();
        if !cut_done && args.drop_serial_at.is_some_and(|s| wall >= s) {
            cut.store(true, Ordering::SeqCst);
            cut_done = true;
        }
        let u = commanded(&received, &calibration, args.protocol);
        sim.advance(u, STEP_S);
        // The person at the board: a fallen ball is put back at the start; on a maze (runs go
        // from start to goal) so is one at the goal, and one left elsewhere while the board is
        // held level (the loop waits for it at the start).
        let status = sim.status();
        level_since = if u == [0.0, 0.0] {
            level_since.or(Some(t))
        } else {
            None
        };
        let away = {
            let p = sim.ball().position;
            (p[0] - level.start[0]).hypot(p[1] - level.start[1]) > AT_START_M
        };
        let put_back = match status {
            RunStatus::Lost => true,
            _ if directions == Directions::Alternate => false,
            RunStatus::GoalReached => true,
            RunStatus::Rolling => away && level_since.is_some_and(|s| t - s >= LEVEL_WAIT_S),
        };
        if put_back {
            let since = *done_since.get_or_insert(t);
            if t - since >= PUT_BACK_S {
                sim.reset();
                sim.place_ball(level.start, [0.0, 0.0]);
                (done_since, level_since) = (None, None);
            }
        } else {
            done_since = None;
        }
        let frozen = args
            .freeze_camera_at
            .is_some_and(|s| (s..s + OUTAGE_S).contains(&wall));
        // Behind by more than a frame (a loaded machine): skip this frame and catch up, as a
        // camera drops frames, rather than fall further behind.
        let late = Instant::now() > due + Duration::from_secs_f64(STEP_S);
        if !frozen && !late {
            // The board as it is at the end of this step, which the wall clock reaches a step
            // from now: the frame is stamped with that time and sent its latency after it.
            let frame = jpeg(&camera.render(&sim.camera_view(exposure_s)))?;
            let exposed_at = start_clock + Duration::from_secs_f64(t + STEP_S);
            in_flight.push_back((k + 1 + latency_steps, frame, exposed_at));
        }
        while in_flight.front().is_some_and(|f| f.0 <= k) {
            let (_, frame, exposed_at) = in_flight.pop_front().expect("checked");
            server.publish_exposed_at(frame, exposed_at);
        }
    }
    stop.store(true, Ordering::SeqCst);
    let _ = serial.join();
    let n = received.lock().map(|r| r.commands).unwrap_or(0);
    eprintln!("board-sim: {n} servo commands received");
    let _ = std::fs::remove_dir_all(&dir);
    Ok(ExitCode::SUCCESS)
}

/// The tilt the servos are commanded to, radians (level where nothing was received yet, or, for
/// the Arduino, after half a second without a command).
fn commanded(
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
fn open_pair(link: &Path, protocol: Protocol) -> anyhow::Result<(TTYPort, TTYPort)> {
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
fn serve_serial(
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

fn jpeg(frame: &Frame) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, 90)
        .encode(
            &frame.rgb,
            frame.width,
            frame.height,
            image::ExtendedColorType::Rgb8,
        )
        .context("encoding a camera frame")?;
    Ok(out)
}
