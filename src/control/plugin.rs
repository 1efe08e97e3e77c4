//! The Control stage: who plays (a person, the PID, a learner where it is confident, or a
//! scripted teacher for the first runs) turns the state and the target into the `ControlSignal`.
//! Beside LWPR-4, which is told the ball's position, each axis is pushed the way the estimator
//! has found the command acting where the ball is (and by the PID or LQR alone when asked).

use bevy::prelude::*;

use super::learner::{HORIZON_TICKS, sign_map_sign, wanted_velocity};
use super::{Exploration, LqrAxis, Mapping, Pid, PidGains, Teacher};
use crate::learning::Learning;
use crate::level::{ActiveLevel, Level};
use crate::schedule::{LoopConfig, LoopSystems};
use crate::signals::{Actor, BallState, ControlSignal, PlayMode, RunsEnded, Target, WhoPlays};

/// The controller's choice in the Control stage; a real board may override it after this (to
/// hold the board level).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct ChooseControl;

/// Around this gap (metres) between the ball's centre and a hole's edge the command passes from the
/// learner to the traditional controller (see [`HOLE_BLEND_M`];
/// docs/tuning.md#hole_fallback_m-and-hole_blend_m).
const HOLE_FALLBACK_M: f64 = 0.006;
/// Half the width of the band around [`HOLE_FALLBACK_M`] over which the command passes from the
/// traditional controller to the learner in proportion to the gap: at a sharp boundary the two took
/// turns, each answering the other's swing (docs/tuning.md#hole_fallback_m-and-hole_blend_m).
const HOLE_BLEND_M: f64 = 0.003;

/// The controllers and what they did this run.
#[derive(Resource)]
pub struct Controllers {
    pid: [Pid; 2],
    pub gains: PidGains,
    /// The model-based baseline in the PID's place, when chosen.
    lqr: Option<[LqrAxis; 2]>,
    /// Whether the PID or LQR, playing without a learner, follows the estimator's sign map.
    follow_sign_map: bool,
    pub teacher: Option<Teacher>,
    /// Depth (y) of the playing surface, for the teacher.
    depth: f64,
    /// The level's holes (centre, radius): near one the traditional controller plays.
    holes: Vec<([f64; 2], f64)>,
    exploration: Exploration,
    /// Axis-ticks of this run, and how many of them the learner commanded.
    axis_ticks: u32,
    learner_ticks: u32,
}

impl Controllers {
    /// Share of this run's commands that came from the learner.
    pub fn learner_share(&self) -> f64 {
        if self.axis_ticks == 0 {
            0.0
        } else {
            self.learner_ticks as f64 / self.axis_ticks as f64
        }
    }

    /// A new run: the PIDs' integrators and the run's tally start from zero.
    pub fn new_run(&mut self) {
        self.pid = [Pid::default(); 2];
        self.axis_ticks = 0;
        self.learner_ticks = 0;
    }

    /// Another board: its depth (for the teacher) and its holes.
    pub fn set_level(&mut self, level: &Level) {
        self.depth = level.surface[1];
        self.holes = level.hole_circles();
    }

    /// The learner's share of the command with the ball at `position`: 0 within
    /// [`HOLE_FALLBACK_M`] − [`HOLE_BLEND_M`] of a hole's edge, 1 beyond the same plus it, in
    /// proportion between.
    fn learner_weight(&self, position: [f64; 2]) -> f64 {
        let gap = self
            .holes
            .iter()
            .map(|&(c, r)| (position[0] - c[0]).hypot(position[1] - c[1]) - r)
            .fold(f64::INFINITY, f64::min);
        learner_weight_at(gap)
    }
}

/// The Control stage (needs the `ActiveLevel` first, and the `Learning` of the Learn stage).
pub struct ControlPlugin {
    pub gains: PidGains,
    /// An LQR per axis that plays instead of the PID (designed on the estimator's model).
    pub lqr: Option<[LqrAxis; 2]>,
    /// The PID or LQR without a learner pushes each axis the way the estimator's sign map found
    /// the command acting where the ball is, as beside LWPR-4 (false: the paper's, sign-blind).
    pub follow_sign_map: bool,
    /// A scripted teacher that plays the first runs instead of the PID and the learner.
    pub teacher: Option<Teacher>,
    /// Amplitude of the exploration added to the learner's commands, radians (0: none).
    pub exploration: f64,
}

