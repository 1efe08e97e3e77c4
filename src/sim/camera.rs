//! The simulated board's camera: the synthetic camera as a webcam feeds an application, frames
//! rendered from the simulated board, delivered a latency later, and those of a ball since put
//! elsewhere dropped (as the simulated sensor drops its measurements). The loop's Sense stage
//! ([`VisionPlugin`]) and the identification's excitation run both take their frames from it;
//! Perceive is the vision pipeline's, the same for a webcam.

use std::collections::VecDeque;

use bevy::prelude::*;

use super::excitation::BoardSensor;
use super::{BoardSim, SensingConfig, SimBoard};
use crate::camera::{LazyFrame, SyntheticCamera, SyntheticConfig};
use crate::level::Level;
use crate::schedule::LoopSystems;
use crate::vision::calibration::CalibrationError;
use crate::vision::corners::calibrate_synthetic;
use crate::vision::{
    CameraErrorRecord, DrawnBall, FrameLatency, LatestFrame, PerceivePlugin, SensedFrame, Vision,
    VisionConfig,
};

/// The synthetic camera and the frames it took that have not reached the application yet.
pub struct CameraFeed {
    camera: SyntheticCamera,
    /// Frames in flight with where each drew the ball (board frame) and when each arrives on
    /// the camera's clock.
    in_flight: VecDeque<(LazyFrame, Option<[f64; 2]>, f64)>,
    /// The board's ball placement the frames in flight show.
    placement: u64,
    delay_ticks: usize,
    exposure_s: f64,
    /// The camera's clock now, seconds: one tick of `tick_s` a call.
    clock_s: f64,
    tick_s: f64,
    /// With a webcam: when its next frame's last row ends its exposure (it runs at its own rate,
    /// not the loop's).
    next_frame_end_s: f64,
}

impl CameraFeed {
    /// A camera over `level` taking a frame a tick of `tick_s`, each `delay_ticks` late after
    /// an exposure of `exposure_s`; or, if `camera` is a webcam, at the webcam's own rate,
    /// exposure and latency, its frames' phase drawn from the camera's seed.
    pub fn new(
        level: &Level,
        camera: SyntheticConfig,
        delay_ticks: usize,
        exposure_s: f64,
        tick_s: f64,
    ) -> CameraFeed {
        let phase = crate::rng::SplitMix64::new(camera.seed ^ 0xf4a3).u01();
        let next_frame_end_s = camera.webcam.map_or(0.0, |m| phase / m.fps);
        CameraFeed {
            camera: SyntheticCamera::new(level, camera),
            in_flight: VecDeque::new(),
            placement: 0,
            delay_ticks,
            exposure_s,
            clock_s: -tick_s,
            tick_s,
            next_frame_end_s,
        }
    }

    /// Whole ticks between the time `frame`'s stamp gives and now, on the camera's clock,
    /// rounded down (the rest is the identification's to find): what the application knows of
    /// a frame's age, as from a webcam's timestamps.
    pub fn stamped_lag_ticks(&self, frame: &LazyFrame) -> u64 {
        ((self.clock_s - frame.time_s()) / self.tick_s + 1e-9)
            .floor()
            .max(0.0) as u64
    }

    /// Takes this tick's frame; returns the one that reaches the application now, if any.
    pub fn next(&mut self, board: &BoardSim) -> Option<LazyFrame> {
        self.next_with_truth(board).map(|(frame, _)| frame)
    }

