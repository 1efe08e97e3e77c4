//! Vision in the loop: Sense takes a frame (from the synthetic camera looking at the simulated
//! board, or from a webcam), Perceive runs the pipeline and writes the same `BallMeasurement` that
//! simulated sensing writes, so a run switches between the two by which plugin it adds.

use bevy::prelude::*;

use super::markers::MarkerState;
use super::pipeline::{Vision, VisionConfig};
use crate::camera::{Frame, SyntheticCamera, SyntheticConfig};
use crate::schedule::{LoopSystems, LoopTick};
use crate::signals::BallMeasurement;
use crate::sim::SimBoard;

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

#[derive(Resource)]
struct Camera(SyntheticCamera);

/// Sense by the synthetic camera, Perceive by the vision pipeline (the simulated board must be
/// in the app; do not add simulated sensing alongside).
pub struct VisionPlugin {
    pub camera: SyntheticConfig,
    pub vision: VisionConfig,
}

impl Plugin for VisionPlugin {
    fn build(&self, app: &mut App) {
        let level = app
            .world()
            .get_resource::<SimBoard>()
            .map(|b| b.0.level().clone())
            .expect("VisionPlugin needs the SimPlugin first");
        app.insert_resource(Camera(SyntheticCamera::new(&level, self.camera)))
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

fn capture(board: Res<SimBoard>, mut camera: ResMut<Camera>, mut latest: ResMut<LatestFrame>) {
    latest.0 = Some(camera.0.render(&board.0.camera_view()));
}

fn perceive(
    mut pipeline: ResMut<Pipeline>,
    latest: Res<LatestFrame>,
    tick: Res<LoopTick>,
    mut measurement: ResMut<BallMeasurement>,
    mut status: ResMut<MarkerStatus>,
) {
    let Some(frame) = &latest.0 else {
        *measurement = BallMeasurement {
            position: None,
            tick: tick.0,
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
    *measurement = BallMeasurement {
        position,
        tick: tick.0,
        confidence: d.confidence,
    };
}
