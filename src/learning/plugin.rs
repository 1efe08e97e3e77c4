//! The Learn stage: after every tick, whoever acted, the learners are trained on the state and
//! command of `HORIZON_TICKS` ago and the velocity now (a command shows in the velocity only
//! after the servo's lag and the sensing latency). The command is learned as it acts: negated
//! where the estimator has found it acting negated (`BallState::negated`), so that a board
//! reversed in one region (2b) is one mapping to learn, not two that wide fields average away.

use std::collections::VecDeque;

use bevy::prelude::*;

use crate::control::Learner;
use crate::control::learner::HORIZON_TICKS;
use crate::schedule::LoopSystems;
use crate::signals::{BallState, ControlSignal, as_acting};

/// The learners of the session.
#[derive(Resource)]
pub struct Learning {
    /// The learner that acts (where confident) when a learner plays.
    pub learner: Option<Learner>,
    /// Learners that learn from every tick too, without acting (the game keeps one per mapping
    /// so that any can be handed the board).
    pub others: Vec<Learner>,
    /// Velocity, position and command of the last ticks, the command as it acted (the sign
    /// the estimator found for it there applied), to learn from once their result is seen.
    previous: VecDeque<([f64; 2], [f64; 2], [f64; 2])>,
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
            *l = Learner::with_config(l.mapping, l.config);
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
        if self.previous.len() >= HORIZON_TICKS
            && let Some(&(v, p, u)) = self.previous.front()
        {
            for learner in self.learner.iter_mut().chain(&mut self.others) {
                // LWPR checks its inputs: a non-finite estimate is refused, never learned.
                let _ = learner.learn(v, p, u, state.velocity);
            }
        }
        let acting = as_acting(signal.u, state.negated);
        self.previous
            .push_back((state.velocity, state.position, acting));
        while self.previous.len() > HORIZON_TICKS {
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
            .add_systems(FixedUpdate, learn.in_set(LoopSystems::Learn));
    }
}

fn learn(mut learning: ResMut<Learning>, state: Res<BallState>, signal: Res<ControlSignal>) {
    learning.learn(&state, &signal);
}
