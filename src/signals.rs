//! The data that stages hand to each other, one resource per hand-over.
//!
//! Axes: index 0 is the outer gimbal ring, which tilts the plate about the board's y axis and so
//! moves the ball along x; index 1 is the inner ring (about x, moving the ball along y). A
//! positive signal accelerates the ball toward +x / +y.

use bevy::prelude::*;

/// Where the ball was measured this tick (Sense or Perceive writes it).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct BallMeasurement {
    /// Ball centre in the board frame, metres; `None` when the ball was not seen.
    pub position: Option<[f64; 2]>,
    /// Loop tick the measurement belongs to (after any latency).
    pub tick: u64,
    /// Confidence of the detection in [0, 1] (1 for simulated sensing).
    pub confidence: f64,
}

/// The estimated state of ball and board (Estimate writes it).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct BallState {
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    /// Plate tilt per axis (the servo horn and where the plate stands in its play), radians.
    pub tilt: [f64; 2],
    /// Estimated constant tilt offset per axis, radians.
    pub tilt_offset: [f64; 2],
    /// Servo tilt rate per axis, rad/s.
    pub tilt_rate: [f64; 2],
    /// True when no measurement has arrived for a while and the state is only predicted.
    pub stale: bool,
    /// Per axis, whether the command acts negated where the ball is, as the estimator has
    /// found it there before (its sign map; false on a board never found reversed).
    pub negated: [bool; 2],
}

/// What the planner wants (Plan writes it).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct Target {
    /// Desired point on the path (the nearest point plus the look-ahead), metres.
    pub point: [f64; 2],
    /// The path's point nearest to the ball, metres.
    pub nearest: [f64; 2],
    /// Desired ball velocity, m/s.
    pub velocity: [f64; 2],
}

/// Who produced a control signal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Actor {
    #[default]
    Nobody,
    Human,
    Pid,
    Lwpr2,
    Lwpr4,
    Teacher,
    /// The model-based baseline (`control::lqr`).
    Lqr,
    /// The identification's excitation (`labyrinth sysid`).
    Excitation,
}

/// The command to the servos (Control writes it, Actuate sends it).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlSignal {
    /// Commanded tilt per axis, radians (0 = level).
    pub u: [f64; 2],
    pub actor: Actor,
}

/// Who is to play: read by Control each tick (the learners learn from whoever it is).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlayMode {
    /// The person at the keyboard, mouse or gamepad (`WhoPlays::human_u`).
    Human,
    Pid,
    /// A learner of this mapping, with the PID where it is not confident.
    Learner(crate::control::Mapping),
}

/// How many runs of the session have ended, as the run protocol counts them (the teacher plays
/// the first ones).
#[derive(Resource, Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct RunsEnded(pub usize);

/// The choice of who plays, and the person's current command, radians per axis.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct WhoPlays {
    pub mode: PlayMode,
    pub human_u: [f64; 2],
}

/// Where the board knows the ball to be, and whether it is lost, after Actuate: the simulated
/// board knows the truth (its ball off the plate is lost); a real board knows only whether the
/// ball has been out of sight for longer than a moment. The board's Sense or Actuate writes it.
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct BallWhereabouts {
    pub truth: Option<[f64; 2]>,
    pub lost: bool,
}

/// The learner's part in the run so far: the share of the axis-ticks it commanded (Control
/// writes it) and its receptive fields (Learn writes them).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq)]
pub struct LearnerPart {
    pub share: f64,
    pub receptive_fields: usize,
}

/// A new run begins at `start` (the run protocol sends it after a run ended or was restarted):
/// the controllers and learners start their run afresh, and a simulated board puts the ball
/// there.
#[derive(Message, Debug, Clone, Copy, PartialEq)]
pub struct RunBegun {
    pub start: [f64; 2],
}

/// The ball was put somewhere by hand (the simulated board at a run's start): the estimate of
/// where it was is void.
#[derive(Message, Debug, Clone, Copy, PartialEq)]
pub struct BallPlaced;
