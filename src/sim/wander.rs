//! A run for rendering camera frames from: the board under a slowly wandering random tilt of a
//! few degrees, a new run some frames after each fall or goal, the empty board first (as when
//! the ball is put on after the camera started).

use super::board::{BoardSim, RunStatus};
use crate::camera::BoardView;
use crate::rng::SplitMix64;

/// Frames before the ball is put on the board.
pub const EMPTY_FRAMES: usize = 10;
/// Frames with the ball gone (fallen, or at the goal) before the next run starts.
const FRAMES_AFTER_A_FALL: usize = 25;

/// One frame's truth: where a perfect camera sees the ball (its mean over the exposure).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTruth {
    pub frame: usize,
    pub time_s: f64,
    pub position: [f64; 2],
    pub visible: bool,
    pub tilt: [f64; 2],
}

impl FrameTruth {
    pub const CSV_HEADER: &str = "frame,time_s,x_m,y_m,visible,tilt_outer,tilt_inner";

    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{}",
            self.frame,
            self.time_s,
            self.position[0],
            self.position[1],
            self.visible as u8,
            self.tilt[0],
            self.tilt[1]
        )
    }
}

pub struct Wander {
    sim: BoardSim,
    rng: SplitMix64,
    u: [f64; 2],
    frame: usize,
    after_fall: usize,
    fps: f64,
    exposure_s: f64,
}

impl Wander {
    pub fn new(sim: BoardSim, seed: u64, fps: f64, exposure_s: f64) -> Wander {
        Wander {
            sim,
            rng: SplitMix64::new(seed),
            u: [0.0; 2],
            frame: 0,
            after_fall: 0,
            fps,
            exposure_s,
        }
    }

    pub fn sim(&self) -> &BoardSim {
        &self.sim
    }

    /// This frame's view and truth; then the board moves on by a frame.
    pub fn next_frame(&mut self) -> (BoardView, FrameTruth) {
        let k = self.frame;
        let time_s = k as f64 / self.fps;
        let placed = k >= EMPTY_FRAMES;
        let visible = placed && self.sim.status() != RunStatus::Lost;
        let mut view = self.sim.camera_view(self.exposure_s);
        view.time_s = time_s;
        if !placed {
            (view.ball, view.ball_exposure_start) = (None, None);
        }
        let truth = FrameTruth {
            frame: k,
            time_s,
            position: self.sim.mean_position(self.exposure_s),
            visible,
            tilt: self.sim.tilt(),
        };
        for v in &mut self.u {
            *v = (0.97 * *v + 0.012 * self.rng.gauss()).clamp(-0.09, 0.09);
        }
        if placed {
            self.sim.advance(self.u, 1.0 / self.fps);
            if self.sim.status() != RunStatus::Rolling {
                self.after_fall += 1;
                if self.after_fall > FRAMES_AFTER_A_FALL {
                    self.sim.reset();
                    self.after_fall = 0;
                }
            }
        }
        self.frame += 1;
        (view, truth)
    }
}

/// Why a folder of frames could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Board(#[from] super::SimError),
    #[error(transparent)]
    File(#[from] crate::ron_file::FileError),
    #[error("{}: {source}", path.display())]
    Image {
        path: std::path::PathBuf,
        source: image::ImageError,
    },
    #[error("calibrating the synthetic camera: {0}")]
    Calibration(#[from] crate::vision::calibration::CalibrationError),
}

/// Renders `frames` frames of a wandering run on `level` (a board of `config`, the camera's
/// `exposure_s`; or a webcam's, which sets its own rate, exposure and image formation) with the
/// synthetic camera of `seed` into `out`: `frame_NNNNN.png`, `truth.csv` and `camera.ron`.
pub fn render_folder(
    level: &crate::level::Level,
    (config, exposure_s, webcam): (super::SimConfig, f64, Option<crate::camera::WebcamPreset>),
    seed: u64,
    frames: usize,
    out: &std::path::Path,
) -> Result<(), RenderError> {
    use crate::camera::scene::RenderedScene;
    use crate::camera::{SyntheticCamera, SyntheticConfig};
    use crate::ron_file::FileError;
    std::fs::create_dir_all(out).map_err(|e| FileError::io(out, e))?;
    let camera_config = match webcam {
        Some(preset) => SyntheticConfig::webcam(preset, seed),
        None => SyntheticConfig {
            seed,
            ..SyntheticConfig::default()
        },
    };
    let (fps, exposure_s) = camera_config
        .webcam
        .map_or((50.0, exposure_s), |m| (m.fps, m.exposure_s));
    let mut camera = SyntheticCamera::new(level, camera_config);
    let sim = BoardSim::new(level, config)?;
    let mut run = Wander::new(sim, seed, fps, exposure_s);
    let mut truth = format!("{}\n", FrameTruth::CSV_HEADER);
    for k in 0..frames {
        let (view, mut row) = run.next_frame();
        if row.visible
            && let Some(p) = camera.drawn_ball(&view)
        {
            row.position = p;
        }
        let path = out.join(format!("frame_{k:05}.png"));
        camera
            .render(&view)
            .save_png(&path)
            .map_err(|source| RenderError::Image { path, source })?;
        truth.push_str(&row.csv_row());
        truth.push('\n');
    }
    let path = out.join("truth.csv");
    std::fs::write(&path, truth).map_err(|e| FileError::io(&path, e))?;
    RenderedScene {
        level: level.name.clone(),
        camera: camera_config,
        fps,
    }
    .write(out)?;
    Ok(())
}
