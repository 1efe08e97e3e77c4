//! `labyrinth board-sim`: the simulated board behind the real board's interfaces — a servo
//! controller on a pseudo-terminal (decoding the chosen protocol into servo targets) and a
//! camera serving MJPEG over HTTP — in real time, so that `labyrinth hardware` can play it
//! exactly as it would play a real board (`labyrinth::hardware::emulator`).

use std::collections::VecDeque;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use clap::Args;
use labyrinth::camera::{MjpegServer, SyntheticCamera, SyntheticConfig};
use labyrinth::hardware::Protocol;
use labyrinth::hardware::emulator::{
    BoardEmulator, ControllerSide, Faults, Frames, LONGEST_SIMULATED_LATENCY_S, Received, STEP_S,
    TruthLog, WallClock, open_pair, serve_serial,
};
use labyrinth::level::find_level;
use labyrinth::sim::BoardSim;

use super::board::BoardArgs;
use super::hardware::load_config;
use super::vision::Renderer;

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
    let over = over_on_ctrl_c();
    let dir = std::env::temp_dir().join(format!("labyrinth-board-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let link = dir.join("servo");
    let received = Arc::new(Mutex::new(Received::default()));
    let (cut, stop) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicBool::new(false)),
    );
    let clock = Arc::new(WallClock::start());
    let port = open_pair(&link, args.protocol)
        .with_context(|| format!("opening the servo port at {}", link.display()))?;
    println!("servo port: {}", link.display());
    println!("camera: {}", server.url());
    std::io::stdout().flush()?;
    let serial = {
        let (received, cut, stop, clock) =
            (received.clone(), cut.clone(), stop.clone(), clock.clone());
        let link = link.clone();
        let side = ControllerSide::new(
            args.protocol,
            [calibration.outer.channel, calibration.inner.channel],
        );
        std::thread::spawn(move || {
            let say = |line: &str| eprintln!("{line}");
            serve_serial(
                port,
                &link,
                side,
                &received,
                (&cut, &stop),
                clock.as_ref(),
                say,
            )
        })
    };
    let board = BoardEmulator {
        sim,
        level,
        calibration,
        protocol: args.protocol,
        seconds: args.seconds,
        faults: Faults {
            drop_serial_at: args.drop_serial_at,
            freeze_camera_at: args.freeze_camera_at,
        },
        received: received.clone(),
        cut,
        truth: match &args.truth {
            Some(path) => Some(TruthLog::create(path)?),
            None => None,
        },
        over,
        clock,
    };
    let result = match args.renderer {
        Renderer::Synthetic => {
            let frames = synthetic_frames(&args, &board.level, server);
            board.run(frames).map_err(anyhow::Error::from)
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

/// Set on Ctrl-C.
fn over_on_ctrl_c() -> Arc<AtomicBool> {
    let over = Arc::new(AtomicBool::new(false));
    let flag = over.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
        eprintln!("board-sim: Ctrl-C will not clean up ({e})");
    }
    over
}

/// The synthetic camera's frames, published on `server`.
fn synthetic_frames(
    args: &BoardSimArgs,
    level: &labyrinth::level::Level,
    server: Arc<MjpegServer>,
) -> Frames {
    // The board's camera: its exposure, and its latency (sensor readout and USB, in
    // steps) on top of the real one of encoding, HTTP and decoding.
    let sensing = args.board.sensing(args.seed);
    let camera = SyntheticCamera::new(
        level,
        SyntheticConfig {
            seed: args.seed,
            ..SyntheticConfig::default()
        },
    );
    let latency_steps = sensing.camera_latency_steps(args.camera_latency, STEP_S);
    Frames::Synthetic {
        camera: Box::new(camera),
        exposure_s: sensing.exposure_s,
        latency_steps,
        in_flight: VecDeque::new(),
        send: Box::new(move |jpeg, at| server.publish_exposed_at(jpeg, at)),
    }
}

#[cfg(feature = "render")]
fn with_bevy_camera(board: BoardEmulator, server: Arc<MjpegServer>) -> anyhow::Result<()> {
    let publish = Box::new(move |jpeg, at| server.publish_exposed_at(jpeg, at));
    labyrinth::game::webcam_render::stream_emulator(board, publish)
        .context("the 3D renderer (under Xvfb without a display: xvfb-run -a …)")
}

#[cfg(not(feature = "render"))]
fn with_bevy_camera(_: BoardEmulator, _: Arc<MjpegServer>) -> anyhow::Result<()> {
    anyhow::bail!("built without the `render` feature: only the synthetic renderer works")
}
