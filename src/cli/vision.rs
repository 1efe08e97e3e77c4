//! `labyrinth vision render` (synthetic camera frames of a sim run) and `labyrinth vision run`
//! (the pipeline over a folder of frames).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use labyrinth::camera::{BoardView, FrameSource, ImageFolder, SyntheticCamera, SyntheticConfig};
use labyrinth::level::find_level;
use labyrinth::rng::SplitMix64;
use labyrinth::sim::{BoardSim, RunStatus};
use labyrinth::table::read_table;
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
    /// DIR/truth.csv and DIR/camera.ron.
    Render {
        #[arg(long, default_value = "brio-medium")]
        level: String,
        #[arg(long, default_value_t = 1000)]
        frames: usize,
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
    },
}

/// Frames before the ball is put on the board.
const EMPTY_FRAMES: usize = 10;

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
            seed,
            board,
            out,
        } => render(&level, frames, seed, &board, &out),
        VisionAction::Run {
            frames,
            truth,
            level,
        } => run_pipeline(&frames, truth.as_deref(), level.as_deref()),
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
    let mut sim = BoardSim::new(&level, board.sim(seed, &level))?;
    let mut rng = SplitMix64::new(seed);
    let fps = 50.0;
    let mut u = [0.0f64; 2];
    let mut truth = String::from("frame,time_s,x_m,y_m,visible,tilt_outer,tilt_inner\n");
    let mut after_fall = 0;
    for k in 0..frames {
        let time_s = k as f64 / fps;
        let ball = sim.ball();
        // The camera first sees the empty board, as when the ball is put on after the camera
        // started; the background model starts from that.
        let placed = k >= EMPTY_FRAMES;
        let visible = placed && sim.status() != RunStatus::Lost;
        let view = BoardView {
            tilt: sim.tilt(),
            ball: visible.then_some([ball.position[0], ball.position[1], ball.height]),
            ball_radius: sim.config().ball_radius,
            time_s,
        };
        camera
            .render(&view)
            .save_png(&out.join(format!("frame_{k:05}.png")))?;
        let t = sim.tilt();
        writeln!(
            truth,
            "{k},{time_s},{},{},{},{},{}",
            ball.position[0], ball.position[1], visible as u8, t[0], t[1]
        )?;
        // A slowly wandering random tilt of a few degrees.
        for v in &mut u {
            *v = (0.97 * *v + 0.012 * rng.gauss()).clamp(-0.09, 0.09);
        }
        if !placed {
            continue;
        }
        sim.advance(u, 1.0 / fps);
        if sim.status() != RunStatus::Rolling {
            after_fall += 1;
            // Some frames with the ball gone (or at the goal), then a new run.
            if after_fall > 25 {
                sim.reset();
                after_fall = 0;
            }
        }
    }
    std::fs::write(out.join("truth.csv"), truth)?;
    let scene = Scene {
        level: level.name.clone(),
        camera: config,
        fps,
    };
    std::fs::write(
        out.join("camera.ron"),
        ron::ser::to_string_pretty(&scene, ron::ser::PrettyConfig::default())?,
    )?;
    println!(
        "wrote {frames} frames, truth.csv and camera.ron to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn run_pipeline(dir: &Path, truth: Option<&Path>, level: Option<&str>) -> anyhow::Result<ExitCode> {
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
    if let Some(s) = &scene {
        config.intrinsics = s.camera.intrinsics;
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
    println!("# pipeline: {:.3} ms per frame", 1e3 * seconds / k as f64);
    Ok(ExitCode::SUCCESS)
}
