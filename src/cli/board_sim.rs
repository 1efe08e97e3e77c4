//! `labyrinth board-sim`: the simulated board behind the real board's interfaces — a servo
//! controller on a pseudo-terminal (decoding the chosen protocol into servo targets) and a
//! camera serving MJPEG over HTTP — in real time, so that `labyrinth hardware` can play it
//! exactly as it would play a real board.

use std::collections::VecDeque;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use anyhow::Context;
use clap::Args;
use image::codecs::jpeg::JpegEncoder;
use labyrinth::camera::{BoardView, Frame, MjpegServer, SyntheticCamera, SyntheticConfig};
use labyrinth::hardware::{Calibration, Protocol};
use labyrinth::level::find_level;
use labyrinth::runs::Directions;
use labyrinth::sim::{BoardSim, RunStatus};

mod serial;

use serial::{Received, commanded, open_pair, serve_serial};

use super::board::BoardArgs;
use super::hardware::load_config;
use super::vision::Renderer;

/// The simulation's step, seconds (the camera's frame period at 50 fps).
const STEP_S: f64 = 0.02;
/// A fallen ball, or one at a maze's goal, is put back at the start after this long, seconds
/// (a person would).
const PUT_BACK_S: f64 = 1.0;
/// On a maze, a ball left away from the start (farther than this, metres) while the board is
/// held level for `LEVEL_WAIT_S` is put at the start.
const AT_START_M: f64 = 0.01;
const LEVEL_WAIT_S: f64 = 2.0;
/// The longest `--camera-latency`, seconds (frames queue for it in memory).
const LONGEST_SIMULATED_LATENCY_S: f64 = 2.0;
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
    /// Which renderer draws the camera's frames: the synthetic camera (fast: 50 fps, the
    /// webcam's lens, exposure and latency), or the game's 3D scene (its lights, shadows and
    /// highlights; a window, so under Xvfb without a display; as fast as it draws).
    #[arg(long, value_enum, default_value_t = Renderer::Synthetic)]
    renderer: Renderer,
    /// Write where the ball truly was after every step (CSV: `exposed_at_unix_s,x_m,y_m`, the
    /// time on the clock of the frames' `X-Timestamp`), to check a vision against.
    #[arg(long, value_name = "FILE")]
    truth: Option<PathBuf>,
    /// The synthetic camera's latency from exposure to sending, seconds, in place of the
    /// board's (a slow webcam; encoding, HTTP and decoding add theirs).
    #[arg(long, value_name = "S")]
    camera_latency: Option<f64>,
}

pub fn run(args: BoardSimArgs) -> anyhow::Result<ExitCode> {
    if let Some(s) = args.camera_latency
        && !(0.0..=LONGEST_SIMULATED_LATENCY_S).contains(&s)
    {
        anyhow::bail!(
            "--camera-latency must lie within 0–{LONGEST_SIMULATED_LATENCY_S} s, got {s}"
        );
    }
    let level = find_level(&args.level)?;
    #[cfg(feature = "render")]
    if matches!(args.renderer, Renderer::Bevy) {
        super::require_display("--renderer bevy", Some("--renderer synthetic"))?;
    }
    let (config, _) = load_config(args.config.clone())?;
    let calibration = config.calibration;
    let mut sim = BoardSim::new(&level, args.board.sim(args.seed, &level))
        .context("building the simulated board")?;
    sim.place_ball(level.start, [0.0, 0.0]);
    let server = Arc::new(
        MjpegServer::bind(&format!("127.0.0.1:{}", args.camera_http))
            .with_context(|| format!("serving the camera on port {}", args.camera_http))?,
    );
    // Ctrl-C is how a session without `--seconds` ends: the loop stops (and with it the 3D
    // renderer, which watches the same flag) and the port's folder goes. Set before the port
    // is announced, so a client's first Ctrl-C finds it, and before the 3D renderer's app,
    // whose own handler then stands aside (with Bevy's, a first Ctrl-C was seen not to end
    // the session).
    let over = Arc::new(AtomicBool::new(false));
    {
        let over = over.clone();
        if let Err(e) = ctrlc::set_handler(move || over.store(true, Ordering::SeqCst)) {
            eprintln!("board-sim: Ctrl-C will not clean up ({e})");
        }
    }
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
    let board = BoardLoop {
        sim,
        level,
        calibration,
        protocol: args.protocol,
        seconds: args.seconds,
        drop_serial_at: args.drop_serial_at,
        freeze_camera_at: args.freeze_camera_at,
        received: received.clone(),
        cut,
        truth: match &args.truth {
            Some(path) => Some(TruthLog::create(path)?),
            None => None,
        },
        over,
    };
    let result = match args.renderer {
        Renderer::Synthetic => {
            // The board's camera: its exposure, and its latency (sensor readout and USB, in
            // steps) on top of the real one of encoding, HTTP and decoding.
            let sensing = args.board.sensing(args.seed);
            let camera = SyntheticCamera::new(
                &board.level,
                SyntheticConfig {
                    seed: args.seed,
                    ..SyntheticConfig::default()
                },
            );
            board.run(Frames::Synthetic {
                camera: Box::new(camera),
                exposure_s: sensing.exposure_s,
                latency_steps: args
                    .camera_latency
                    .map_or(sensing.latency_ticks as u64, |s| {
                        (s / STEP_S).round() as u64
                    }),
                in_flight: VecDeque::new(),
                server,
            })
        }
        Renderer::Bevy => with_bevy_camera(board, server),
    };
    stop.store(true, Ordering::SeqCst);
    let _ = serial.join();
    let n = received.lock().map(|r| r.commands).unwrap_or(0);
    eprintln!("board-sim: {n} servo commands received");
    let _ = std::fs::remove_dir_all(&dir);
    result?;
    Ok(ExitCode::SUCCESS)
}

