//! The Control stage's decision, plain Rust: who plays this tick (a person, the teacher, the
//! PID or LQR, a learner where it is confident) and the command, from the state and the target.
//! Beside LWPR-4, which is told the ball's position, each axis is pushed the way the estimator
//! has found the command acting where the ball is (and by the PID or LQR alone when asked).

use std::collections::VecDeque;

use bevy::prelude::Resource;

use super::policy::Signs;
use super::{
    Exploration, Learner, LqrAxis, Mapping, PaperPid, PaperPidGains, Pid, PidGains, Teacher,
    TeacherRun,
};
use crate::level::Level;
use crate::signals::{Actor, BallState, ControlSignal, PlayMode, Target};

/// What the Control stage is given: the gains, the LQR when it plays in the PID's place, the
/// signs of the traditional controller alone, a teacher for the first runs, the exploration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSetup {
    pub gains: PidGains,
    /// An LQR per axis in the PID's place (designed on the estimator's model).
    pub lqr: Option<[LqrAxis; 2]>,
    /// The paper's PID in our PID's place, with these gains.
    pub paper_pid: Option<PaperPidGains>,
    /// Whether the traditional controller follows the estimator's sign map where no learner
    /// plays (beside a learner it follows the learner's [`Learner::signs`]).
    pub signs: Signs,
    /// A scripted teacher that plays the first runs instead of the PID and the learner.
    pub teacher: Option<Teacher>,
    /// Amplitude of the exploration added to the learner's commands, radians (0: none).
    pub exploration: f64,
    /// Ticks each exploration offset is held (the learner's horizon).
    pub exploration_hold_ticks: u32,
    /// Where near a hole the traditional controller takes the command from the learner.
    pub hole: HoleHandover,
}

/// Near a hole's edge the traditional controller plays: the learner's share of the command
/// grows from 0 at `fallback_m − blend_m` from the edge to 1 at `fallback_m + blend_m`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoleHandover {
    pub fallback_m: f64,
    pub blend_m: f64,
}

impl Default for HoleHandover {
    fn default() -> Self {
        HoleHandover {
            fallback_m: HOLE_FALLBACK_M,
            blend_m: HOLE_BLEND_M,
        }
    }
}

impl HoleHandover {
    /// The learner's share of the command at `gap` metres from the nearest hole's edge.
    pub fn learner_weight(&self, gap: f64) -> f64 {
        if self.blend_m <= 0.0 {
            return if gap >= self.fallback_m { 1.0 } else { 0.0 };
        }
        ((gap - (self.fallback_m - self.blend_m)) / (2.0 * self.blend_m)).clamp(0.0, 1.0)
    }

    /// What no hand-over can be, named by its entry.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [("fallback_m", self.fallback_m), ("blend_m", self.blend_m)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} is {v}; it must be a number at least 0"));
            }
        }
        Ok(())
    }
}

/// What the decision of one tick reads besides the controllers.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    pub learner: Option<&'a Learner>,
    /// Runs ended so far (the teacher plays the first ones).
    pub runs_ended: usize,
    pub state: &'a BallState,
    pub target: &'a Target,
    /// The loop's period, seconds.
    pub dt: f64,
    /// Who the person at the board chose, and their command; `None` without a person.
    pub who: Option<(PlayMode, [f64; 2])>,
}

/// Around this gap (metres) between the ball's centre and a hole's edge the command passes from the
/// learner to the traditional controller (see [`HOLE_BLEND_M`];
/// docs/tuning.md#hole_fallback_m-and-hole_blend_m).
const HOLE_FALLBACK_M: f64 = 0.006;
/// Half the width of the band around [`HOLE_FALLBACK_M`] over which the command passes from the
/// traditional controller to the learner in proportion to the gap: at a sharp boundary the two took
/// turns, each answering the other's swing (docs/tuning.md#hole_fallback_m-and-hole_blend_m).
const HOLE_BLEND_M: f64 = 0.003;

/// The controllers and what they did this run.
#[derive(Resource, Debug, Clone)]
pub struct Controllers {
    pid: [Pid; 2],
    pub gains: PidGains,
    /// The model-based baseline in the PID's place, when chosen.
    lqr: Option<[LqrAxis; 2]>,
    /// The paper's PID in our PID's place, when chosen: its gains and its axes.
    paper_pid: Option<(PaperPidGains, [PaperPid; 2])>,
    /// Whether the PID or LQR follows the sign map when it plays without a learner.
    signs: Signs,
    pub teacher: Option<Teacher>,
    /// The run the teacher's style was drawn for, and the style.
    teacher_style: Option<(usize, TeacherRun)>,
    /// The ball's positions of the teacher's last ticks, oldest first (a late teacher judges by
    /// an old one).
    teacher_seen: VecDeque<[f64; 2]>,
    /// Depth (y) of the playing surface, for the teacher.
    depth: f64,
    /// The level's holes (centre, radius): near one the traditional controller plays.
    holes: Vec<([f64; 2], f64)>,
    hole: HoleHandover,
    exploration: Exploration,
    /// Axis-ticks of this run, and how many of them the learner commanded.
    axis_ticks: u32,
    learner_ticks: u32,
}

