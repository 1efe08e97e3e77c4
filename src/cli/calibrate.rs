//! `labyrinth calibrate`: the calibration window, or `--check`: the markers and the ball in the
//! camera's first frames, printed (and the rectified plate saved), without a window.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use labyrinth::level::find_level;
use labyrinth::vision::{MarkerState, Vision};

use super::devices::{CameraArgs, ServoArgs};
use super::hardware::load_config;

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    #[command(subcommand)]
    action: Option<CalibrateAction>,
    // Optional only so that `calibrate camera` needs neither; without the subcommand clap
    // requires their flags.
    #[command(flatten)]
    camera: Option<CameraArgs>,
    #[command(flatten)]
    servo: Option<ServoArgs>,
    /// The level on the board (where its markers are).
    #[arg(long, default_value = "brio-easy")]
    level: String,
    /// Calibration file to edit (default: hardware.ron in your config folder).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// No window: look at the camera's frames for a second, print what the vision finds, exit.
    #[arg(long)]
    check: bool,
    /// With --check: save the rectified plate here (PNG).
    #[arg(long, value_name = "FILE.png")]
    plate: Option<PathBuf>,
    #[command(flatten)]
    window: super::play::WindowArgs,
}

#[derive(Subcommand, Debug)]
pub enum CalibrateAction {
    /// The camera's intrinsics and lens distortion from pictures of a printed checkerboard
    /// (PNG files in a folder, the board held at different angles, filling the corners too).
    Camera {
        #[arg(long, value_name = "DIR")]
        frames: PathBuf,
        /// Side of one printed square, millimetres.
        #[arg(long, default_value_t = 20.0)]
        square_mm: f64,
        /// Where to write the calibration (default: camera.ron beside hardware.ron in your
        /// config folder, where `labyrinth hardware` finds it).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// The marker colours of your board from one photo of it (PNG or JPEG, taken from the
    /// player's side as the camera sees it): finds four vivid spots of distinct colour, assigns
    /// them to the level's markers by where they lie, checks that they find all four, and saves
    /// their hues in the config (`vision.markers`).
    Markers {
        #[arg(long, value_name = "FILE")]
        image: PathBuf,
        /// The level on the board (where its markers are).
        #[arg(long, default_value = "brio-easy")]
        level: String,
        /// Config to write the colours into (default: hardware.ron in your config folder).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Print what was found without saving it.
        #[arg(long)]
        dry_run: bool,
    },
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if let Some(CalibrateAction::Camera {
        frames,
        square_mm,
        out,
    }) = &args.action
    {
        return camera(frames, *square_mm, out.clone());
    }
    if let Some(CalibrateAction::Markers {
        image,
        level,
        config,
        dry_run,
    }) = &args.action
    {
        return super::calibrate_markers::markers(image, level, config.clone(), *dry_run);
    }
    let (Some(camera_args), Some(servo_args)) = (&args.camera, &args.servo) else {
        anyhow::bail!("calibrate needs --camera and --servo (or the subcommand `camera`)");
    };
    let level = find_level(&args.level)?;
    let (size, screenshot) = args.window.parse()?;
    let (config, path) = load_config(args.config.clone())?;
    let retry = Duration::from_secs_f64(config.retry_s);
    if args.check {
        let capture = camera_args.open(retry)?;
        return check(&level, &config, capture, args.plate.as_deref());
    }
    #[cfg(feature = "render")]
    super::require_display("the calibration window", Some("--check"))?;
    labyrinth::hardware::safety::install_panic_hook();
    let servos = servo_args.open(config.calibration, retry)?;
    let capture = camera_args.open(retry)?;
    window(screenshot, level, config, path, capture, servos, size)
}

#[cfg(feature = "render")]
fn window(
    screenshot: Option<(PathBuf, u32)>,
    level: labyrinth::level::Level,
    config: labyrinth::hardware::HardwareConfig,
    config_path: Option<PathBuf>,
    capture: labyrinth::camera::Capture,
    servos: Option<labyrinth::hardware::ServoLink>,
    size: (u32, u32),
) -> anyhow::Result<ExitCode> {
    use labyrinth::game::calibrate::{CalibrateSetup, app};
    let setup = CalibrateSetup {
        level,
        config,
        config_path,
        capture,
        servos,
    };
    let mut app = app(setup, size, screenshot);
    app.run();
    // Dropping the servo thread levels the board.
    drop(app);
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "render"))]
fn window(
    _: Option<(PathBuf, u32)>,
    _: labyrinth::level::Level,
    _: labyrinth::hardware::HardwareConfig,
    _: Option<PathBuf>,
    _: labyrinth::camera::Capture,
    _: Option<labyrinth::hardware::ServoLink>,
    _: (u32, u32),
) -> anyhow::Result<ExitCode> {
    anyhow::bail!("built without the `render` feature: only `calibrate --check` works")
}

