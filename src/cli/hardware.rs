//! `labyrinth hardware`: the whole loop on a real board (webcam in, servos out), in the window or
//! headless, a line per run on stdout.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use bevy::prelude::*;
use clap::Args;
use labyrinth::estimation::EstimatorModel;
use labyrinth::hardware::{HardwareConfig, HardwareSetup, Say, SessionEnd, add_session, safety};
use labyrinth::level::find_level;
use labyrinth::record::RecordPlugin;
use labyrinth::runs::RUN_COLUMNS;

use super::devices::{CameraArgs, ServoArgs};
use super::recording;
use super::train::Controller;
use labyrinth::app::PlayConfig;
use labyrinth::control::Signs;

#[derive(Args, Debug)]
pub struct HardwareArgs {
    #[command(flatten)]
    camera: CameraArgs,
    #[command(flatten)]
    servo: ServoArgs,
    /// The level on the board (its markers, walls and path).
    #[arg(long, default_value = "brio-easy")]
    level: String,
    #[arg(long, value_enum, default_value_t = Controller::Pid)]
    controller: Controller,
    /// Calibration file (default: the one `labyrinth calibrate` saves in your config folder).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Estimator model written by `labyrinth sysid` (default: a nominal hobby servo).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    #[command(flatten)]
    learner: recording::LearnerArgs,
    /// Record every tick of the session.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Replace an existing recording.
    #[arg(long)]
    force: bool,
    /// No window: log to the terminal only.
    #[arg(long)]
    headless: bool,
    /// Stop after this many seconds (default: until Ctrl-C or the window is closed).
    #[arg(long)]
    seconds: Option<f64>,
    #[command(flatten)]
    window: super::play::WindowArgs,
    /// Fault injection for testing the safety path: panic after this many loop ticks.
    #[arg(long, hide = true)]
    panic_after_ticks: Option<u64>,
}

/// Loads the calibration, saying where from (or that the defaults are in use).
pub fn load_config(path: Option<PathBuf>) -> anyhow::Result<(HardwareConfig, Option<PathBuf>)> {
    let Some(path) = path.or_else(HardwareConfig::default_path) else {
        eprintln!("no config folder: using the default calibration");
        return Ok((HardwareConfig::default(), None));
    };
    let (mut config, found) = HardwareConfig::load(&path)?;
    // The camera's calibration from `calibrate camera`, beside the servo calibration.
    let camera = path.with_file_name("camera.ron");
    if camera.exists() {
        let c = labyrinth::vision::calibration::Calibration::load(&camera)?;
        config.vision.intrinsics = Some(c.intrinsics);
        eprintln!("camera calibration: {}", camera.display());
    } else if config.vision.intrinsics.is_none() {
        eprintln!(
            "no camera calibration at {}: the focal length is estimated from the markers; \
             `labyrinth calibrate camera` makes one",
            camera.display()
        );
    }
    if found {
        eprintln!("calibration: {}", path.display());
    } else {
        eprintln!(
            "no calibration at {}: using the defaults (Maestro channel 0 = outer axis, \
             1 = inner, neutral 1500 µs); `labyrinth calibrate` makes one",
            path.display()
        );
    }
    Ok((config, Some(path)))
}