/// The 3D renderer needs the main thread (its window): the board runs on another one and hands
/// it views; frames leave as soon as they are drawn (their age is the renderer's time).
#[cfg(feature = "render")]
fn with_bevy_camera(board: BoardLoop, server: Arc<MjpegServer>) -> anyhow::Result<()> {
    use labyrinth::camera::{CameraPose, Intrinsics};
    use labyrinth::game::webcam_render::{WebcamStreamOptions, stream};
    let latest = Arc::new(Mutex::new(None));
    let (level, over) = (board.level.clone(), board.over.clone());
    let looping = {
        let (latest, over) = (latest.clone(), over.clone());
        std::thread::spawn(move || {
            let result = board.run(Frames::Bevy { latest });
            over.store(true, Ordering::SeqCst);
            result
        })
    };
    let rendered = stream(WebcamStreamOptions {
        level,
        intrinsics: Intrinsics::default(),
        pose: CameraPose::default(),
        latest,
        over: over.clone(),
        sink: Box::new(move |frame, exposed_at| match jpeg(&frame) {
            Ok(bytes) => server.publish_exposed_at(bytes, exposed_at),
            Err(e) => eprintln!("board-sim: {e:#}"),
        }),
    });
    // A renderer that ended (its window closed, a signal) or failed (no display) stops the
    // board too.
    over.store(true, Ordering::SeqCst);
    let looped = looping
        .join()
        .map_err(|_| anyhow::anyhow!("the board loop panicked"))?;
    rendered.context("the 3D renderer (under Xvfb without a display: xvfb-run -a …)")?;
    looped
}

#[cfg(not(feature = "render"))]
fn with_bevy_camera(_: BoardLoop, _: Arc<MjpegServer>) -> anyhow::Result<()> {
    anyhow::bail!("built without the `render` feature: only the synthetic renderer works")
}

/// Where the board's frames go.
enum Frames {
    /// Rendered here and sent `latency_steps` after their exposure.
    Synthetic {
        camera: Box<SyntheticCamera>,
        exposure_s: f64,
        latency_steps: u64,
        in_flight: VecDeque<(u64, Vec<u8>, SystemTime)>,
        server: Arc<MjpegServer>,
    },
    /// Handed to the 3D renderer, which draws the newest when it is ready.
    Bevy {
        latest: Arc<Mutex<Option<(BoardView, SystemTime)>>>,
    },
}

