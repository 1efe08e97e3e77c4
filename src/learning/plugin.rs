//! The Learn stage: after every tick, whoever acted, the learners are trained on the state and
//! command of `HORIZON_TICKS` ago and the velocity now (a command shows in the velocity only
//! after the servo's lag and the sensing latency). Each learner is given the command as sent
//! with the estimator's finding of where it acts negated (`BallState::negated`), and learns it
//! as its `Learner::signs` say: following the sign map, as it acted (a board reversed in one
//! region, 2b, is then one mapping to learn, not two that wide fields average away), or as sent.

use std::collections::VecDeque;

use bevy::prelude::*;

use crate::control::Learner;
use crate::schedule::LoopSystems;
use crate::signals::{BallState, ControlSignal, LearnerPart, RunBegun};

#[derive(Debug, Clone, Copy)]
struct Tick {
    velocity: [f64; 2],
    position: [f64; 2],
    u: [f64; 2],
    negated: [bool; 2],
}

/// The learners of the session.
#[derive(Resource)]
pub struct Learning {
    /// The learner that acts (where confident) when a learner plays.
    pub learner: Option<Learner>,
    /// Learners that learn from every tick too, without acting (the game keeps one per mapping
    /// so that any can be handed the board).
    pub others: Vec<Learner>,
    /// Velocity, position, command as sent and the estimator's negated axes of the last ticks,
    /// to learn from once their result is seen.
    previous: VecDeque<Tick>,
}

impl Learning {
    pub fn new(learner: Option<Learner>) -> Learning {
        Learning {
            learner,
            others: Vec::new(),
            previous: VecDeque::new(),
        }
    }

    /// A new run: the last ticks of the old one say nothing about the next.
    pub fn new_run(&mut self) {
        self.previous.clear();
    }

    /// Every learner started afresh with its own settings (a new board: the position fields
    /// belong to the old one).
    pub fn restart_learners(&mut self) {
        for l in self.learner.iter_mut().chain(self.others.iter_mut()) {
            *l = Learner::with_config(l.mapping, l.config).with_signs(l.signs);
        }
    }

    /// Learns from one tick's estimate and command.
    fn learn(&mut self, state: &BallState, signal: &ControlSignal) {
        if self.learner.is_none() && self.others.is_empty() {
            return;
        }
        if state.stale {
            self.previous.clear();
            return;
        }
        let n = self.previous.len();
        let mut keep = 0;
        for learner in self.learner.iter_mut().chain(&mut self.others) {
            // Each learns from the tick its own horizon ago.
            let horizon = learner.config.horizon_ticks;
            keep = keep.max(horizon);
            if horizon == 0 || n < horizon {
                continue;
            }
            let then = self.previous[n - horizon];
            // LWPR checks its inputs: a non-finite estimate is refused, never learned.
            let _ = learner.learn(
                then.velocity,
                then.position,
                then.u,
                then.negated,
                state.velocity,
            );
        }
        self.previous.push_back(Tick {
            velocity: state.velocity,
            position: state.position,
            u: signal.u,
            negated: state.negated,
        });
        while self.previous.len() > keep {
            self.previous.pop_front();
        }
    }
}

/// The Learn stage with the session's learner (fresh or pretrained; none: nothing to learn).
pub struct LearningPlugin {
    pub learner: Option<Learner>,
}

impl Plugin for LearningPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Learning::new(self.learner.clone()))
            .init_resource::<LearnerPart>()
            .add_message::<RunBegun>()
            .add_systems(FixedUpdate, learn.in_set(LoopSystems::Learn))
            .add_systems(FixedUpdate, new_run.in_set(LoopSystems::Record));
    }
}

fn learn(
    mut learning: ResMut<Learning>,
    state: Res<BallState>,
    signal: Res<ControlSignal>,
    mut part: ResMut<LearnerPart>,
) {
    learning.learn(&state, &signal);
    part.receptive_fields = learning
        .learner
        .as_ref()
        .map_or(0, |l| l.receptive_fields());
}

/// A new run: no transition spans the jump to its start.
fn new_run(mut begun: MessageReader<RunBegun>, mut learning: ResMut<Learning>) {
    if begun.read().count() > 0 {
        learning.new_run();
    }
}