pub fn run(args: HardwareArgs) -> anyhow::Result<ExitCode> {
    let level = find_level(&args.level)?;
    let (size, screenshot) = args.window.parse()?;
    if let Some(s) = args.seconds
        && !(s.is_finite() && s > 0.0)
    {
        anyhow::bail!("--seconds must be positive");
    }
    #[cfg(feature = "render")]
    if !args.headless {
        super::require_display("the hardware window", Some("--headless"))?;
    }
    let (config, _) = load_config(args.config.clone())?;
    let protocol = labyrinth::eval::protocol::LoadedProtocol::built_in().protocol;
    let learner = args.learner.learner(
        args.controller.mapping(),
        &level,
        protocol.learner,
        Signs::Paper,
    )?;
    let policy = args.controller.policy(Signs::Paper, learner)?;
    let model = match &args.model {
        Some(path) => EstimatorModel::load(path)?,
        None => {
            eprintln!(
                "no estimator model (--model): assuming a nominal hobby servo \
                 (10 ms to the next pulse, 0.5° of play); `labyrinth sysid` identifies the board"
            );
            EstimatorModel::nominal_hobby_servo()
        }
    };
    // Refused before the devices open; created only after they did, so a start that fails on
    // the camera leaves no empty recording behind.
    if let Some(path) = &args.record
        && path.exists()
        && !args.force
    {
        anyhow::bail!("{} exists; pass --force to replace it", path.display());
    }
    safety::install_panic_hook();
    safety::install_ctrl_c_handler().map_err(anyhow::Error::msg)?;
    let retry = Duration::from_secs_f64(config.retry_s);
    // Servos first: the board is level before anything else happens.
    let servos = args.servo.open(config.calibration, retry)?;
    if servos.is_some() {
        eprintln!("servos on {}: neutral", args.servo.servo);
    } else {
        eprintln!("dry run: no servos; the commands are computed, not sent");
    }
    // Dropping `servos` on an error here levels the board again and stops its thread.
    let capture = args.camera.open(retry)?;
    let writer = match &args.record {
        Some(path) => Some(recording::start(
            path,
            &level,
            "hardware",
            "camera",
            args.controller.name(),
            args.force,
        )?),
        None => None,
    };
    let setup = HardwareSetup {
        config,
        model,
        play: PlayConfig {
            planner: protocol.planner,
            gains: protocol.pid,
            traditional: protocol.traditional(args.controller),
            policy,
            exploration: protocol.exploration,
            hole: protocol.hole_handover,
            ..PlayConfig::default()
        },
        capture,
        servos,
    };
    let mut app = build_app(args.headless, &level, setup, size, screenshot)?;
    if let Some(writer) = writer {
        app.add_plugins(RecordPlugin::new(writer));
    }
    let end = SessionEnd {
        seconds: args.seconds,
        exit_when_frames_end: args.headless,
        panic_after_ticks: args.panic_after_ticks,
        save_model: args.learner.save_model.clone(),
    };
    let say = Say {
        out: |line| println!("{line}"),
        err: |line| eprintln!("{line}"),
    };
    let outcome = add_session(&mut app, end, say);
    println!("{RUN_COLUMNS}");
    // The runner owns the app from here and drops it at the end (which levels the board too).
    let exit = app.run();
    if let Some(Err(e)) = outcome.lock().ok().and_then(|mut o| o.take()) {
        anyhow::bail!(e);
    }
    Ok(match exit {
        AppExit::Success => ExitCode::SUCCESS,
        AppExit::Error(code) => ExitCode::from(code.get()),
    })
}

#[cfg(feature = "render")]
fn build_app(
    headless: bool,
    level: &labyrinth::level::Level,
    setup: HardwareSetup,
    size: (u32, u32),
    screenshot: Option<(PathBuf, u32)>,
) -> anyhow::Result<App> {
    Ok(if headless {
        labyrinth::hardware::headless_hardware_app(level, setup)?
    } else {
        use labyrinth::signals::PlayMode;
        let mode = setup
            .play
            .policy
            .learner()
            .map_or(PlayMode::Pid, |l| PlayMode::Learner(l.mapping));
        labyrinth::game::hardware_view::app(level, setup, mode, size, screenshot)?
    })
}

#[cfg(not(feature = "render"))]
fn build_app(
    headless: bool,
    level: &labyrinth::level::Level,
    setup: HardwareSetup,
    _size: (u32, u32),
    _screenshot: Option<(PathBuf, u32)>,
) -> anyhow::Result<App> {
    if !headless {
        anyhow::bail!("built without the `render` feature: add --headless");
    }
    Ok(labyrinth::hardware::headless_hardware_app(level, setup)?)
}