    /// Like [`CameraFeed::next`], with where that frame drew the ball (`None`: not shown), for
    /// measuring the pipeline's error (`vision::camera_error`).
    pub fn next_with_truth(&mut self, board: &BoardSim) -> Option<(LazyFrame, Option<[f64; 2]>)> {
        self.clock_s += self.tick_s;
        if board.placement() != self.placement {
            self.placement = board.placement();
            self.in_flight.clear();
        }
        match self.camera.config().webcam {
            None => {
                let view = board.camera_view(self.exposure_s);
                // Painted when it is read, with what the pipeline reads.
                let mut frame = self.camera.take(&view);
                // Stamped with the start of its exposure.
                frame.set_time(self.clock_s - self.exposure_s);
                let arrives = self.clock_s + self.delay_ticks as f64 * self.tick_s;
                self.in_flight
                    .push_back((frame, view.drawn_ball(), arrives));
            }
            Some(m) => {
                // Every frame whose last row ended its exposure within this tick.
                while self.next_frame_end_s <= self.clock_s + 1e-9 {
                    let end = self.next_frame_end_s;
                    let mut view = board.camera_view_ago(m.exposure_s, self.clock_s - end);
                    // The light's clock for the flicker: the first row's exposure start.
                    view.time_s = end - m.readout_s - m.exposure_s;
                    let drawn = self.camera.drawn_ball(&view);
                    let mut frame = self.camera.take(&view);
                    // Stamped when its first rows arrive, as the Linux UVC driver stamps.
                    frame.set_time(end - m.readout_s);
                    self.in_flight.push_back((frame, drawn, end + m.latency_s));
                    self.next_frame_end_s += 1.0 / m.fps;
                }
            }
        }
        // The newest frame that has arrived; older ones are dropped, as an application that
        // reads the latest frame does.
        let mut latest = None;
        while let Some((_, _, arrives)) = self.in_flight.front() {
            if *arrives > self.clock_s + 1e-9 {
                break;
            }
            latest = self.in_flight.pop_front().map(|(f, d, _)| (f, d));
        }
        latest
    }
}

/// The camera and the vision pipeline as one sensor of ball positions.
pub struct CameraSensor {
    feed: CameraFeed,
    vision: Vision,
    /// The last frame's lag as its stamp gives it.
    lag: u64,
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
            feed: CameraFeed::new(
                level,
                camera,
                sensing.delay_ticks,
                sensing.exposure_s,
                sensing.frame_s,
            ),
            vision: Vision::new(vision, level.surface, &level.markers),
            lag: 0,
        })
    }
}

/// The synthetic camera of `sensing` (its seed) and the default pipeline with the intrinsics
/// calibrated from rendered checkerboard views of that camera.
pub fn calibrated_camera(
    sensing: &SensingConfig,
) -> Result<(SyntheticConfig, VisionConfig), CalibrationError> {
    let camera = camera_of(sensing);
    let vision = VisionConfig {
        intrinsics: Some(calibrate_synthetic(&camera)?.intrinsics),
        ..VisionConfig::default()
    };
    Ok((camera, vision))
}

/// The synthetic camera `sensing` stands for: its webcam, or the plain camera; its seed.
fn camera_of(sensing: &SensingConfig) -> SyntheticConfig {
    match sensing.camera {
        Some(preset) => SyntheticConfig::webcam(preset, sensing.seed),
        None => SyntheticConfig {
            seed: sensing.seed,
            ..SyntheticConfig::default()
        },
    }
}

impl BoardSensor for CameraSensor {
    fn lag_ticks(&self) -> usize {
        self.lag as usize
    }

    fn sense(&mut self, board: &BoardSim) -> Option<[f64; 2]> {
        let mut frame = self.feed.next(board)?;
        self.lag = self.feed.stamped_lag_ticks(&frame);
        let position = self.vision.process_pixels(&mut frame).position?;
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
    pub delay_ticks: usize,
    /// Exposure time, seconds: the ball blurs over it.
    pub exposure_s: f64,
    /// Time between frames, seconds (one a loop tick).
    pub frame_s: f64,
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
            camera: camera_of(sensing),
            vision,
            delay_ticks: sensing.delay_ticks,
            exposure_s: sensing.exposure_s,
            frame_s: sensing.frame_s,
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
            self.delay_ticks,
            self.exposure_s,
            self.frame_s,
        )))
        .init_resource::<FrameLatency>()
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
    mut latency: ResMut<FrameLatency>,
) {
    let (frame, truth) = camera.0.next_with_truth(&board.0).unzip();
    if let Some(frame) = &frame {
        latency.0 = camera.0.stamped_lag_ticks(frame);
    }
    latest.0 = frame.map(|f| Box::new(f) as SensedFrame);
    drawn.0 = truth.flatten();
}
