//! The simulated board in the loop: Sense reads it (through the simulated sensor), Actuate
//! drives it with the control signal for one loop period of physics.

use bevy::prelude::*;

use super::board::{BoardSim, RunStatus};
use super::sensing::SimSensor;
use crate::planning::Planner;
use crate::schedule::{LoopConfig, LoopSystems, LoopTick};
use crate::signals::{BallMeasurement, BallPlaced, BallWhereabouts, ControlSignal, RunBegun};

/// The simulated board the loop plays on.
#[derive(Resource)]
pub struct SimBoard(pub BoardSim);

/// Simulated sensing; without it another Sense backend (vision) writes the measurement.
#[derive(Resource)]
pub struct SimSensing(pub SimSensor);

/// The ball fell through a hole: the run is over.
#[derive(Message, Debug, Clone, Copy, PartialEq)]
pub struct BallLost {
    pub tick: u64,
    pub time_s: f64,
}

/// The ball reached the goal.
#[derive(Message, Debug, Clone, Copy, PartialEq)]
pub struct GoalReached {
    pub tick: u64,
    pub time_s: f64,
}

/// Ask for a new run: ball at the start, board level.
#[derive(Message, Debug, Clone, Copy, Default, PartialEq)]
pub struct ResetRun;

/// Adds the simulated board (and simulated sensing when given) to the loop.
pub struct SimPlugin {
    board: std::sync::Mutex<Option<BoardSim>>,
    sensor: Option<SimSensor>,
}

impl SimPlugin {
    pub fn new(board: BoardSim, sensor: Option<SimSensor>) -> SimPlugin {
        SimPlugin {
            board: std::sync::Mutex::new(Some(board)),
            sensor,
        }
    }
}

impl Plugin for SimPlugin {
    fn build(&self, app: &mut App) {
        let board = self
            .board
            .lock()
            .ok()
            .and_then(|mut b| b.take())
            .expect("SimPlugin added once");
        app.insert_resource(SimBoard(board))
            .init_resource::<BallMeasurement>()
            .init_resource::<ControlSignal>()
            .add_message::<BallLost>()
            .add_message::<GoalReached>()
            .add_message::<ResetRun>()
            .add_message::<RunBegun>()
            .add_message::<BallPlaced>()
            .init_resource::<BallWhereabouts>()
            .add_systems(Startup, start_first_run)
            .add_systems(
                FixedUpdate,
                (reset_runs, sense).chain().in_set(LoopSystems::Sense),
            )
            // At the end of the tick the run ended in, as a person puts the ball back.
            .add_systems(FixedUpdate, begin_run.in_set(LoopSystems::Record))
            .add_systems(FixedUpdate, actuate.in_set(LoopSystems::Actuate));
        if let Some(sensor) = &self.sensor {
            app.insert_resource(SimSensing(sensor.clone()));
        }
    }
}

/// The first run starts with the ball at the planner's start (where there is a planner).
fn start_first_run(mut board: ResMut<SimBoard>, planner: Option<Res<Planner>>) {
    if let Some(planner) = planner {
        board.0.reset();
        board.0.place_ball(planner.start(), [0.0, 0.0]);
    }
}

/// A new run: the person at the board puts the ball at its start.
fn begin_run(
    mut begun: MessageReader<RunBegun>,
    mut board: ResMut<SimBoard>,
    mut placed: MessageWriter<BallPlaced>,
) {
    if let Some(run) = begun.read().last() {
        board.0.reset();
        board.0.place_ball(run.start, [0.0, 0.0]);
        placed.write(BallPlaced);
    }
}

fn reset_runs(mut resets: MessageReader<ResetRun>, mut board: ResMut<SimBoard>) {
    if resets.read().count() > 0 {
        board.0.reset();
    }
}

fn sense(
    board: Res<SimBoard>,
    sensing: Option<ResMut<SimSensing>>,
    tick: Res<LoopTick>,
    mut measurement: ResMut<BallMeasurement>,
) {
    let Some(mut sensing) = sensing else { return };
    let position = sensing.0.observe(&board.0);
    // The simulated sensor stamps nothing: its latency is for the estimator to identify.
    *measurement = BallMeasurement {
        position,
        tick: tick.0,
        confidence: if position.is_some() { 1.0 } else { 0.0 },
    };
}

fn actuate(
    mut board: ResMut<SimBoard>,
    control: Res<ControlSignal>,
    config: Res<LoopConfig>,
    tick: Res<LoopTick>,
    (mut lost, mut goal): (MessageWriter<BallLost>, MessageWriter<GoalReached>),
    mut whereabouts: ResMut<BallWhereabouts>,
) {
    let before = board.0.status();
    let u = control.u.map(|v| if v.is_finite() { v } else { 0.0 });
    board.0.advance(u, config.period_s());
    let (after, time_s) = (board.0.status(), board.0.time());
    *whereabouts = BallWhereabouts {
        truth: Some(board.0.ball().position),
        lost: after == RunStatus::Lost,
    };
    if before == RunStatus::Rolling {
        match after {
            RunStatus::Lost => {
                lost.write(BallLost {
                    tick: tick.0,
                    time_s,
                });
            }
            RunStatus::GoalReached => {
                goal.write(GoalReached {
                    tick: tick.0,
                    time_s,
                });
            }
            RunStatus::Rolling => {}
        }
    }
}

/// Where no run protocol puts the ball back (an excitation run): a ball that left the plate is
/// put back at its centre, as a person would.
pub fn put_back_at_centre(mut board: ResMut<SimBoard>) {
    if board.0.status() != super::RunStatus::Rolling {
        let s = board.0.level().surface;
        board.0.reset();
        board.0.place_ball([s[0] / 2.0, s[1] / 2.0], [0.0, 0.0]);
    }
}
