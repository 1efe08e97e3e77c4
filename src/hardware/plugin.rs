//! The real board in the loop: Sense takes the webcam thread's newest frame, Actuate hands the
//! command to the servo thread. Between them run the same Perceive, Estimate, Plan, Control and
//! Learn as on the simulated board.
//!
//! The board is held level (and the controller's command replaced by zero, so the estimator and
//! the learners see what was really applied) while the camera sends no frames or only frames
//! older than the estimator can use, while the ball is out of sight for longer than a moment,
//! and while paused.

use std::sync::Mutex;
use std::time::Instant;

use bevy::prelude::*;

use super::config::HardwareConfig;
use super::link::{LinkStatus, ServoLink, Wanted};
use crate::camera::{Capture, CaptureStatus};
use crate::control::ChooseControl;
use crate::estimation::identify::Excite;
use crate::estimation::plugin::{Estimator, MAX_LAG_TICKS};
use crate::runs::RunProtocol;
use crate::schedule::{LoopConfig, LoopSystems};
use crate::signals::{Actor, BallMeasurement, BallWhereabouts, ControlSignal};
use crate::vision::{FrameLatency, LatestFrame, SensedFrame};

/// The webcam's capture thread.
#[derive(Resource)]
pub struct CameraInput(pub Capture);

/// The servo thread; `None` for a dry run (the commands are computed and shown, not sent).
#[derive(Resource)]
pub struct ServoOutput(pub Option<ServoLink>);

/// Why the board is being held level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Paused by the user.
    Paused,
    /// No new camera frame for longer than `frame_timeout_s`.
    NoFrames,
    /// Frames arrive, but none the estimator can use for longer than `frame_timeout_s`: each was
    /// exposed longer ago than the filters' history reaches back (`limit_ms`).
    FramesTooOld { limit_ms: u32 },
    /// The ball out of sight for longer than `lost_ball_s`.
    BallLost,
    /// A maze's run waits for the ball to be put at the start.
    AwaitingStart,
}

impl std::fmt::Display for Hold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Hold::Paused => f.write_str("paused"),
            Hold::NoFrames => f.write_str("no camera frames"),
            Hold::FramesTooOld { limit_ms } => write!(
                f,
                "camera frames too old for the estimator (exposed more than {limit_ms} ms \
                 before use; is the machine overloaded, or the camera's latency set wrong?)"
            ),
            Hold::BallLost => f.write_str("ball not seen"),
            Hold::AwaitingStart => f.write_str("waiting for the ball at the start"),
        }
    }
}

/// Set to hold the board level (the window's pause button, a key).
#[derive(Resource, Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Paused(pub bool);

/// What the hardware is doing, for the window and the log.
#[derive(Resource, Debug, Clone, Default)]
pub struct HardwareStatus {
    pub camera: CaptureStatus,
    pub servos: Option<LinkStatus>,
    pub hold: Option<Hold>,
    /// Seconds since the newest camera frame the estimator could use arrived (infinite before
    /// the first).
    pub frame_age_s: f64,
    /// Whether the newest frame to arrive was too old for the estimator (and not used).
    pub frame_too_old: bool,
    /// How old the frames were when the loop took them.
    pub frame_ages: FrameAges,
}

/// How old frames were when the loop took them: from the end of their exposure (the camera's
/// timestamp, else `camera_latency_s` before arrival) to the tick that used them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameAges {
    pub frames: u64,
    /// Of them, frames whose camera said when they were exposed.
    pub timestamped: u64,
    pub total_s: f64,
    pub max_s: f64,
}

impl FrameAges {
    fn add(&mut self, age_s: f64, timestamped: bool) {
        self.frames += 1;
        self.timestamped += u64::from(timestamped);
        self.total_s += age_s;
        self.max_s = self.max_s.max(age_s);
    }

    pub fn mean_s(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.total_s / self.frames as f64)
    }
}

/// Seconds a frame that arrived too old still explains why no usable frame came since.
const TOO_OLD_REMEMBERED_S: f64 = 1.0;

#[derive(Resource)]
struct Watch {
    config: HardwareConfig,
    /// When the newest usable frame arrived.
    last_frame_at: Option<Instant>,
    /// When the newest frame arrived, usable or not.
    last_arrival_at: Option<Instant>,
    unseen_s: f64,
}

/// Sense and Actuate for the real board (add the PerceivePlugin, EstimatePlugin and PlayPlugins
/// beside it).
/// The real board's safety: after whatever chose the command, the board is held level while it
/// is paused, without fresh frames or the ball, or waiting for the ball at the start.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct BoardSafety;

pub struct HardwarePlugin {
    parts: Mutex<Option<(Capture, Option<ServoLink>)>>,
    config: HardwareConfig,
}

impl HardwarePlugin {
    pub fn new(capture: Capture, servos: Option<ServoLink>, config: HardwareConfig) -> Self {
        HardwarePlugin {
            parts: Mutex::new(Some((capture, servos))),
            config,
        }
    }
}

