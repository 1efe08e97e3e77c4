//! The simulated sensor's error, measured from the vision pipeline on a webcam's frames: the
//! synthetic camera renders wandering runs as the webcam forms its image, the pipeline (its
//! intrinsics calibrated from rendered checkerboards, as a user calibrates) finds the ball, and
//! its errors against the ball the frame drew are summed up — a constant, a white and a slowly
//! varying part, the misses, the false detections and the bias beside walls. `labyrinth vision
//! error-model` writes it; the realistic board's `--sensing sim` loads the committed file.

use serde::{Deserialize, Serialize};

use super::wander::{RenderError, Wander};
use super::{BoardSim, SimConfig};
use crate::camera::{SyntheticCamera, SyntheticConfig, WebcamPreset};
use crate::level::{BALL_RADIUS_M, Level, WallMap};
use crate::vision::camera_error::OUTLIER_M;
use crate::vision::corners::calibrate_synthetic;
use crate::vision::{Vision, VisionConfig};

/// A ball closer than this to a wall or the rim counts as beside it.
pub const NEAR_WALL_M: f64 = 0.005;

/// The pipeline's error on one camera's frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraErrorModel {
    pub camera: WebcamPreset,
    /// The command that measured it.
    pub command: String,
    /// Frames that showed the ball.
    pub frames: u64,
    /// The constant part per axis, metres.
    pub bias_m: [f64; 2],
    /// The white part's SD per axis, metres.
    pub white_sigma_m: f64,
    /// The slowly varying part's SD, metres, and its correlation time, seconds (first order).
    pub correlated_sigma_m: f64,
    pub correlation_s: f64,
    /// Share of frames showing the ball in which the pipeline did not find it.
    pub miss_rate: f64,
    /// Share of frames with a detection more than 3 mm off (or with no ball shown).
    pub false_rate: f64,
    /// Beside a wall (within [`NEAR_WALL_M`]): the mean error away from the wall, metres, and
    /// the extra SD there, metres.
    pub near_wall_bias_m: f64,
    pub near_wall_sigma_m: f64,
}

impl CameraErrorModel {
    /// The committed model of `camera` (`assets/camera/*-error.ron`, written by `vision
    /// error-model`).
    pub fn builtin(camera: WebcamPreset) -> CameraErrorModel {
        let text = match camera {
            WebcamPreset::Vga30 => include_str!("../../assets/camera/vga30-error.ron"),
            WebcamPreset::Vga60 => include_str!("../../assets/camera/vga60-error.ron"),
        };
        ron::from_str(text).unwrap_or_else(|_| CameraErrorModel::unmeasured(camera))
    }

    /// A camera nobody measured: no error at all (the builtin files are checked by a test).
    fn unmeasured(camera: WebcamPreset) -> CameraErrorModel {
        CameraErrorModel {
            camera,
            command: String::new(),
            frames: 0,
            bias_m: [0.0; 2],
            white_sigma_m: 0.0,
            correlated_sigma_m: 0.0,
            correlation_s: 1.0,
            miss_rate: 0.0,
            false_rate: 0.0,
            near_wall_bias_m: 0.0,
            near_wall_sigma_m: 0.0,
        }
    }

    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default()).unwrap_or_default()
    }
}

/// One frame's outcome: the drawn ball, the detection, and the nearest wall's room and the
/// direction away from it.
struct Outcome {
    truth: Option<[f64; 2]>,
    detected: Option<[f64; 2]>,
    wall: (f64, [f64; 2]),
}

/// A good detection's error, whether it follows the last good one without a gap, and its wall.
struct Error {
    e: [f64; 2],
    follows: bool,
    wall: (f64, [f64; 2]),
}

/// Measures the pipeline's error on `camera`'s frames: `frames` frames of a wandering run on
/// each of `levels` × `seeds` (realistic boards), each seed's camera calibrated as a user does.
pub fn measure(
    levels: &[Level],
    camera: WebcamPreset,
    seeds: &[u64],
    frames: usize,
    command: &str,
) -> Result<CameraErrorModel, RenderError> {
    let mut outcomes = Vec::new();
    for level in levels {
        for &seed in seeds {
            outcomes.extend(run(level, camera, seed, frames)?);
        }
    }
    Ok(fit(&outcomes, camera, command))
}

fn run(
    level: &Level,
    camera: WebcamPreset,
    seed: u64,
    frames: usize,
) -> Result<Vec<Outcome>, RenderError> {
    let config = SyntheticConfig::webcam(camera, seed);
    let model = camera.model();
    let intrinsics = calibrate_synthetic(&config)?.intrinsics;
    let mut synthetic = SyntheticCamera::new(level, config);
    let mut vision = Vision::new(
        VisionConfig {
            intrinsics: Some(intrinsics),
            ..VisionConfig::default()
        },
        level.surface,
        &level.markers,
    );
    let walls = WallMap::for_level(level, BALL_RADIUS_M);
    let sim = BoardSim::new(level, SimConfig::realistic(seed).for_level(level))?;
    let mut wander = Wander::new(sim, seed, model.fps, model.exposure_s);
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        let (view, row) = wander.next_frame();
        let truth = row.visible.then(|| synthetic.drawn_ball(&view)).flatten();
        let frame = synthetic.render(&view);
        let detected = vision
            .process(&frame)
            .position
            .filter(|p| p.iter().all(|v| v.is_finite()));
        let wall = truth.map_or((f64::INFINITY, [0.0; 2]), |p| walls.room(p));
        out.push(Outcome {
            truth,
            detected,
            wall,
        });
    }
    Ok(out)
}