impl Controllers {
    /// The controllers for `level`, none of them having played yet.
    pub fn new(setup: &ControlSetup, level: &Level) -> Controllers {
        let mut controllers = Controllers {
            pid: [Pid::default(); 2],
            gains: setup.gains,
            lqr: setup.lqr,
            paper_pid: setup.paper_pid.map(|g| (g, [PaperPid::default(); 2])),
            signs: setup.signs,
            teacher: setup.teacher,
            teacher_style: None,
            teacher_seen: VecDeque::new(),
            depth: 0.0,
            holes: Vec::new(),
            hole: setup.hole,
            exploration: Exploration::new(setup.exploration, setup.exploration_hold_ticks, 0x5eed),
            axis_ticks: 0,
            learner_ticks: 0,
        };
        controllers.set_level(level);
        controllers
    }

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
        if let Some((_, axes)) = &mut self.paper_pid {
            *axes = [PaperPid::default(); 2];
        }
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
        self.hole.learner_weight(gap)
    }
}

impl Controllers {
    /// This tick's command and who gave it.
    pub fn decide(&mut self, tick: &Tick) -> ControlSignal {
        let state = tick.state;
        let mut gains = self.gains;
        let taught = self.teacher.filter(|t| t.plays(tick.runs_ended));
        if taught.is_some() {
            // The teacher plays as the paper's PID did, without the lag term: with it, its runs
            // taught the learner less in 2b (docs/tuning.md#the-teacher-without-the-lag-term).
            gains.ki_lag = 0.0;
        }
        // Near a hole's edge the traditional controller plays, the learner's share growing with
        // the gap (it learns there all the same): a learner's mistake there ends the run.
        let weight = self.learner_weight(state.position);
        let learned = match tick.learner {
            Some(l) if weight > 0.0 => {
                let t = tick.target;
                let wanted = l
                    .config
                    .wanted_velocity(t.velocity, t.nearest, state.position);
                l.command(state.velocity, state.position, wanted, state.negated)
            }
            _ => [None, None],
        };
        let (base_u, base_actor) = self.traditional(&gains, state, tick.target, tick.dt);
        self.axis_ticks += 2;
        if let Some(teacher) = taught {
            let run = tick.runs_ended;
            let style = match self.teacher_style {
                Some((r, style)) if r == run => style,
                _ => {
                    let style = teacher.run(run);
                    self.teacher_style = Some((run, style));
                    self.teacher_seen.clear();
                    style
                }
            };
            self.teacher_seen.push_back(state.position);
            let late = (style.late_s / tick.dt.max(1e-6)).round() as usize;
            while self.teacher_seen.len() > late + 1 {
                self.teacher_seen.pop_front();
            }
            let judged = *self.teacher_seen.front().expect("pushed");
            let u = teacher.correct(base_u, judged, self.depth, &style);
            return ControlSignal {
                u: u.map(|v| v.clamp(-gains.limit, gains.limit)),
                actor: Actor::Teacher,
            };
        }
        match tick.who {
            Some((PlayMode::Human, u)) => {
                self.pid.iter_mut().for_each(Pid::forget_lag);
                return ControlSignal {
                    u: u.map(|v| v.clamp(-gains.limit, gains.limit)),
                    actor: Actor::Human,
                };
            }
            Some((PlayMode::Pid, _)) => {
                return ControlSignal {
                    u: base_u,
                    actor: base_actor,
                };
            }
            Some((PlayMode::Learner(_), _)) | None => {}
        }
        self.blend(tick, learned, weight, (base_u, base_actor), gains.limit)
    }

    /// The traditional controller's command: the LQR or the paper's PID when chosen, else our
    /// PID. It plays on its own, under the teacher, and wherever a learner is not confident.
    fn traditional(
        &mut self,
        gains: &PidGains,
        state: &BallState,
        target: &Target,
        dt: f64,
    ) -> ([f64; 2], Actor) {
        match self.lqr {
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
            None if self.paper_pid.is_some() => {
                let (paper, axes) = self.paper_pid.as_mut().expect("matched");
                let u = [0, 1].map(|i| {
                    axes[i].update(
                        paper,
                        target.point[i] - state.position[i],
                        state.velocity[i],
                        dt,
                    )
                });
                (u, Actor::Pid)
            }
            None => {
                let mut u = [0.0; 2];
                for (i, pid) in self.pid.iter_mut().enumerate() {
                    // Position error toward the path (the look-ahead point sets the direction of
                    // the desired velocity), so that the ball moves at the planner's speed rather
                    // than chasing the point.
                    u[i] = pid.update(
                        gains,
                        target.nearest[i] - state.position[i],
                        target.velocity[i] - state.velocity[i],
                        dt,
                    );
                }
                (u, Actor::Pid)
            }
        }
    }

