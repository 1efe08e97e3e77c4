//! `labyrinth vision render` (synthetic camera frames of a sim run) and `labyrinth vision run`
//! (the pipeline over a folder of frames).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use labyrinth::camera::checkerboard::{Checkerboard, render_views};
use labyrinth::camera::{FrameSource, ImageFolder, SyntheticCamera, SyntheticConfig};
use labyrinth::level::find_level;
use labyrinth::sim::BoardSim;
use labyrinth::sim::wander::{FrameTruth, Wander};
use labyrinth::table::read_table;
use labyrinth::vision::calibration::Calibration;
use labyrinth::vision::{MarkerState, Vision, VisionConfig};
use serde::{Deserialize, Serialize};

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
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        board: super::board::BoardArgs,
        #[arg(long)]
        out: PathBuf,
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
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Renderer {
    Synthetic,
    Bevy,
}

/// What `render` used, so that `run` can read the frames back.
#[derive(Serialize, Deserialize)]
struct Scene {
    level: String,
    camera: SyntheticConfig,
    fps: f64,
}

pub fn run(args: VisionArgs) -> anyhow::Result<ExitCode> {
    match args.action {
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
            ..
        } => render(&level, frames.unwrap_or(1000), seed, &board, &out),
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

fn render(
    level_name: &str,
    frames: usize,
    seed: u64,
    board: &super::board::BoardArgs,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    let level = find_level(level_name)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let config = SyntheticConfig {
        seed,
        ..SyntheticConfig::default()
    };
    let mut camera = SyntheticCamera::new(&level, config);
    let sim = BoardSim::new(&level, board.sim(seed, &level))?;
    let fps = 50.0;
    let mut run = Wander::new(sim, seed, fps, board.sensing(seed).exposure_s);
    let mut truth = format!("{}\n", FrameTruth::CSV_HEADER);
    for k in 0..frames {
        let (view, row) = run.next_frame();
        camera
            .render(&view)
            .save_png(&out.join(format!("frame_{k:05}.png")))?;
        writeln!(truth, "{}", row.csv_row())?;
    }
    std::fs::write(out.join("truth.csv"), truth)?;
    write_scene(out, &level.name, &config, fps)?;
    println!(
        "wrote {frames} frames, truth.csv and camera.ron to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "render")]
fn render_bevy(
    level_name: &str,
    frames: usize,
    seed: u64,
    board: &super::board::BoardArgs,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    use labyrinth::camera::{CameraPose, Intrinsics};
    use labyrinth::game::webcam_render::{WebcamRenderOptions, run};
    let level = find_level(level_name)?;
    super::require_display("--renderer bevy", Some("--renderer synthetic"))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let sim = BoardSim::new(&level, board.sim(seed, &level))?;
    let fps = 50.0;
    // The 3D scene is drawn at an instant: no exposure blur, so none in the truth either.
    let wander = Wander::new(sim, seed, fps, 0.0);
    let camera = SyntheticConfig {
        intrinsics: Intrinsics::default(),
        pose: CameraPose::default(),
        noise: 0.0,
        shake: 0.0,
        vignette: 0.0,
        seed,
    };
    run(WebcamRenderOptions {
        level: level.clone(),
        run: wander,
        frames,
        out: out.to_path_buf(),
        intrinsics: camera.intrinsics,
        pose: camera.pose,
    })?;
    write_scene(out, &level.name, &camera, fps)?;
    println!(
        "wrote {frames} frames of the 3D scene, truth.csv and camera.ron to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "render"))]
fn render_bevy(
    _: &str,
    _: usize,
    _: u64,
    _: &super::board::BoardArgs,
    _: &Path,
) -> anyhow::Result<ExitCode> {
    anyhow::bail!("built without the `render` feature: only the synthetic renderer works")
}

fn render_checkerboard(
    level: &str,
    frames: usize,
    seed: u64,
    out: &Path,
) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let config = SyntheticConfig {
        seed,
        ..SyntheticConfig::default()
    };
    let views = render_views(&config, &Checkerboard::default(), frames);
    for (k, frame) in views.iter().enumerate() {
        frame.save_png(&out.join(format!("checker_{k:03}.png")))?;
    }
    write_scene(out, level, &config, 50.0)?;
    println!(
        "wrote {} checkerboard views (9 x 7 squares of 20 mm) and camera.ron to {}",
        views.len(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes DIR/camera.ron: what rendered the frames (for checking a calibration against; the
/// pipeline never reads it).
fn write_scene(out: &Path, level: &str, camera: &SyntheticConfig, fps: f64) -> anyhow::Result<()> {
    let scene = Scene {
        level: level.to_string(),
        camera: *camera,
        fps,
    };
    std::fs::write(
        out.join("camera.ron"),
        ron::ser::to_string_pretty(&scene, ron::ser::PrettyConfig::default())?,
    )?;
    Ok(())
}

fn run_pipeline(
    dir: &Path,
    truth: Option<&Path>,
    level: Option<&str>,
    camera: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let scene: Option<Scene> = std::fs::read_to_string(dir.join("camera.ron"))
        .ok()
        .and_then(|t| ron::from_str(&t).ok());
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
    let (mut visible, mut detected, mut false_detections, mut se, mut scored) =
        (0usize, 0usize, 0usize, 0.0, 0usize);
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
            // Frame 0 only starts the background model.
            if k > 0 {
                if t[4] > 0.5 {
                    visible += 1;
                    if let Some(p) = d.position {
                        detected += 1;
                        se += (p[0] - t[2]).powi(2) + (p[1] - t[3]).powi(2);
                        scored += 1;
                    }
                } else if d.position.is_some() {
                    false_detections += 1;
                }
            }
        }
        k += 1;
    }
    println!("# frames: {k}");
    if truth.is_some() {
        println!(
            "# detection rate: {:.2} % ({detected} of {visible} frames with the ball visible)",
            100.0 * detected as f64 / visible.max(1) as f64
        );
        println!(
            "# RMS error: {:.3} mm",
            1e3 * (se / scored.max(1) as f64).sqrt()
        );
        println!("# false detections: {false_detections}");
    }
    if let Some(f) = vision.estimated_focal_length() {
        println!("# focal length estimated from the markers: {f:.1} px");
    }
    println!("# pipeline: {:.3} ms per frame", 1e3 * seconds / k as f64);
    Ok(ExitCode::SUCCESS)
}
