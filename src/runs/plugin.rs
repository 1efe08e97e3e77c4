//! The run protocol in the loop: after each tick the run is scored; a run that ended is logged
//! and the next starts. Runs alternate forward and reverse along the path. On the simulated
//! board a finished or failed run places the ball at the start of the next; on a real board the
//! ball is where it is (at the end of a finished run that is the next run's start). It scores
//! from what the loop publishes (`BallWhereabouts`, `LearnerPart`, the measurement and the
//! estimate) and says a new run began with `RunBegun`, which each room answers.

use bevy::ecs::system::SystemParam;
use bevy::prelude::*;

use super::rules::{Directions, RunRules, RunScore, RunTracker};
use crate::level::ActiveLevel;
use crate::planning::{Direction, PathTracker, Planner};
use crate::schedule::{LoopConfig, LoopSystems};
use crate::signals::{
    BallMeasurement, BallState, BallWhereabouts, LearnerPart, RunBegun, RunsEnded,
};

/// One run that ended.
#[derive(Debug, Clone)]
pub struct RunRecord {
    pub direction: Direction,
    pub score: RunScore,
    /// Share of the run's axis-ticks the learner commanded.
    pub learner_share: f64,
    /// Receptive fields of the learner (both axes) when the run ended.
    pub receptive_fields: usize,
    /// The measured positions the run was scored on, metres (board frame).
    pub trajectory: Vec<[f32; 2]>,
    /// The ball's true position each tick where a simulator knows it (else empty).
    pub truth: Vec<[f32; 2]>,
}

/// The columns of a line per run (`train`, `hardware`); `eval`'s runs.csv adds more.
pub const RUN_COLUMNS: &str = "run,direction,rmsoe_mm,finished,duration_s,learner_share";

impl RunRecord {
    /// The run's line under [`RUN_COLUMNS`], as run number `n` (from 1).
    pub fn line(&self, n: usize) -> String {
        format!(
            "{n},{:?},{:.3},{},{:.2},{:.3}",
            self.direction,
            self.score.rmsoe_mm,
            self.score.outcome == super::Outcome::Finished,
            self.score.duration_s,
            self.learner_share
        )
    }
}

/// The runs so far.
#[derive(Resource, Debug, Default, Clone)]
pub struct RunLog {
    pub runs: Vec<RunRecord>,
}

/// How near the start a ball put on a real maze must be for its run to begin, metres.
const START_RADIUS_M: f64 = 0.02;

/// The current run.
#[derive(Resource)]
pub struct RunProtocol {
    tracker: RunTracker,
    rules: RunRules,
    /// Alternate forward and reverse runs (the paper's protocol); otherwise always forward (a
    /// maze, from start to goal, or a person playing).
    pub alternate: bool,
    /// The way the rules, else the level, say runs go (see `Directions`).
    pub directions: Directions,
    /// Set to end the current run unscored and start it again.
    pub restart: bool,
    /// The board is held level on purpose (a real board paused, or without camera frames): the
    /// current run ends unscored and the next waits until the hold is lifted.
    pub held: bool,
    /// A real board's maze run waits for the ball to be put at the start (the board is held
    /// level meanwhile).
    pub awaiting_start: bool,
    trajectory: Vec<[f32; 2]>,
    truth: Vec<[f32; 2]>,
    /// The run's progress along the path: of the true ball (the estimate's on a real board),
    /// which decides when it finished, and of the measurements, which are scored.
    progress: PathTracker,
    scored: PathTracker,
}

impl RunProtocol {
    /// Runs go the rules' way, else `level`'s (forward only on a maze with holes).
    pub fn follow_level(&mut self, level: &crate::level::Level) {
        let directions = self
            .rules
            .directions
            .unwrap_or_else(|| Directions::for_level(level));
        self.directions = directions;
        self.alternate = directions == Directions::Alternate;
    }

    /// Seconds into the current run.
    pub fn elapsed_s(&self) -> f64 {
        self.tracker.elapsed_s()
    }
}

/// The run protocol (after the Plan, Control and Learn stages' plugins; the simulated board
/// when there is one).
pub struct RunsPlugin {
    pub rules: RunRules,
}

impl Plugin for RunsPlugin {
    fn build(&self, app: &mut App) {
        let planner = app
            .world()
            .get_resource::<Planner>()
            .expect("RunsPlugin needs the PlanningPlugin first");
        let tracker = RunTracker::new(
            self.rules,
            planner.follower.length(),
            planner.follower.nominal_duration_s(planner.direction),
        );
        let level = app
            .world()
            .get_resource::<ActiveLevel>()
            .expect("RunsPlugin needs the ActiveLevel");
        let directions = self
            .rules
            .directions
            .unwrap_or_else(|| Directions::for_level(&level.0));
        app.insert_resource(RunProtocol {
            tracker,
            rules: self.rules,
            alternate: directions == Directions::Alternate,
            directions,
            restart: false,
            held: false,
            awaiting_start: false,
            trajectory: Vec::new(),
            truth: Vec::new(),
            progress: PathTracker::default(),
            scored: PathTracker::default(),
        })
        .init_resource::<RunLog>()
        .init_resource::<RunsEnded>()
        .init_resource::<BallWhereabouts>()
        .init_resource::<LearnerPart>()
        .add_message::<RunBegun>()
        .add_systems(
            FixedUpdate,
            (
                publish_runs_ended.in_set(LoopSystems::Sense),
                score.in_set(LoopSystems::Score),
            ),
        );
    }
}