impl Frames {
    /// Step `k` ended with the board as `sim` has it, at the wall-clock time `exposed_at`.
    fn exposed(&mut self, sim: &BoardSim, k: u64, exposed_at: SystemTime) -> anyhow::Result<()> {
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
            Frames::Bevy { latest } => {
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
            in_flight, server, ..
        } = self
        {
            while in_flight.front().is_some_and(|f| f.0 <= k) {
                let (_, frame, exposed_at) = in_flight.pop_front().expect("checked");
                server.publish_exposed_at(frame, exposed_at);
            }
        }
    }
}

/// The simulated board in real time, its servos read from what the serial line received.
struct BoardLoop {
    sim: BoardSim,
    level: labyrinth::level::Level,
    calibration: Calibration,
    protocol: Protocol,
    seconds: Option<f64>,
    drop_serial_at: Option<f64>,
    freeze_camera_at: Option<f64>,
    received: Arc<Mutex<Received>>,
    cut: Arc<AtomicBool>,
    truth: Option<TruthLog>,
    /// Set when the session is over: by the loop at its end, or by the 3D renderer when its
    /// window closes (the loop then stops).
    over: Arc<AtomicBool>,
}

impl BoardLoop {
    fn run(mut self, mut frames: Frames) -> anyhow::Result<()> {
        let (sim, level) = (&mut self.sim, &self.level);
        let (start, start_clock) = (Instant::now(), SystemTime::now());
        let (mut done_since, mut level_since): (Option<f64>, Option<f64>) = (None, None);
        let directions = Directions::for_level(level);
        let mut cut_done = false;
        for k in 0u64.. {
            let t = k as f64 * STEP_S;
            if self.seconds.is_some_and(|s| t >= s) || self.over.load(Ordering::SeqCst) {
                break;
            }
            let due = start + Duration::from_secs_f64(t);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            // Faults by the wall clock: a simulation catching up after a stall must not
            // shorten them.
            let wall = start.elapsed().as_secs_f64();
            if !cut_done && self.drop_serial_at.is_some_and(|s| wall >= s) {
                self.cut.store(true, Ordering::SeqCst);
                cut_done = true;
            }
            let u = commanded(&self.received, &self.calibration, self.protocol);
            sim.advance(u, STEP_S);
            // The person at the board: a fallen ball is put back at the start; on a maze (runs
            // go from start to goal) so is one at the goal, and one left elsewhere while the
            // board is held level (the loop waits for it at the start).
            level_since = if u == [0.0, 0.0] {
                level_since.or(Some(t))
            } else {
                None
            };
            let away = {
                let p = sim.ball().position;
                (p[0] - level.start[0]).hypot(p[1] - level.start[1]) > AT_START_M
            };
            let put_back = match sim.status() {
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
            // The board as it is at the end of this step, which the wall clock reaches a step
            // from now: its frame is stamped with that time.
            let exposed_at = start_clock + Duration::from_secs_f64(t + STEP_S);
            if let Some(truth) = &mut self.truth {
                truth.write(exposed_at, sim.ball().position)?;
            }
            let frozen = self
                .freeze_camera_at
                .is_some_and(|s| (s..s + OUTAGE_S).contains(&wall));
            // Behind by more than a frame (a loaded machine): skip this frame and catch up, as
            // a camera drops frames, rather than fall further behind.
            let late = Instant::now() > due + Duration::from_secs_f64(STEP_S);
            if !frozen && !late {
                frames.exposed(sim, k, exposed_at)?;
            }
            frames.send_due(k);
        }
        Ok(())
    }
}

/// `--truth`: the ball's true position after every step, flushed as it goes (a reader may
/// follow it while the board runs).
struct TruthLog {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
}

impl TruthLog {
    fn create(path: &std::path::Path) -> anyhow::Result<TruthLog> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("creating the truth file {}", path.display()))?;
        let mut log = TruthLog {
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(file),
        };
        log.line(format_args!("exposed_at_unix_s,x_m,y_m"))?;
        Ok(log)
    }

    fn write(&mut self, at: SystemTime, position: [f64; 2]) -> anyhow::Result<()> {
        let t = at
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or_default()
            .as_secs_f64();
        self.line(format_args!("{t:.6},{:.6},{:.6}", position[0], position[1]))
    }

    fn line(&mut self, text: std::fmt::Arguments) -> anyhow::Result<()> {
        writeln!(self.out, "{text}")
            .and_then(|()| self.out.flush())
            .with_context(|| format!("writing the truth file {}", self.path.display()))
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
