//! `labyrinth vision render` (synthetic camera frames of a sim run) and `labyrinth vision run`
//! (the pipeline over a folder of frames).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use labyrinth::camera::scene::RenderedScene;
use labyrinth::camera::{FrameSource, ImageFolder};
use labyrinth::level::find_level;
use labyrinth::table::read_table;
use labyrinth::vision::calibration::Calibration;
use labyrinth::vision::score::DetectionScore;
use labyrinth::vision::{MarkerState, Vision, VisionConfig};

#[derive(Args, Debug)]
pub struct VisionArgs {
    #[command(subcommand)]
    pub action: VisionAction,
}

#[derive(Subcommand, Debug)]
pub enum VisionAction {
    /// Render synthetic camera frames of a sim run with random tilt: DIR/frame_NNNNN.png,
    /// DIR/truth.csv and DIR/camera.ron (the renderer's camera, for checking a calibration).
    Render {
        #[arg(long, default_value = "brio-medium")]
        level: String,
        /// Frames to render (default 1000; 40 views with --checkerboard).
        #[arg(long)]
        frames: Option<usize>,
        /// Render views of a printed checkerboard (9 × 7 squares of 20 mm) instead, for
        /// `labyrinth calibrate camera`: DIR/checker_NNN.png.
        #[arg(long)]
        checkerboard: bool,
        /// Which renderer draws the frames: the synthetic camera (fast, a webcam's lens and
        /// exposure), or the game's 3D scene (its lights, shadows and highlights; a window's
        /// screenshots, so run it under Xvfb without a display; a pinhole camera).
        #[arg(long, value_enum, default_value_t = Renderer::Synthetic)]
        renderer: Renderer,
        /// The webcam the synthetic camera forms its image as (rolling shutter, flicker, drift,
        /// light-dependent noise, MJPEG; its frame rate and exposure): default the board's
        /// (`vga30` on the realistic board; the ideal board's camera has none of it).
        #[arg(long, value_enum)]
        camera: Option<labyrinth::camera::WebcamPreset>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        board: super::board::BoardArgs,
        #[arg(long)]
        out: PathBuf,
    },
    /// Find the four markers in one photo of a board: where each is, and the homography they
    /// give (check a photo of your own board, its marker colours, before wiring anything).
    Locate {
        /// The photo (PNG or JPEG).
        #[arg(long, value_name = "FILE")]
        image: PathBuf,
        /// The level on the board (its markers' places).
        #[arg(long, default_value = "brio-easy")]
        level: String,
        /// The real board's configuration, whose `vision` holds the marker colours (default:
        /// the one `labyrinth calibrate` saves; the camera's calibration beside it is used too).
        #[cfg(feature = "servo")]
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Run the pipeline over the frames of DIR; prints a CSV of detections, then a summary.
    Run {
        #[arg(long, value_name = "DIR")]
        frames: PathBuf,
        /// Ground truth to score against (as `vision render` writes it).
        #[arg(long, value_name = "truth.csv")]
        truth: Option<PathBuf>,
        /// Level (marker positions); default: the one named in DIR/camera.ron.
        #[arg(long)]
        level: Option<String>,
        /// The camera's calibration (`labyrinth calibrate camera`); without it the focal
        /// length is estimated from the markers and the lens taken as undistorted.
        #[arg(long, value_name = "FILE")]
        camera: Option<PathBuf>,
    },
    /// Measure the pipeline's error on a webcam's rendered frames (wandering runs on realistic
    /// boards, each seed's camera calibrated from checkerboards) and write the error model the
    /// realistic board's simulated sensor loads.
    ErrorModel {
        #[arg(long, value_enum, default_value_t = labyrinth::camera::WebcamPreset::Vga30)]
        camera: labyrinth::camera::WebcamPreset,
        /// Levels to wander on, comma-separated.
        #[arg(long, default_value = "flat-sine,brio-medium")]
        levels: String,
        /// Boards (and cameras) to measure on: `101-104`, `1,2,3`.
        #[arg(long, default_value = "101-104")]
        seeds: String,
        /// Frames per level and seed.
        #[arg(long, default_value_t = 1500)]
        frames: usize,
        /// Where to write the model (the committed one is assets/camera/CAMERA-error.ron).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Renderer {
    Synthetic,
    Bevy,
}

mod locate;
mod render;

use locate::locate_markers;
use render::{render, render_bevy, render_checkerboard};

pub fn run(args: VisionArgs) -> anyhow::Result<ExitCode> {
    match args.action {
        VisionAction::ErrorModel {
            camera,
            levels,
            seeds,
            frames,
            out,
        } => error_model(camera, &levels, &seeds, frames, &out),
        VisionAction::Render {
            level,
            frames,
            checkerboard: true,
            seed,
            out,
            ..
        } => render_checkerboard(&level, frames.unwrap_or(40), seed, &out),
        VisionAction::Render {
            level,
            frames,
            seed,
            board,
            out,
            renderer: Renderer::Bevy,
            ..
        } => render_bevy(&level, frames.unwrap_or(1000), seed, &board, &out),
        VisionAction::Render {
            level,
            frames,
            seed,
            board,
            out,
            camera,
            ..
        } => {
            let webcam = camera.or(board.board.webcam());
            render(&level, (frames.unwrap_or(1000), seed), &board, webcam, &out)
        }
        VisionAction::Locate {
            image,
            level,
            #[cfg(feature = "servo")]
            config,
        } => {
            #[cfg(feature = "servo")]
            let vision = super::hardware::load_config(config)?.0.vision;
            #[cfg(not(feature = "servo"))]
            let vision = VisionConfig::default();
            locate_markers(&image, &level, vision)
        }
        VisionAction::Run {
            frames,
            truth,
            level,
            camera,
        } => run_pipeline(
            &frames,
            truth.as_deref(),
            level.as_deref(),
            camera.as_deref(),
        ),
    }
}

fn run_pipeline(
    dir: &Path,
    truth: Option<&Path>,
    level: Option<&str>,
    camera: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let scene = RenderedScene::read(dir).ok();
    let level_name = level
        .map(str::to_string)
        .or_else(|| scene.as_ref().map(|s| s.level.clone()));
    let Some(level_name) = level_name else {
        bail!(
            "name the level with --level (no {}/camera.ron)",
            dir.display()
        )
    };
    let level = find_level(&level_name)?;
    let mut config = VisionConfig::default();
    match camera {
        Some(path) => {
            let c = Calibration::load(path)?;
            config.intrinsics = Some(c.intrinsics);
            eprintln!(
                "camera: {} (fx {:.1} px, k1 {:.3})",
                path.display(),
                c.intrinsics.fx,
                c.intrinsics.k1
            );
        }
        None => eprintln!(
            "camera: no calibration (--camera FILE); the focal length is estimated from the markers, the lens taken as undistorted"
        ),
    }
    let truth = match truth {
        Some(path) => Some(read_table(path)?),
        None => None,
    };
    let mut source = ImageFolder::open(dir, scene.as_ref().map_or(50.0, |s| s.fps))
        .with_context(|| format!("reading {}", dir.display()))?;
    if source.is_empty() {
        bail!("{}: no PNG frames", dir.display());
    }
    let mut vision = Vision::new(config, level.surface, &level.markers);
    println!("frame,x_m,y_m,confidence,markers_seen,homography_age");
    let (mut seconds, mut k) = (0.0, 0usize);
    let mut score = DetectionScore::default();
    while let Some(frame) = source.next_frame() {
        let start = Instant::now();
        let d = vision.process(&frame);
        seconds += start.elapsed().as_secs_f64();
        let seen = d
            .markers
            .iter()
            .filter(|m| **m == MarkerState::Seen)
            .count();
        match d.position {
            Some(p) => println!(
                "{k},{},{},{:.3},{seen},{}",
                p[0], p[1], d.confidence, d.homography_age
            ),
            None => println!("{k},,,0,{seen},{}", d.homography_age),
        }
        if let Some(t) = truth.as_ref().and_then(|t| t.rows.get(k)) {
            score.add(k, t, d.position);
        }
        k += 1;
    }
    println!("# frames: {k}");
    if truth.is_some() {
        for line in score.lines() {
            println!("{line}");
        }
    }
    if let Some(f) = vision.estimated_focal_length() {
        println!("# focal length estimated from the markers: {f:.1} px");
    }
    println!("# pipeline: {:.3} ms per frame", 1e3 * seconds / k as f64);
    Ok(ExitCode::SUCCESS)
}

/// `vision error-model`: measure, print and write the model.
fn error_model(
    camera: labyrinth::camera::WebcamPreset,
    levels: &str,
    seeds: &str,
    frames: usize,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    let levels = levels
        .split(',')
        .map(|l| find_level(l.trim()))
        .collect::<Result<Vec<_>, _>>()?;
    let seed_list = labyrinth::eval::parse_seeds(seeds).map_err(anyhow::Error::msg)?;
    let command = format!(
        "labyrinth vision error-model --camera {} --levels {} --seeds {seeds} --frames {frames}",
        camera.name(),
        levels
            .iter()
            .map(|l| l.name.as_str())
            .collect::<Vec<_>>()
            .join(",")
    );
    let model =
        labyrinth::sim::error_model::measure(&levels, camera, &seed_list, frames, &command)?;
    let mm = |m: f64| m * 1e3;
    println!("{command}");
    println!(
        "{} frames showing the ball: bias ({:+.3}, {:+.3}) mm, white {:.3} mm, slow {:.3} mm over {:.2} s, \
         missed {:.2} %, false {:.2} % of frames, beside walls {:+.3} mm away and {:.3} mm more",
        model.frames,
        mm(model.bias_m[0]),
        mm(model.bias_m[1]),
        mm(model.white_sigma_m),
        mm(model.correlated_sigma_m),
        model.correlation_s,
        100.0 * model.miss_rate,
        100.0 * model.false_rate,
        mm(model.near_wall_bias_m),
        mm(model.near_wall_sigma_m)
    );
    labyrinth::ron_file::write_atomic(out, model.to_ron().as_bytes())
        .with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