impl Plugin for HardwarePlugin {
    fn build(&self, app: &mut App) {
        let (capture, servos) = self
            .parts
            .lock()
            .ok()
            .and_then(|mut p| p.take())
            .expect("HardwarePlugin added once");
        app.insert_resource(CameraInput(capture))
            .insert_resource(ServoOutput(servos))
            .insert_resource(Watch {
                config: self.config.clone(),
                last_frame_at: None,
                last_arrival_at: None,
                // Not seen yet: no run starts before the ball is.
                unseen_s: f64::INFINITY,
            })
            .insert_resource(BallWhereabouts {
                truth: None,
                lost: true,
            })
            .init_resource::<Paused>()
            .insert_resource(HardwareStatus {
                frame_age_s: f64::INFINITY,
                ..default()
            })
            .init_resource::<LatestFrame>()
            .init_resource::<FrameLatency>()
            .init_resource::<ControlSignal>()
            .add_systems(FixedUpdate, sense.in_set(LoopSystems::Sense))
            .add_systems(FixedUpdate, watch_ball.in_set(LoopSystems::Estimate))
            .configure_sets(
                FixedUpdate,
                BoardSafety
                    .in_set(LoopSystems::Control)
                    .after(ChooseControl)
                    .after(Excite),
            )
            .add_systems(FixedUpdate, hold_level.in_set(BoardSafety))
            .add_systems(FixedUpdate, actuate.in_set(LoopSystems::Actuate));
    }
}

/// Takes the newest frame and says how many ticks ago it was exposed, so that the estimator
/// corrects the state of that tick (as it does for the simulated camera's latency).
fn sense(
    camera: Res<CameraInput>,
    config: Res<LoopConfig>,
    mut watch: ResMut<Watch>,
    mut latest: ResMut<LatestFrame>,
    mut latency: ResMut<FrameLatency>,
    mut status: ResMut<HardwareStatus>,
) {
    latest.0 = camera.0.take_new().and_then(|c| {
        watch.last_arrival_at = Some(c.at);
        let before_arrival = c
            .age_on_arrival
            .map_or(watch.config.camera_latency_s, |d| d.as_secs_f64());
        let age_s = c.at.elapsed().as_secs_f64() + before_arrival;
        status.frame_ages.add(age_s, c.age_on_arrival.is_some());
        let lag_ticks = (age_s / config.period_s()).round();
        // The filters would drop it as too late, while the ball would count as seen.
        status.frame_too_old = lag_ticks > MAX_LAG_TICKS as f64;
        if status.frame_too_old {
            return None;
        }
        watch.last_frame_at = Some(c.at);
        latency.0 = lag_ticks as u64;
        Some(Box::new(c.frame) as SensedFrame)
    });
    // A camera that stops sending is no longer one that sends too old frames; one that sends
    // them slowly (a few a second) still is.
    if watch
        .last_arrival_at
        .is_none_or(|t| t.elapsed().as_secs_f64() > TOO_OLD_REMEMBERED_S)
    {
        status.frame_too_old = false;
    }
    status.frame_age_s = watch
        .last_frame_at
        .map_or(f64::INFINITY, |t| t.elapsed().as_secs_f64());
    status.camera = camera.0.status();
}

/// The ball counts as lost once unseen for `lost_ball_s`; the estimate then starts afresh where
/// it is seen again.
fn watch_ball(
    measurement: Res<BallMeasurement>,
    config: Res<LoopConfig>,
    mut watch: ResMut<Watch>,
    mut presence: ResMut<BallWhereabouts>,
    mut estimator: ResMut<Estimator>,
) {
    if measurement.position.is_some() {
        watch.unseen_s = 0.0;
    } else {
        watch.unseen_s += config.period_s();
    }
    let lost = watch.unseen_s > watch.config.lost_ball_s;
    if lost && !presence.lost {
        estimator.reset();
    }
    presence.lost = lost;
}

fn hold_level(
    watch: Res<Watch>,
    config: Res<LoopConfig>,
    presence: Res<BallWhereabouts>,
    paused: Res<Paused>,
    mut status: ResMut<HardwareStatus>,
    mut signal: ResMut<ControlSignal>,
    mut protocol: Option<ResMut<RunProtocol>>,
) {
    let awaiting_start = protocol.as_ref().is_some_and(|p| p.awaiting_start);
    let hold = if paused.0 {
        Some(Hold::Paused)
    } else if status.frame_age_s > watch.config.frame_timeout_s && status.frame_too_old {
        let limit_s = MAX_LAG_TICKS as f64 * config.period_s();
        Some(Hold::FramesTooOld {
            limit_ms: (limit_s * 1000.0).round() as u32,
        })
    } else if status.frame_age_s > watch.config.frame_timeout_s {
        Some(Hold::NoFrames)
    } else if presence.lost {
        Some(Hold::BallLost)
    } else if awaiting_start {
        Some(Hold::AwaitingStart)
    } else {
        None
    };
    status.hold = hold;
    // A pause or a camera gap voids the run; a lost ball ends it as a fall (the run protocol's).
    if let Some(protocol) = protocol.as_mut() {
        protocol.held = matches!(
            hold,
            Some(Hold::Paused | Hold::NoFrames | Hold::FramesTooOld { .. })
        );
    }
    if hold.is_some() {
        *signal = ControlSignal {
            u: [0.0, 0.0],
            actor: Actor::Nobody,
        };
    }
}

fn actuate(
    signal: Res<ControlSignal>,
    mut servos: ResMut<ServoOutput>,
    mut status: ResMut<HardwareStatus>,
) {
    let Some(link) = servos.0.as_mut() else {
        return;
    };
    link.command(if status.hold.is_some() {
        Wanted::Level
    } else {
        Wanted::Tilt(signal.u)
    });
    status.servos = Some(link.status());
}
