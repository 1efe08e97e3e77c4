//! The session as the player sees it: who played each run, falls, the best time per level
//! (kept on disk), the PID's level on this board (measured headless in the background), and
//! switching to another level.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use bevy::prelude::*;

use crate::StepTicks;
use crate::level::{Level, find_level};
use crate::runs::{Outcome, RunLog, RunSetup, runs_app};
use crate::schedule::LoopSystems;
use crate::signals::{Actor, ControlSignal};
use crate::sim::SimBoard;

/// Runs the background measurement of the PID plays.
const PID_REFERENCE_RUNS: usize = 10;

/// Commands per actor in the current run, to tell who played it.
#[derive(Debug, Default, Clone)]
pub struct ActorTally(std::collections::HashMap<Actor, u32>);

impl ActorTally {
    pub fn count(&mut self, actor: Actor) {
        *self.0.entry(actor).or_default() += 1;
    }

    /// Who gave most of the run's commands, and whether they gave all of them; starts the next.
    pub fn close_run(&mut self) -> (Actor, bool) {
        let total: u32 = self.0.values().sum();
        let (actor, most) = self
            .0
            .iter()
            .max_by_key(|(_, n)| **n)
            .map_or((Actor::Nobody, 0), |(a, n)| (*a, *n));
        self.0.clear();
        (actor, most == total)
    }

    pub fn clear(&mut self) {
        self.0.clear();
    }
}

/// How the PID's reference runs are set up: the session's board, sensing and estimator.
#[derive(Resource, Default, Clone)]
pub struct PidReference(pub RunSetup);

#[derive(Resource, Default)]
pub struct Session {
    /// Who gave most of the commands in each run of the log.
    pub run_actors: Vec<Actor>,
    tally: ActorTally,
    pub falls: usize,
    pub best: BestTimes,
    /// Mean RMSOE of the PID's finished runs on this level, once measured.
    pub pid_level: Arc<Mutex<Option<f64>>>,
    /// A level to switch to, and what went wrong with the last request.
    pub pending_level: Option<String>,
    pub level_error: Option<String>,
}

/// Best finishing time of a person per level, in seconds.
#[derive(Default, Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BestTimes(pub BTreeMap<String, f64>);

impl BestTimes {
    /// `$XDG_DATA_HOME/labyrinth/best_times.ron`, else under `~/.local/share`.
    pub fn path() -> Option<PathBuf> {
        let base = std::env::var_os("XDG_DATA_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
        Some(base.join("labyrinth").join("best_times.ron"))
    }

    /// The saved times; a missing or unreadable file is an empty table (with a warning).
    pub fn load() -> BestTimes {
        let Some(path) = Self::path() else {
            return BestTimes::default();
        };
        match std::fs::read_to_string(&path) {
            Ok(text) => ron::from_str(&text).unwrap_or_else(|e| {
                warn!(
                    "{}: not a best-times file ({e}); starting afresh",
                    path.display()
                );
                BestTimes::default()
            }),
            Err(_) => BestTimes::default(),
        }
    }

    /// Records a finishing time; true when it is a new best (and then it is saved).
    pub fn offer(&mut self, level: &str, seconds: f64) -> bool {
        if self.0.get(level).is_some_and(|&b| b <= seconds) {
            return false;
        }
        self.0.insert(level.to_string(), seconds);
        if let Some(path) = Self::path() {
            let saved = path
                .parent()
                .map_or(Ok(()), std::fs::create_dir_all)
                .and_then(|_| {
                    let text = ron::to_string(self).unwrap_or_default();
                    crate::ron_file::write_atomic(&path, text.as_bytes())
                });
            if let Err(e) = saved {
                warn!("could not save the best times to {}: {e}", path.display());
            }
        }
        true
    }
}

pub fn plugin(app: &mut App) {
    app.init_resource::<PidReference>()
        .insert_resource(Session {
            best: BestTimes::load(),
            ..default()
        })
        .add_systems(Startup, measure_pid_level)
        .add_systems(
            FixedUpdate,
            (
                count_actor.in_set(LoopSystems::Score),
                close_runs.in_set(LoopSystems::Record),
            ),
        )
        .add_systems(Update, switch_level);
}

fn count_actor(signal: Res<ControlSignal>, mut session: ResMut<Session>) {
    session.tally.count(signal.actor);
}

fn close_runs(log: Res<RunLog>, board: Res<SimBoard>, mut session: ResMut<Session>) {
    let session = &mut *session;
    while session.run_actors.len() < log.runs.len() {
        let run = &log.runs[session.run_actors.len()];
        let (actor, alone) = session.tally.close_run();
        session.run_actors.push(actor);
        if run.score.outcome == Outcome::Lost {
            session.falls += 1;
        }
        // A best time is a person's run from start to goal without help.
        if actor == Actor::Human && alone && run.score.outcome == Outcome::Finished {
            let level = board.0.level().name.clone();
            if session.best.offer(&level, run.score.duration_s) {
                info!("new best time on {level}: {:.2} s", run.score.duration_s);
            }
        }
    }
}

/// The PID's level on `level`, from a few headless runs on another thread.
fn measure(level: Level, into: Arc<Mutex<Option<f64>>>, setup: RunSetup) {
    std::thread::spawn(move || {
        let Ok(mut app) = runs_app(&level, setup) else {
            return;
        };
        let mut guard = 0;
        while app.world().resource::<RunLog>().runs.len() < PID_REFERENCE_RUNS && guard < 2000 {
            app.step_ticks(250);
            guard += 1;
        }
        let runs = &app.world().resource::<RunLog>().runs;
        let finished: Vec<f64> = runs
            .iter()
            .filter(|r| r.score.outcome == Outcome::Finished)
            .map(|r| r.score.rmsoe_mm)
            .collect();
        if !finished.is_empty()
            && let Ok(mut slot) = into.lock()
        {
            *slot = Some(finished.iter().sum::<f64>() / finished.len() as f64);
        }
    });
}

fn measure_pid_level(board: Res<SimBoard>, session: Res<Session>, reference: Res<PidReference>) {
    measure(
        board.0.level().clone(),
        session.pid_level.clone(),
        reference.0.clone(),
    );
}

/// Applies a requested level change: the loop's side (`runs::switch_level`), then the scene.
fn switch_level(mut commands: Commands, mut session: ResMut<Session>) {
    let Some(name) = session.pending_level.take() else {
        return;
    };
    let level = match find_level(&name) {
        Ok(l) => l,
        Err(e) => {
            session.level_error = Some(e.to_string());
            return;
        }
    };
    commands.queue(move |world: &mut World| {
        if let Err(e) = crate::runs::switch_level(world, &level) {
            world.resource_mut::<Session>().level_error = Some(format!("{}: {e}", level.name));
            return;
        }
        let mut scene = world.query_filtered::<Entity, With<super::scene::LevelScene>>();
        let old: Vec<Entity> = scene.iter(world).collect();
        for e in old {
            world.despawn(e);
        }
        let mut session = world.resource_mut::<Session>();
        session.level_error = None;
        session.run_actors.clear();
        session.tally.clear();
        session.falls = 0;
        session.pid_level = Arc::new(Mutex::new(None));
        let slot = session.pid_level.clone();
        let reference = world.resource::<PidReference>().0.clone();
        measure(level, slot, reference);
        let _ = world.run_system_cached(super::scene::spawn_level);
    });
}
