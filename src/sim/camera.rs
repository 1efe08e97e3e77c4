//! The simulated board's camera: the synthetic camera as a webcam feeds an application, frames
//! rendered from the simulated board, delivered a latency later, and those of a ball since put
//! elsewhere dropped (as the simulated sensor drops its measurements). The loop's Sense stage
//! ([`VisionPlugin`]) and the identification's excitation run both take their frames from it;
//! Perceive is the vision pipeline's, the same for a webcam.

use std::collections::VecDeque;

use bevy::prelude::*;

use super::excitation::BoardSensor;
use super::{BoardSim, SensingConfig, SimBoard};
use crate::camera::{Frame, SyntheticCamera, SyntheticConfig};
use crate::level::Level;
use crate::schedule::LoopSystems;
use crate::vision::calibration::CalibrationError;
use crate::vision::corners::calibrate_synthetic;
use crate::vision::{
    CameraErrorRecord, DrawnBall, FrameLatency, LatestFrame, PerceivePlugin, Vision, VisionConfig,
};

/// The synthetic camera and the frames it took that have not reached the application yet.
pub struct CameraFeed {
    camera: SyntheticCamera,
    /// Frames in flight with where each drew the ball (board frame, the exposure's mean).
    in_flight: VecDeque<(Frame, Option<[f64; 2]>)>,
    /// The board's ball placement the frames in flight show.
    placement: u64,
    latency_ticks: usize,
    exposure_s: f64,
}

impl CameraFeed {
    pub fn new(
        level: &Level,
        camera: SyntheticConfig,
        latency_ticks: usize,
        exposure_s: f64,
    ) -> CameraFeed {
        CameraFeed {
            camera: SyntheticCamera::new(level, camera),
            in_flight: VecDeque::new(),
            placement: 0,
            latency_ticks,
            exposure_s,
        }
    }

    /// Takes this tick's frame; returns the one that reaches the application now, if any.
    pub fn next(&mut self, board: &BoardSim) -> Option<Frame> {
        self.next_with_truth(board).map(|(frame, _)| frame)
    }

    /// Like [`CameraFeed::next`], with where that frame drew the ball (`None`: not shown), for
    /// measuring the pipeline's error (`vision::camera_error`).
    pub fn next_with_truth(&mut self, board: &BoardSim) -> Option<(Frame, Option<[f64; 2]>)> {
        if board.placement() != self.placement {
            self.placement = board.placement();
            self.in_flight.clear();
        }
        let view = board.camera_view(self.exposure_s);
        self.in_flight
            .push_back((self.camera.render(&view), view.drawn_ball()));
        if self.in_flight.len() > self.latency_ticks {
            self.in_flight.pop_front()
        } else {
            None
        }
    }
}

/// The camera and the vision pipeline as one sensor of ball positions.
pub struct CameraSensor {
    feed: CameraFeed,
    vision: Vision,
}

impl CameraSensor {
    /// The camera of `sensing` (latency, exposure, seed) over `level`, calibrated as a user
    /// calibrates a webcam, seen by the default pipeline: what `--sensing vision` runs.
    pub fn calibrated(
        level: &Level,
        sensing: &SensingConfig,
    ) -> Result<CameraSensor, CalibrationError> {
        let (camera, vision) = calibrated_camera(sensing)?;
        Ok(CameraSensor {
            feed: CameraFeed::new(level, camera, sensing.latency_ticks, sensing.exposure_s),
            vision: Vision::new(vision, level.surface, &level.markers),
        })
    }
}

/// The synthetic camera of `sensing` (its seed) and the default pipeline with the intrinsics
/// calibrated from rendered checkerboard views of that camera.
pub fn calibrated_camera(
    sensing: &SensingConfig,
) -> Result<(SyntheticConfig, VisionConfig), CalibrationError> {
    let camera = SyntheticConfig {
        seed: sensing.seed,
        ..SyntheticConfig::default()
    };
    let vision = VisionConfig {
        intrinsics: Some(calibrate_synthetic(&camera)?.intrinsics),
        ..VisionConfig::default()
    };
    Ok((camera, vision))
}

impl BoardSensor for CameraSensor {
    fn lag_ticks(&self) -> usize {
        self.feed.latency_ticks
    }

    fn sense(&mut self, board: &BoardSim) -> Option<[f64; 2]> {
        let frame = self.feed.next(board)?;
        let position = self.vision.process(&frame).position?;
        position.iter().all(|v| v.is_finite()).then_some(position)
    }
}

/// The synthetic camera of the loop.
#[derive(Resource)]
struct Camera(CameraFeed);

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
