//! Vision in the loop: Perceive runs the pipeline on the frame Sense took (the simulated board's
//! synthetic camera, `sim::VisionPlugin`, or a webcam) and writes the same `BallMeasurement`
//! that simulated sensing writes, so a run switches between the two by which plugin it adds.

use bevy::prelude::*;

use super::camera_error::CameraErrorLog;
use super::markers::MarkerState;
use super::pipeline::{Vision, VisionConfig};
use crate::camera::FramePixels;
use crate::schedule::{LoopSystems, LoopTick};
use crate::signals::BallMeasurement;

/// The frame Sense took this tick.
#[derive(Resource, Default)]
pub struct LatestFrame(pub Option<SensedFrame>);

/// A frame from a camera, or a synthetic one painted as Perceive reads it.
pub type SensedFrame = Box<dyn FramePixels + Send + Sync>;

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

/// Where the frame in `LatestFrame` drew the ball (board frame), when its source knows (the
/// synthetic camera does; a webcam does not).
#[derive(Resource, Default, Clone, Copy)]
pub struct DrawnBall(pub Option<[f64; 2]>);

/// The pipeline's error against the drawn ball over the session, kept when the frames come
/// from the synthetic camera (a webcam's frames have no truth).
#[derive(Resource, Default)]
pub struct CameraErrorRecord(pub CameraErrorLog);

/// Ticks between the moment a frame in `LatestFrame` was exposed and this tick (a webcam's
/// transfer and decoding delay); the measurement is stamped with the exposure's tick.
#[derive(Resource, Default, Clone, Copy)]
pub struct FrameLatency(pub u64);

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

fn perceive(
    mut pipeline: ResMut<Pipeline>,
    mut latest: ResMut<LatestFrame>,
    tick: Res<LoopTick>,
    latency: Option<Res<FrameLatency>>,
    mut measurement: ResMut<BallMeasurement>,
    mut status: ResMut<MarkerStatus>,
    truth: Option<(Res<DrawnBall>, ResMut<CameraErrorRecord>)>,
) {
    let exposed = tick.0.saturating_sub(latency.map_or(0, |l| l.0));
    let Some(frame) = &mut latest.0 else {
        *measurement = BallMeasurement {
            position: None,
            tick: exposed,
            confidence: 0.0,
        };
        return;
    };
    let d = pipeline.0.process_pixels(frame.as_mut());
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