    /// The learner's command where it is confident, with the exploration, blended with the
    /// traditional one near holes; the traditional controller signed as the policy says.
    fn blend(
        &mut self,
        tick: &Tick,
        learned: [Option<f64>; 2],
        weight: f64,
        (base_u, base_actor): ([f64; 2], Actor),
        limit: f64,
    ) -> ControlSignal {
        let dither = self.exploration.offsets();
        // The traditional controller pushes each axis as its learner does (`Learner::signs`),
        // or alone as the policy says: the estimator's sign map for every controller or for
        // none (docs/tuning.md#which-mapping-follows-the-sign-map).
        let negated = tick.state.negated;
        let sign = match tick.learner {
            Some(l) => l.signs.sign(negated),
            None => self.signs.sign(negated),
        };
        let base_u = [0, 1].map(|i| sign[i] * base_u[i]);
        let u = [0, 1].map(|i| {
            learned[i].map_or(base_u[i], |v| {
                let v = (v + dither[i]).clamp(-limit, limit);
                weight * v + (1.0 - weight) * base_u[i]
            })
        });
        for (pid, learned) in self.pid.iter_mut().zip(learned) {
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
        self.learner_ticks += by_learner;
        let actor = match (by_learner, tick.learner.map(|l| l.mapping)) {
            (2, Some(Mapping::Lwpr2)) => Actor::Lwpr2,
            (2, Some(Mapping::Lwpr4)) => Actor::Lwpr4,
            _ => base_actor,
        };
        ControlSignal { u, actor }
    }
}

/// The default hand-over's learner share at `gap` metres from the nearest hole's edge.
#[cfg(test)]
fn learner_weight_at(gap: f64) -> f64 {
    HoleHandover::default().learner_weight(gap)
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

    fn setup(signs: Signs) -> ControlSetup {
        ControlSetup {
            gains: PidGains::default(),
            lqr: None,
            paper_pid: None,
            signs,
            teacher: None,
            exploration: 0.0,
            exploration_hold_ticks: 7,
            hole: HoleHandover::default(),
        }
    }

    fn level() -> Level {
        crate::level::find_level("flat-sine").unwrap()
    }

    fn state(negated: [bool; 2]) -> BallState {
        BallState {
            position: [0.1, 0.05],
            negated,
            ..Default::default()
        }
    }

    const TARGET: Target = Target {
        nearest: [0.11, 0.05],
        velocity: [0.05, 0.0],
        point: [0.0, 0.0],
    };

    /// Where the estimator found the outer command acting negated, the traditional controller
    /// (alone, or standing in for a learner with no data yet) pushes that axis the other way
    /// when the policy follows the map, and as the paper's PID when it does not.
    #[test]
    fn the_pid_follows_the_estimators_sign_when_the_policy_does_and_only_then() {
        let level = level();
        let outer_u = |learner: Option<Mapping>, negated: [bool; 2], signs: Signs| {
            let mut controllers = Controllers::new(&setup(signs), &level);
            let learner = learner.map(|m| Learner::new(m).with_signs(signs));
            let state = state(negated);
            let tick = Tick {
                learner: learner.as_ref(),
                runs_ended: 0,
                state: &state,
                target: &TARGET,
                dt: 0.02,
                who: None,
            };
            controllers.decide(&tick).u[0]
        };
        let plain = outer_u(None, [false; 2], Signs::Paper);
        assert!(plain > 0.0, "{plain}");
        for learner in [None, Some(Mapping::Lwpr2), Some(Mapping::Lwpr4)] {
            assert_eq!(outer_u(learner, [true, false], Signs::Paper), plain);
            assert_eq!(outer_u(learner, [false; 2], Signs::SignMap), plain);
            assert_eq!(outer_u(learner, [true, false], Signs::SignMap), -plain);
        }
    }

    /// A person's command is theirs (within the limit), the PID mode is the PID's, and a
    /// teacher in its runs overrides both.
    #[test]
    fn the_person_the_pid_and_the_teacher_each_give_the_command_in_their_turn() {
        let level = level();
        let state = state([false; 2]);
        let tick = |who, runs_ended| Tick {
            learner: None,
            runs_ended,
            state: &state,
            target: &TARGET,
            dt: 0.02,
            who,
        };
        let mut c = Controllers::new(&setup(Signs::Paper), &level);
        let limit = c.gains.limit;
        let human = c.decide(&tick(Some((PlayMode::Human, [0.01, 5.0])), 0));
        assert_eq!(human.actor, Actor::Human);
        assert_eq!(human.u, [0.01, limit]);
        let pid = c.decide(&tick(Some((PlayMode::Pid, [0.01, 5.0])), 0));
        assert_eq!(pid.actor, Actor::Pid);
        assert!(pid.u[0] > 0.0);
        let teacher = Teacher {
            kind: super::super::TeacherKind::ReversalAware,
            runs: 3,
        };
        let mut taught = Controllers::new(
            &ControlSetup {
                teacher: Some(teacher),
                ..setup(Signs::Paper)
            },
            &level,
        );
        let who = Some((PlayMode::Human, [0.01, 0.0]));
        assert_eq!(taught.decide(&tick(who, 2)).actor, Actor::Teacher);
        assert_eq!(taught.decide(&tick(who, 3)).actor, Actor::Human);
        // Every decision counts two axis-ticks; none was the learner's.
        assert_eq!(taught.learner_share(), 0.0);
    }
}