impl Plugin for ControlPlugin {
    fn build(&self, app: &mut App) {
        let level = app
            .world()
            .get_resource::<ActiveLevel>()
            .map(|l| l.0.clone())
            .expect("ControlPlugin needs the ActiveLevel first");
        let mut controllers = Controllers {
            pid: [Pid::default(); 2],
            gains: self.gains,
            lqr: self.lqr,
            follow_sign_map: self.follow_sign_map,
            teacher: self.teacher,
            depth: 0.0,
            holes: Vec::new(),
            exploration: Exploration::new(self.exploration, HORIZON_TICKS as u32, 0x5eed),
            axis_ticks: 0,
            learner_ticks: 0,
        };
        controllers.set_level(&level);
        app.insert_resource(controllers)
            .init_resource::<RunsEnded>()
            .add_systems(
                FixedUpdate,
                control.in_set(LoopSystems::Control).in_set(ChooseControl),
            );
    }
}

#[allow(clippy::too_many_arguments)]
fn control(
    mut controllers: ResMut<Controllers>,
    learning: Res<Learning>,
    runs_ended: Res<RunsEnded>,
    state: Res<BallState>,
    target: Res<Target>,
    config: Res<LoopConfig>,
    who: Option<Res<WhoPlays>>,
    mut signal: ResMut<ControlSignal>,
) {
    let dt = config.period_s();
    let mut gains = controllers.gains;
    let taught = controllers.teacher.filter(|t| t.plays(runs_ended.0));
    if taught.is_some() {
        // The teacher plays as the paper's PID did, without the lag term: with it, its runs taught
        // the learner less in 2b (docs/tuning.md#the-teacher-without-the-lag-term).
        gains.ki_lag = 0.0;
    }
    // Near a hole's edge the traditional controller plays, the learner's share growing with the
    // gap (it learns there all the same): a learner's mistake there ends the run.
    let weight = controllers.learner_weight(state.position);
    let learned = match learning.learner.as_ref() {
        Some(l) if weight > 0.0 => {
            let wanted = wanted_velocity(target.velocity, target.nearest, state.position);
            l.command(state.velocity, state.position, wanted, state.negated)
        }
        _ => [None, None],
    };
    // The traditional controller: the LQR when chosen, else the PID. It plays on its own, under
    // the teacher, and wherever a learner is not confident.
    let (base_u, base_actor) = match controllers.lqr {
        Some(lqr) => {
            let u = [0, 1].map(|i| {
                lqr[i].command(
                    state.position[i] - target.nearest[i],
                    state.velocity[i] - target.velocity[i],
                    state.tilt[i],
                    state.tilt_rate[i],
                    state.tilt_offset[i],
                )
            });
            (u, Actor::Lqr)
        }
        None => {
            let mut u = [0.0; 2];
            for (i, pid) in controllers.pid.iter_mut().enumerate() {
                // Position error toward the path (the look-ahead point sets the direction of the
                // desired velocity), so that the ball moves at the planner's speed rather than
                // chasing the point.
                u[i] = pid.update(
                    &gains,
                    target.nearest[i] - state.position[i],
                    target.velocity[i] - state.velocity[i],
                    dt,
                );
            }
            (u, Actor::Pid)
        }
    };
    controllers.axis_ticks += 2;
    if let Some(teacher) = taught {
        let u = teacher.correct(base_u, state.position, controllers.depth);
        *signal = ControlSignal {
            u,
            actor: Actor::Teacher,
        };
        return;
    }
    match who.map(|w| (w.mode, w.human_u)) {
        Some((PlayMode::Human, u)) => {
            controllers.pid.iter_mut().for_each(Pid::forget_lag);
            *signal = ControlSignal {
                u: u.map(|v| v.clamp(-gains.limit, gains.limit)),
                actor: Actor::Human,
            };
            return;
        }
        Some((PlayMode::Pid, _)) => {
            *signal = ControlSignal {
                u: base_u,
                actor: base_actor,
            };
            return;
        }
        Some((PlayMode::Learner(_), _)) | None => {}
    }
    let dither = controllers.exploration.offsets();
    // Beside LWPR-4 the PID pushes each axis the way the estimator has found the command acting
    // where the ball is, as LWPR-4's own command does (`Mapping::sign`; the learner learns the
    // command as it acts: see `learning::plugin`). Beside LWPR-2, which is not told the position,
    // and alone, the PID and LQR are the paper's and know no sign, unless asked to follow the map
    // (`--follow-sign-map`): a traditional controller given what the estimator knows
    // (docs/tuning.md#which-mapping-follows-the-sign-map).
    let sign = match learning.learner.as_ref() {
        Some(l) => l.mapping.sign(state.negated),
        None if controllers.follow_sign_map => sign_map_sign(state.negated),
        None => [1.0; 2],
    };
    let base_u = [0, 1].map(|i| sign[i] * base_u[i]);
    let u = [0, 1].map(|i| {
        learned[i].map_or(base_u[i], |v| {
            let v = (v + dither[i]).clamp(-gains.limit, gains.limit);
            weight * v + (1.0 - weight) * base_u[i]
        })
    });
    for (pid, learned) in controllers.pid.iter_mut().zip(learned) {
        // The lag term stays while the PID has a share of the command.
        if learned.is_some() && weight >= 1.0 {
            pid.forget_lag();
        }
    }
    // An axis counts as the learner's where it has the larger share.
    let by_learner = learned
        .iter()
        .filter(|c| c.is_some() && weight >= 0.5)
        .count() as u32;
    controllers.learner_ticks += by_learner;
    let actor = match (by_learner, learning.learner.as_ref().map(|l| l.mapping)) {
        (2, Some(Mapping::Lwpr2)) => Actor::Lwpr2,
        (2, Some(Mapping::Lwpr4)) => Actor::Lwpr4,
        _ => base_actor,
    };
    *signal = ControlSignal { u, actor };
}

