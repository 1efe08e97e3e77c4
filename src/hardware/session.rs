//! A session on the real board, around the loop: a line per ended run and one whenever the
//! board starts or stops being held level, the end after `--seconds` (or when a folder of frames
//! has played), and at the end the board levelled, the threads stopped, the recording closed and
//! the learner saved. Lines go where the caller's [`Say`] sends them.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use bevy::prelude::*;

use super::{CameraInput, HardwareStatus, Hold, ServoOutput};
use crate::record::{RecordError, Recorder};
use crate::ron_file::FileError;
use crate::runs::{Outcome as RunOutcome, RunLog};
use crate::schedule::{LoopConfig, LoopTick};

/// Where a session's lines go: `out` the runs' lines, `err` what happens to the board.
#[derive(Resource, Clone, Copy)]
pub struct Say {
    pub out: fn(&str),
    pub err: fn(&str),
}

/// How a session ends.
#[derive(Debug, Clone, Default)]
pub struct SessionEnd {
    /// Stop after this many seconds of the loop (`None`: until Ctrl-C or the window closes).
    pub seconds: Option<f64>,
    /// Headless: nothing more will happen once a folder of frames has played.
    pub exit_when_frames_end: bool,
    /// Fault injection for the safety path's tests: panic after this many loop ticks.
    pub panic_after_ticks: Option<u64>,
    /// Save the learner here at the end.
    pub save_model: Option<PathBuf>,
}

/// The end of a session as it went (set when the app exits).
pub type Outcome = Arc<Mutex<Option<Result<(), String>>>>;

/// What could not be finished at the end.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Recording(#[from] RecordError),
    #[error(transparent)]
    Learner(#[from] FileError),
}

/// Adds the session's reporting and ending to a real board's app; the returned outcome holds
/// the end's result once the app has exited.
pub fn add_session(app: &mut App, end: SessionEnd, say: Say) -> Outcome {
    let outcome = Outcome::default();
    app.insert_resource(say)
        .insert_resource(Stop {
            seconds: end.seconds,
            exit_when_frames_end: end.exit_when_frames_end,
            panic_after_ticks: end.panic_after_ticks,
        })
        .insert_resource(Finish {
            save_model: end.save_model,
            outcome: outcome.clone(),
        })
        .init_resource::<Reported>()
        .add_systems(Update, (report, stop_when_done))
        .add_systems(Last, finish_on_exit);
    outcome
}

/// What to do when the app exits, and how it went.
#[derive(Resource)]
struct Finish {
    save_model: Option<PathBuf>,
    outcome: Outcome,
}

/// In the update that asks to exit: the end of the session, while the app still has its world
/// (the window's runner never hands it back).
fn finish_on_exit(world: &mut World) {
    if world.resource::<Messages<AppExit>>().is_empty() {
        return;
    }
    let Some(plan) = world.remove_resource::<Finish>() else {
        return;
    };
    let result = finish(world, plan.save_model.as_deref()).map_err(|e| e.to_string());
    if let Ok(mut o) = plan.outcome.lock() {
        *o = Some(result);
    }
}

/// Levels the board, stops the threads, closes the recording, saves the learner, and ends the
/// runs' lines with how many finished.
fn finish(world: &mut World, save_model: Option<&std::path::Path>) -> Result<(), SessionError> {
    let say = *world.resource::<Say>();
    let runs = &world.resource::<RunLog>().runs;
    let finished = runs
        .iter()
        .filter(|r| r.score.outcome == RunOutcome::Finished)
        .count();
    (say.out)(&format!("finished {finished} of {} runs", runs.len()));
    if let Some(mut out) = world.remove_resource::<ServoOutput>()
        && let Some(mut link) = out.0.take()
    {
        link.shutdown();
        let s = link.status();
        (say.err)(&format!(
            "servos: neutral on exit; {} commands sent, {} write errors, {} reconnects",
            s.sent,
            s.write_errors,
            s.opens.saturating_sub(1)
        ));
    }
    if let Some(camera) = world.remove_resource::<CameraInput>() {
        let s = camera.0.status();
        let ages = world.resource::<HardwareStatus>().frame_ages;
        let age = ages.mean_s().map_or(String::new(), |mean| {
            format!(
                "; frames {:.0} ms old on average when used (at most {:.0}; {} of {} timestamped \
                 by the camera)",
                mean * 1e3,
                ages.max_s * 1e3,
                ages.timestamped,
                ages.frames
            )
        });
        (say.err)(&format!(
            "camera: {} frames, {} decode errors, {} reopens{age}",
            s.frames,
            s.decode_errors,
            s.opens.saturating_sub(1)
        ));
    }
    if let Some(recorder) = world.remove_resource::<Recorder>() {
        let path = recorder.writer.path().to_path_buf();
        let rows = recorder.writer.finish()?;
        (say.err)(&format!("recorded {rows} ticks to {}", path.display()));
    }
    if let Some(path) = save_model
        && let Some(learner) = &world.resource::<crate::learning::Learning>().learner
    {
        learner.save(path)?;
        (say.err)(&format!("saved the learner to {}", path.display()));
    }
    Ok(())
}

#[derive(Resource)]
struct Stop {
    seconds: Option<f64>,
    /// Headless: nothing more will happen once a folder of frames has played.
    exit_when_frames_end: bool,
    panic_after_ticks: Option<u64>,
}

#[derive(Resource, Default)]
struct Reported {
    runs: usize,
    hold: Option<Hold>,
    servo_errors: u32,
}

/// A line per ended run, and one whenever the board starts or stops being held level.
fn report(
    say: Res<Say>,
    log: Res<RunLog>,
    status: Res<HardwareStatus>,
    mut reported: ResMut<Reported>,
) {
    for r in &log.runs[reported.runs.min(log.runs.len())..] {
        (say.out)(&r.line(reported.runs + 1));
        reported.runs += 1;
    }
    if reported.hold != status.hold {
        match status.hold {
            Some(why) => (say.err)(&format!("holding the board level: {why}")),
            None => (say.err)("playing"),
        }
        reported.hold = status.hold;
    }
    if let Some(s) = &status.servos
        && s.write_errors > reported.servo_errors
    {
        reported.servo_errors = s.write_errors;
        (say.err)(&format!(
            "servo controller: {}; reconnecting",
            s.last_error.as_deref().unwrap_or("error")
        ));
    }
}

fn stop_when_done(
    say: Res<Say>,
    stop: Res<Stop>,
    tick: Res<LoopTick>,
    config: Res<LoopConfig>,
    status: Res<HardwareStatus>,
    mut exit: MessageWriter<AppExit>,
) {
    if stop.panic_after_ticks.is_some_and(|n| tick.0 >= n) {
        panic!("--panic-after-ticks {} reached", tick.0);
    }
    let timed_out = stop
        .seconds
        .is_some_and(|s| tick.0 as f64 * config.period_s() >= s);
    let ended = status.camera.ended && stop.exit_when_frames_end;
    if timed_out || ended {
        if ended {
            (say.err)("the camera's frames have ended");
        }
        exit.write(AppExit::Success);
    }
}
