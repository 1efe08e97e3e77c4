//! The recorder: after each tick's run scoring, one row of what the loop saw and did goes to the
//! writer thread.

use bevy::prelude::*;

use super::format::{Event, Record};
use super::write::RecordingWriter;
use crate::planning::Direction;
use crate::planning::Planner;
use crate::runs::{Outcome, RunLog};
use crate::schedule::{LoopConfig, LoopSystems, LoopTick};
use crate::signals::{BallMeasurement, BallState, ControlSignal, Target};

/// The recording in progress.
#[derive(Resource)]
pub struct Recorder {
    pub writer: RecordingWriter,
    run: u32,
    direction: Direction,
    starting: bool,
    /// Runs to record; the ticks after the last of them are not written.
    pub max_runs: Option<u32>,
}

impl Recorder {
    /// Records from the next tick on; `first_run` is the run in progress.
    pub fn starting_at(writer: RecordingWriter, first_run: u32) -> Recorder {
        Recorder {
            run: first_run,
            ..Recorder::new(writer)
        }
    }

    pub fn new(writer: RecordingWriter) -> Recorder {
        Recorder {
            writer,
            run: 0,
            direction: Direction::Forward,
            starting: true,
            max_runs: None,
        }
    }
}

/// Records every tick into the given writer.
pub struct RecordPlugin {
    writer: std::sync::Mutex<Option<RecordingWriter>>,
}

impl RecordPlugin {
    pub fn new(writer: RecordingWriter) -> RecordPlugin {
        RecordPlugin {
            writer: std::sync::Mutex::new(Some(writer)),
        }
    }
}

impl Plugin for RecordPlugin {
    fn build(&self, app: &mut App) {
        let writer = self
            .writer
            .lock()
            .ok()
            .and_then(|mut w| w.take())
            .expect("a RecordPlugin is added once");
        app.insert_resource(Recorder::new(writer));
        add_recorder_system(app);
    }
}

/// The recording system alone: it records while a [`Recorder`] resource exists (the game
/// inserts and removes one to start and stop recording).
pub fn add_recorder_system(app: &mut App) {
    app.add_systems(
        FixedUpdate,
        record
            .run_if(resource_exists::<Recorder>)
            .in_set(LoopSystems::Record),
    );
}

/// What the loop published this tick, as a row records it.
#[derive(bevy::ecs::system::SystemParam)]
struct Published<'w> {
    measurement: Res<'w, BallMeasurement>,
    state: Res<'w, BallState>,
    target: Res<'w, Target>,
    signal: Res<'w, ControlSignal>,
}

fn record(
    mut recorder: ResMut<Recorder>,
    (tick, config): (Res<LoopTick>, Res<LoopConfig>),
    published: Published,
    log: Option<Res<RunLog>>,
    planner: Option<Res<Planner>>,
) {
    let Published {
        measurement,
        state,
        target,
        signal,
    } = published;
    if recorder.max_runs.is_some_and(|m| recorder.run >= m) {
        return;
    }
    let mut events = Vec::new();
    if recorder.starting {
        events.push(Event::RunStart);
        recorder.starting = false;
        if let Some(p) = &planner {
            recorder.direction = p.direction;
        }
    }
    let ended: &[crate::runs::RunRecord] = log
        .as_ref()
        .map_or(&[], |l| l.runs.get(recorder.run as usize..).unwrap_or(&[]));
    for r in ended {
        match r.score.outcome {
            Outcome::Lost => events.push(Event::Fall),
            Outcome::Finished => events.push(Event::Goal),
            Outcome::TimedOut | Outcome::OffPath => {}
        }
        events.push(Event::RunEnd {
            outcome: r.score.outcome,
            rmsoe_mm: r.score.rmsoe_mm,
            duration_s: r.score.duration_s,
        });
    }
    let row = Record {
        tick: tick.0,
        time_s: tick.0 as f64 * config.period_s(),
        run: recorder.run,
        direction: recorder.direction,
        measured: measurement.position,
        position: state.position,
        velocity: state.velocity,
        tilt: state.tilt,
        stale: state.stale,
        negated: state.negated,
        target: target.point,
        nearest: target.nearest,
        desired_velocity: target.velocity,
        u: signal.u,
        actor: signal.actor,
        events,
    };
    recorder.writer.write(&row);
    if !ended.is_empty() {
        recorder.run += ended.len() as u32;
        recorder.starting = true;
    }
}