/// The learner's share of the command at `gap` metres from the nearest hole's edge.
fn learner_weight_at(gap: f64) -> f64 {
    ((gap - (HOLE_FALLBACK_M - HOLE_BLEND_M)) / (2.0 * HOLE_BLEND_M)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_learner_takes_over_gradually_away_from_a_hole() {
        assert_eq!(learner_weight_at(0.0), 0.0);
        assert_eq!(learner_weight_at(HOLE_FALLBACK_M - HOLE_BLEND_M), 0.0);
        assert!((learner_weight_at(HOLE_FALLBACK_M) - 0.5).abs() < 1e-12);
        assert_eq!(learner_weight_at(HOLE_FALLBACK_M + HOLE_BLEND_M), 1.0);
        assert_eq!(learner_weight_at(f64::INFINITY), 1.0);
        let a = learner_weight_at(0.005);
        let b = learner_weight_at(0.007);
        assert!(0.0 < a && a < b && b < 1.0);
    }

    /// Where the estimator found the outer command acting negated, the PID standing in for
    /// LWPR-4 (no data yet) pushes that axis the other way; beside LWPR-2, which is not told
    /// the position, and alone, it pushes as the paper's PID, unless alone and asked to follow
    /// the map.
    #[test]
    fn only_beside_lwpr4_or_when_asked_the_pid_follows_the_estimators_sign() {
        use bevy::ecs::system::RunSystemOnce;
        let outer_u_with = |learner: Option<Mapping>, negated: [bool; 2], follow: bool| {
            let mut world = World::new();
            world.insert_resource(Controllers {
                pid: [Pid::default(); 2],
                gains: PidGains::default(),
                lqr: None,
                follow_sign_map: follow,
                teacher: None,
                depth: 0.231,
                holes: Vec::new(),
                exploration: Exploration::new(0.0, HORIZON_TICKS as u32, 1),
                axis_ticks: 0,
                learner_ticks: 0,
            });
            world.insert_resource(Learning::new(learner.map(crate::control::Learner::new)));
            world.insert_resource(RunsEnded::default());
            world.insert_resource(BallState {
                position: [0.1, 0.05],
                negated,
                ..default()
            });
            world.insert_resource(Target {
                nearest: [0.11, 0.05],
                velocity: [0.05, 0.0],
                ..default()
            });
            world.insert_resource(LoopConfig::default());
            world.insert_resource(ControlSignal::default());
            world.run_system_once(control).unwrap();
            world.resource::<ControlSignal>().u[0]
        };
        let outer_u = |learner, negated| outer_u_with(learner, negated, false);
        let plain = outer_u(None, [false; 2]);
        assert!(plain > 0.0, "{plain}");
        assert_eq!(outer_u(None, [true, false]), plain);
        assert_eq!(outer_u(Some(Mapping::Lwpr2), [true, false]), plain);
        assert_eq!(outer_u(Some(Mapping::Lwpr4), [false; 2]), plain);
        assert_eq!(outer_u(Some(Mapping::Lwpr4), [true, false]), -plain);
        assert_eq!(outer_u_with(None, [false; 2], true), plain);
        assert_eq!(outer_u_with(None, [true, false], true), -plain);
        assert_eq!(
            outer_u_with(Some(Mapping::Lwpr2), [true, false], true),
            plain
        );
    }
}
