//! Vision in the loop: Sense takes a frame (from the synthetic camera looking at the simulated
//! board, or from a webcam), Perceive runs the pipeline and writes the same `BallMeasurement` that
//! simulated sensing writes, so a run switches between the two by which plugin it adds.

use bevy::prelude::*;

use super::calibration::CalibrationError;
use super::camera_error::CameraErrorLog;
use super::feed::{CameraFeed, calibrated_camera};
use super::markers::MarkerState;
use super::pipeline::{Vision, VisionConfig};
use crate::camera::{Frame, SyntheticConfig};
use crate::schedule::{LoopSystems, LoopTick};
use crate::signals::BallMeasurement;
use crate::sim::{SensingConfig, SimBoard};

/// The frame Sense took this tick.
#[derive(Resource, Default)]
pub struct LatestFrame(pub Option<Frame>);

/// What Perceive saw of the markers.
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct MarkerStatus {
    pub markers: [MarkerState; 4],
    /// Frames since the homography was last computed from all four markers.
    pub homography_age: u32,
}

/// The vision pipeline Perceive runs (its rectified view is for display).
#[derive(Resource)]
pub struct Pipeline(pub Vision);

/// Where the synthetic camera drew the ball in the frame in `LatestFrame` (board frame).
#[derive(Resource, Default, Clone, Copy)]
struct DrawnBall(Option<[f64; 2]>);

/// The pipeline's error against the drawn ball over the session, kept when the frames come
/// from the synthetic camera (a webcam's frames have no truth).
#[derive(Resource, Default)]
pub struct CameraErrorRecord(pub CameraErrorLog);

/// The synthetic camera of the loop.
#[derive(Resource)]
struct Camera(CameraFeed);

/// Ticks between the moment a frame in `LatestFrame` was exposed and this tick (a webcam's
/// transfer and decoding delay); the measurement is stamped with the exposure's tick.
#[derive(Resource, Default, Clone, Copy)]
pub struct FrameLatency(pub u64);

/// Sense by the synthetic camera, Perceive by the vision pipeline (the simulated board must be
/// in the app; do not add simulated sensing alongside).
pub struct VisionPlugin {
    pub camera: SyntheticConfig,
    pub vision: VisionConfig,
    /// Ticks from a frame's exposure to the application.
    pub latency_ticks: usize,
    /// Exposure time, seconds: the ball blurs over it.
    pub exposure_s: f64,
}

impl VisionPlugin {
    /// A camera with the latency and exposure of `sensing` (its seed too), calibrated as a user
    /// calibrates a webcam (rendered checkerboard views), seen by the default pipeline.
    pub fn calibrated(sensing: &SensingConfig) -> Result<VisionPlugin, CalibrationError> {
        let (_, vision) = calibrated_camera(sensing)?;
        Ok(VisionPlugin::like(sensing, vision))
    }

    /// A camera with the latency and exposure of `sensing` (its seed too), seen by `vision`.
    pub fn like(sensing: &SensingConfig, vision: VisionConfig) -> VisionPlugin {
        VisionPlugin {
            camera: SyntheticConfig {
                seed: sensing.seed,
                ..SyntheticConfig::default()
            },
            vision,
            latency_ticks: sensing.latency_ticks,
            exposure_s: sensing.exposure_s,
        }
    }
}

impl Plugin for VisionPlugin {
    fn build(&self, app: &mut App) {
        let level = app
            .world()
            .get_resource::<SimBoard>()
            .map(|b| b.0.level().clone())
            .expect("VisionPlugin needs the SimPlugin first");
        app.insert_resource(Camera(CameraFeed::new(
            &level,
            self.camera,
            self.latency_ticks,
            self.exposure_s,
        )))
        .insert_resource(FrameLatency(self.latency_ticks as u64))
        .init_resource::<DrawnBall>()
        .init_resource::<CameraErrorRecord>()
        .add_plugins(PerceivePlugin {
            vision: self.vision,
            surface: level.surface,
            markers: level.markers.clone(),
        })
        .add_systems(FixedUpdate, capture.in_set(LoopSystems::Sense));
    }
}

/// Perceive by the vision pipeline, on whatever frame Sense put in `LatestFrame` (the synthetic
/// camera's, or a webcam's).
pub struct PerceivePlugin {
    pub vision: VisionConfig,
    /// Playing surface and marker positions of the level (board frame, metres).
    pub surface: [f64; 2],
    pub markers: Vec<[f64; 2]>,
}

impl Plugin for PerceivePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Pipeline(Vision::new(
            self.vision,
            self.surface,
            &self.markers,
        )))
        .init_resource::<LatestFrame>()
        .init_resource::<MarkerStatus>()
        .init_resource::<BallMeasurement>()
        .add_systems(FixedUpdate, perceive.in_set(LoopSystems::Perceive));
    }
}

fn capture(
    board: Res<SimBoard>,
    mut camera: ResMut<Camera>,
    mut latest: ResMut<LatestFrame>,
    mut drawn: ResMut<DrawnBall>,
) {
    let (frame, truth) = camera.0.next_with_truth(&board.0).unzip();
    latest.0 = frame;
    drawn.0 = truth.flatten();
}

fn perceive(
    mut pipeline: ResMut<Pipeline>,
    latest: Res<LatestFrame>,
    tick: Res<LoopTick>,
    latency: Option<Res<FrameLatency>>,
    mut measurement: ResMut<BallMeasurement>,
    mut status: ResMut<MarkerStatus>,
    truth: Option<(Res<DrawnBall>, ResMut<CameraErrorRecord>)>,
) {
    let exposed = tick.0.saturating_sub(latency.map_or(0, |l| l.0));
    let Some(frame) = &latest.0 else {
        *measurement = BallMeasurement {
            position: None,
            tick: exposed,
            confidence: 0.0,
        };
        return;
    };
    let d = pipeline.0.process(frame);
    *status = MarkerStatus {
        markers: d.markers,
        homography_age: d.homography_age,
    };
    // A detection far off the board is not believed (NaN never reaches the estimator).
    let position = d.position.filter(|p| p.iter().all(|v| v.is_finite()));
    if let Some((drawn, mut record)) = truth {
        record.0.add(drawn.0, position);
    }
    *measurement = BallMeasurement {
        position,
        tick: exposed,
        confidence: d.confidence,
    };
}