/// Tells the other rooms, at the start of each tick, how many runs the log holds (it changes
/// only after Actuate, or between ticks when a session clears it).
fn publish_runs_ended(log: Res<RunLog>, mut ended: ResMut<RunsEnded>) {
    ended.0 = log.runs.len();
}

/// What the run protocol reads of the tick.
#[derive(SystemParam)]
struct Tick<'w> {
    whereabouts: Res<'w, BallWhereabouts>,
    learner: Res<'w, LearnerPart>,
    state: Res<'w, BallState>,
    measurement: Res<'w, BallMeasurement>,
    config: Res<'w, LoopConfig>,
}

fn score(
    mut protocol: ResMut<RunProtocol>,
    mut planner: ResMut<Planner>,
    tick: Tick,
    mut log: ResMut<RunLog>,
    mut begun: MessageWriter<RunBegun>,
) {
    let protocol = &mut *protocol;
    let Tick {
        whereabouts,
        learner,
        state,
        measurement,
        config,
    } = tick;
    // The true position where the board knows it (a simulator); on a real board the best there
    // is, the estimate.
    let simulated = whereabouts.truth.is_some();
    let truth = whereabouts.truth.unwrap_or(state.position);
    let lost = whereabouts.lost;
    if protocol.held {
        if protocol.tracker.elapsed_s() == 0.0 {
            return;
        }
        protocol.restart = true;
    }
    let planner = &mut *planner;
    if !simulated
        && protocol.tracker.elapsed_s() == 0.0
        && !start_on_real_board(protocol, planner, truth, lost)
    {
        return;
    }
    // Each on the part of the path it is on, as the planner follows it: where legs pass close,
    // a cut corner is not scored against another leg.
    let dt = config.period_s();
    protocol.progress.advance(dt);
    protocol.scored.advance(dt);
    let progress = protocol
        .progress
        .locate(&planner.follower, truth, planner.direction)
        .progress;
    let deviation = measurement.position.map(|p| {
        protocol.trajectory.push([p[0] as f32, p[1] as f32]);
        protocol
            .scored
            .locate(&planner.follower, p, planner.direction)
            .deviation
    });
    if simulated {
        protocol.truth.push([truth[0] as f32, truth[1] as f32]);
    }
    let restart = std::mem::take(&mut protocol.restart);
    let score = protocol.tracker.tick(dt, deviation, progress, lost);
    if score.is_none() && !restart {
        return;
    }
    if let Some(score) = score {
        log.runs.push(RunRecord {
            direction: planner.direction,
            score,
            learner_share: learner.share,
            receptive_fields: learner.receptive_fields,
            trajectory: std::mem::take(&mut protocol.trajectory),
            truth: std::mem::take(&mut protocol.truth),
        });
        if protocol.alternate {
            planner.direction = match planner.direction {
                Direction::Forward => Direction::Reverse,
                Direction::Reverse => Direction::Forward,
            };
        }
    }
    begin_next_run(protocol, planner);
    begun.write(RunBegun {
        start: planner.start(),
    });
}

/// A run on a real board starts only once the ball is back (at the start, on a maze); then
/// the direction is chosen and the planner starts the run. Whether it started.
fn start_on_real_board(
    protocol: &mut RunProtocol,
    planner: &mut Planner,
    truth: [f64; 2],
    lost: bool,
) -> bool {
    // A real board waits, level, for the ball to be put back: no runs are scored meanwhile.
    // On a maze it must be put at the start: a person picks it up at the goal or out of a
    // hole and sets it there.
    let start = planner.follower.start(Direction::Forward);
    protocol.awaiting_start = lost
        || (!protocol.alternate
            && (start[0] - truth[0]).hypot(start[1] - truth[1]) > START_RADIUS_M);
    if protocol.awaiting_start {
        return false;
    }
    // On a flat board a run goes from the end the ball is nearer to (after a finished run,
    // that is the next run's start, so the runs still alternate).
    if protocol.alternate {
        let from = |d| {
            let s = planner.follower.start(d);
            (s[0] - truth[0]).hypot(s[1] - truth[1])
        };
        planner.direction = if from(Direction::Reverse) < from(Direction::Forward) {
            Direction::Reverse
        } else {
            Direction::Forward
        };
    }
    planner.new_run();
    true
}

/// After a run ended (or was restarted): the protocol's trackers and the planner start afresh.
fn begin_next_run(protocol: &mut RunProtocol, planner: &mut Planner) {
    protocol.trajectory.clear();
    protocol.truth.clear();
    protocol.progress.reset();
    protocol.scored.reset();
    planner.new_run();
    protocol.tracker = RunTracker::new(
        protocol.rules,
        planner.follower.length(),
        planner.follower.nominal_duration_s(planner.direction),
    );
}