/// The model from the frames' outcomes (in order; each run's first frame shows no ball).
fn fit(outcomes: &[Outcome], camera: WebcamPreset, command: &str) -> CameraErrorModel {
    let frame_s = 1.0 / camera.model().fps;
    let (mut shown, mut missed, mut false_hits) = (0u64, 0u64, 0u64);
    let mut errors: Vec<Error> = Vec::new();
    let mut last_good = false;
    for o in outcomes {
        let good = match (o.truth, o.detected) {
            (None, detected) => {
                false_hits += u64::from(detected.is_some());
                None
            }
            (Some(_), None) => {
                (shown, missed) = (shown + 1, missed + 1);
                None
            }
            (Some(t), Some(p)) => {
                shown += 1;
                let e = [p[0] - t[0], p[1] - t[1]];
                let far_off = e[0].hypot(e[1]) > OUTLIER_M;
                false_hits += u64::from(far_off);
                (!far_off).then_some(e)
            }
        };
        if let Some(e) = good {
            errors.push(Error {
                e,
                follows: last_good,
                wall: o.wall,
            });
        }
        last_good = good.is_some();
    }
    let n = errors.len().max(1) as f64;
    let bias = [0, 1].map(|i| errors.iter().map(|e| e.e[i]).sum::<f64>() / n);
    for e in &mut errors {
        e.e = [e.e[0] - bias[0], e.e[1] - bias[1]];
    }
    let open = |e: &&Error| e.wall.0 >= NEAR_WALL_M;
    let far: Vec<&Error> = errors.iter().filter(open).collect();
    let var = far
        .iter()
        .map(|e| e.e[0].powi(2) + e.e[1].powi(2))
        .sum::<f64>()
        / (2.0 * far.len().max(1) as f64);
    // Autocovariance at lags 1 and 2 frames over unbroken stretches, both axes pooled.
    let lagged = |lag: usize| {
        let (mut sum, mut count) = (0.0, 0usize);
        for k in lag..errors.len() {
            if errors[k + 1 - lag..=k].iter().all(|e| e.follows) {
                let (a, b) = (errors[k].e, errors[k - lag].e);
                sum += a[0] * b[0] + a[1] * b[1];
                count += 2;
            }
        }
        (count > 0).then(|| sum / count as f64)
    };
    let (c1, c2) = (lagged(1).unwrap_or(0.0), lagged(2).unwrap_or(0.0));
    let (correlated_var, correlation_s) = if c1 > 0.0 && c2 > 0.0 && c2 < c1 {
        let phi = c2 / c1;
        ((c1 / phi).min(var), -frame_s / phi.ln())
    } else {
        (0.0, 1.0)
    };
    // Beside walls: the mean error away from the wall, and the SD beyond the open board's.
    let near: Vec<&Error> = errors.iter().filter(|e| !open(e)).collect();
    let (near_bias, near_sigma) = if near.len() >= 20 {
        let m = near.len() as f64;
        let along: Vec<f64> = near
            .iter()
            .map(|e| e.e[0] * e.wall.1[0] + e.e[1] * e.wall.1[1])
            .collect();
        let mean = along.iter().sum::<f64>() / m;
        let near_var = near
            .iter()
            .map(|e| e.e[0].powi(2) + e.e[1].powi(2))
            .sum::<f64>()
            / (2.0 * m)
            - mean * mean / 2.0;
        (mean, (near_var - var).max(0.0).sqrt())
    } else {
        (0.0, 0.0)
    };
    CameraErrorModel {
        camera,
        command: command.to_string(),
        frames: shown,
        bias_m: bias,
        white_sigma_m: (var - correlated_var).max(0.0).sqrt(),
        correlated_sigma_m: correlated_var.sqrt(),
        correlation_s,
        miss_rate: missed as f64 / shown.max(1) as f64,
        false_rate: false_hits as f64 / outcomes.len().max(1) as f64,
        near_wall_bias_m: near_bias,
        near_wall_sigma_m: near_sigma,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed models parse and were measured (a model that fails to parse would leave
    /// the realistic board's sensor without error).
    #[test]
    fn the_committed_models_parse_and_were_measured() {
        for camera in [WebcamPreset::Vga30, WebcamPreset::Vga60] {
            let text = match camera {
                WebcamPreset::Vga30 => include_str!("../../assets/camera/vga30-error.ron"),
                WebcamPreset::Vga60 => include_str!("../../assets/camera/vga60-error.ron"),
            };
            let model: CameraErrorModel = ron::from_str(text).expect("the committed model parses");
            assert_eq!(model, CameraErrorModel::builtin(camera));
            assert_eq!(model.camera, camera);
            assert!(model.frames > 1000, "{} frames", model.frames);
            assert!(model.command.starts_with("labyrinth vision error-model"));
            assert!(model.white_sigma_m > 0.0 && model.correlated_sigma_m > 0.0);
        }
    }
}