fn check(
    level: &labyrinth::level::Level,
    config: &labyrinth::hardware::HardwareConfig,
    capture: labyrinth::camera::Capture,
    plate: Option<&std::path::Path>,
) -> anyhow::Result<ExitCode> {
    let mut vision = Vision::new(config.vision, level.surface, &level.markers);
    let start = Instant::now();
    let mut frames = 0;
    let mut last = None;
    while start.elapsed() < Duration::from_secs(1) || frames == 0 {
        if start.elapsed() > Duration::from_secs(5) {
            anyhow::bail!("no camera frame in 5 s");
        }
        match capture.take_new() {
            Some(c) => {
                frames += 1;
                last = Some((vision.process(&c.frame), c.frame.width, c.frame.height));
            }
            None if capture.status().ended => break,
            None => std::thread::sleep(Duration::from_millis(5)),
        }
    }
    let Some((d, w, h)) = last else {
        anyhow::bail!("the camera gave no frame");
    };
    println!("{frames} frames of {w}x{h}");
    let names = ["red", "green", "blue", "yellow"];
    for (i, name) in names.iter().enumerate() {
        let at = vision.marker_pixels()[i].map_or(String::new(), |p| {
            format!(" at ({:.1}, {:.1}) px", p[0], p[1])
        });
        println!("marker {name}: {:?}{at}", d.markers[i]);
    }
    match d.position {
        Some(p) => println!("ball: ({:.4}, {:.4}) m", p[0], p[1]),
        None => println!("ball: not seen"),
    }
    if let Some(path) = plate {
        let (rw, rh) = vision.rect_size();
        let flipped: Vec<u8> = vision
            .rectified()
            .chunks_exact(rw)
            .rev()
            .flatten()
            .copied()
            .collect();
        image::save_buffer(path, &flipped, rw as u32, rh as u32, image::ColorType::L8)?;
        println!("rectified plate: {}", path.display());
    }
    let all_seen = d.markers.iter().all(|m| *m == MarkerState::Seen);
    if !all_seen {
        println!("not all four markers seen: see README, Real board, Markers");
    }
    Ok(if all_seen {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// `calibrate camera`: finds the checkerboard in every PNG of `dir` and calibrates.
fn camera(dir: &std::path::Path, square_mm: f64, out: Option<PathBuf>) -> anyhow::Result<ExitCode> {
    use labyrinth::camera::{FrameSource, ImageFolder};
    use labyrinth::vision::calibration::calibrate;
    use labyrinth::vision::corners::checkerboard_view;
    if !(square_mm.is_finite() && square_mm > 0.0) {
        anyhow::bail!("--square-mm must be a positive number of millimetres");
    }
    let Some(out) = out.or_else(labyrinth::hardware::HardwareConfig::camera_path) else {
        anyhow::bail!("no config folder: say where to write the calibration with --out FILE");
    };
    let mut source = ImageFolder::open(dir, 1.0)?;
    if source.is_empty() {
        anyhow::bail!("{}: no PNG images", dir.display());
    }
    let (mut views, mut size, mut seen) = (Vec::new(), None, 0);
    while let Some(frame) = source.next_frame() {
        seen += 1;
        if size.is_some_and(|s| s != (frame.width, frame.height)) {
            anyhow::bail!(
                "{}: the images are not all of one size (image {seen} is {}x{})",
                dir.display(),
                frame.width,
                frame.height
            );
        }
        size = Some((frame.width, frame.height));
        match checkerboard_view(&frame, square_mm / 1000.0) {
            Some(v) => {
                println!("image {seen}: {} corners", v.board.len());
                views.push(v);
            }
            None => println!("image {seen}: no checkerboard found"),
        }
    }
    let size = size.expect("at least one image");
    let c = calibrate(&views, size).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    let k = c.intrinsics;
    println!(
        "fx {:.2} px, fy {:.2} px, centre ({:.1}, {:.1}) px, k1 {:.4}, k2 {:.4}",
        k.fx, k.fy, k.cx, k.cy, k.k1, k.k2
    );
    println!(
        "reprojection error {:.3} px RMS over {} corners in {} views",
        c.rms_px, c.corners, c.views
    );
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    c.save(&out)?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
