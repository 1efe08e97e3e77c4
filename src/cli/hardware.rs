//! `labyrinth hardware`: the whole loop on a real board (webcam in, servos out), in the window or
//! headless, a line per run on stdout.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use bevy::prelude::*;
use clap::Args;
use labyrinth::LoopTick;
use labyrinth::estimation::EstimatorModel;
use labyrinth::hardware::{
    CameraInput, HardwareConfig, HardwareSetup, HardwareStatus, Hold, ServoOutput, safety,
};
use labyrinth::level::find_level;
use labyrinth::record::{RecordPlugin, Recorder};
use labyrinth::runs::{Outcome, RunLog};

use super::devices::{CameraArgs, ServoArgs};
use super::recording;
use super::train::Controller;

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
    let learner = args.learner.learner(args.controller.mapping(), &level)?;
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
        Some(path) => {
            let controller = format!("{:?}", args.controller).to_lowercase();
            Some(recording::start(
                path,
                &level,
                "hardware",
                "camera",
                &controller,
                args.force,
            )?)
        }
        None => None,
    };
    let lqr = match args.controller.lqr() {
        Some(weights) => Some(
            labyrinth::control::lqr::design_pair(
                &model.outer,
                &model.inner,
                labyrinth::LoopConfig::default().period_s(),
                &weights,
            )
            .map_err(|e| anyhow::anyhow!("designing the LQR on the estimator's model: {e}"))?,
        ),
        None => None,
    };
    let setup = HardwareSetup {
        config,
        lqr,
        model,
        planner: Default::default(),
        gains: Default::default(),
        rules: Default::default(),
        learner,
        capture,
        servos,
    };
    let mut app = build_app(args.headless, &level, setup, size, screenshot)?;
    if let Some(writer) = writer {
        app.add_plugins(RecordPlugin::new(writer));
    }
    app.insert_resource(Stop {
        seconds: args.seconds,
        exit_when_frames_end: args.headless,
        panic_after_ticks: args.panic_after_ticks,
    })
    .insert_resource(Finish {
        save_model: args.learner.save_model.clone(),
        outcome: Default::default(),
    })
    .init_resource::<Reported>()
    .add_systems(Update, (report, stop_when_done))
    .add_systems(Last, finish_on_exit);
    let outcome = app.world().resource::<Finish>().outcome.clone();
    println!("run,direction,rmsoe_mm,finished,duration_s,learner_share");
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
        labyrinth::hardware::headless_hardware_app(level, setup)
    } else {
        use labyrinth::signals::PlayMode;
        let mode = setup
            .learner
            .as_ref()
            .map_or(PlayMode::Pid, |l| PlayMode::Learner(l.mapping));
        labyrinth::game::hardware_view::app(level, setup, mode, size, screenshot)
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
    Ok(labyrinth::hardware::headless_hardware_app(level, setup))
}

/// What to do when the app exits, and how it went.
#[derive(Resource)]
struct Finish {
    save_model: Option<PathBuf>,
    outcome: std::sync::Arc<std::sync::Mutex<Option<Result<(), String>>>>,
}

/// In the update that asks to exit: the end of the session, while the app still has its world
/// (the window's runner never hands it back).
fn finish_on_exit(world: &mut World) {
    if world.resource::<Messages<AppExit>>().is_empty() {
        return;
    }
    let Some(plan) = world.remove_resource::<Finish>() else {
        return;
    };
    let result = finish(world, plan.save_model.as_deref()).map_err(|e| format!("{e:#}"));
    if let Ok(mut o) = plan.outcome.lock() {
        *o = Some(result);
    }
}

/// Levels the board, stops the threads, closes the recording, saves the learner, and ends the
/// runs' lines with how many finished.
fn finish(world: &mut World, save_model: Option<&std::path::Path>) -> anyhow::Result<()> {
    let runs = &world.resource::<RunLog>().runs;
    let finished = runs
        .iter()
        .filter(|r| r.score.outcome == Outcome::Finished)
        .count();
    println!("finished {finished} of {} runs", runs.len());
    if let Some(mut out) = world.remove_resource::<ServoOutput>()
        && let Some(mut link) = out.0.take()
    {
        link.shutdown();
        let s = link.status();
        eprintln!(
            "servos: neutral on exit; {} commands sent, {} write errors, {} reconnects",
            s.sent,
            s.write_errors,
            s.opens.saturating_sub(1)
        );
    }
    if let Some(camera) = world.remove_resource::<CameraInput>() {
        let s = camera.0.status();
        let ages = world.resource::<HardwareStatus>().frame_ages;
        let age = ages.mean_s().map_or(String::new(), |mean| {
            format!(
                "; frames {:.0} ms old on average when used (at most {:.0}; {} of {} timestamped \
                 by the camera)",
                mean * 1e3,
                ages.max_s * 1e3,
                ages.timestamped,
                ages.frames
            )
        });
        eprintln!(
            "camera: {} frames, {} decode errors, {} reopens{age}",
            s.frames,
            s.decode_errors,
            s.opens.saturating_sub(1)
        );
    }
    if let Some(recorder) = world.remove_resource::<Recorder>() {
        let path = recorder.writer.path().to_path_buf();
        let rows = recorder.writer.finish()?;
        eprintln!("recorded {rows} ticks to {}", path.display());
    }
    if let Some(path) = save_model
        && let Some(learner) = &world.resource::<labyrinth::learning::Learning>().learner
    {
        learner.save(path)?;
        eprintln!("saved the learner to {}", path.display());
    }
    Ok(())
}

#[derive(Resource)]
struct Stop {
    seconds: Option<f64>,
    /// Headless: nothing more will happen once a folder of frames has played.
    exit_when_frames_end: bool,
    panic_after_ticks: Option<u64>,
}

#[derive(Resource, Default)]
struct Reported {
    runs: usize,
    hold: Option<Hold>,
    servo_errors: u32,
}

/// A line per ended run, and one whenever the board starts or stops being held level.
fn report(log: Res<RunLog>, status: Res<HardwareStatus>, mut reported: ResMut<Reported>) {
    for r in &log.runs[reported.runs.min(log.runs.len())..] {
        println!(
            "{},{:?},{:.3},{},{:.2},{:.3}",
            reported.runs + 1,
            r.direction,
            r.score.rmsoe_mm,
            r.score.outcome == Outcome::Finished,
            r.score.duration_s,
            r.learner_share
        );
        reported.runs += 1;
    }
    if reported.hold != status.hold {
        match status.hold {
            Some(why) => eprintln!("holding the board level: {why}"),
            None => eprintln!("playing"),
        }
        reported.hold = status.hold;
    }
    if let Some(s) = &status.servos
        && s.write_errors > reported.servo_errors
    {
        reported.servo_errors = s.write_errors;
        eprintln!(
            "servo controller: {}; reconnecting",
            s.last_error.as_deref().unwrap_or("error")
        );
    }
}

fn stop_when_done(
    stop: Res<Stop>,
    tick: Res<LoopTick>,
    config: Res<labyrinth::LoopConfig>,
    status: Res<HardwareStatus>,
    mut exit: MessageWriter<AppExit>,
) {
    if stop.panic_after_ticks.is_some_and(|n| tick.0 >= n) {
        panic!("--panic-after-ticks {} reached", tick.0);
    }
    let timed_out = stop
        .seconds
        .is_some_and(|s| tick.0 as f64 * config.period_s() >= s);
    let ended = status.camera.ended && stop.exit_when_frames_end;
    if timed_out || ended {
        if ended {
            eprintln!("the camera's frames have ended");
        }
        exit.write(AppExit::Success);
    }
}
