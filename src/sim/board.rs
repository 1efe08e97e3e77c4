//! The simulated labyrinth: a kinematic plate on a two-axis gimbal driven by two servos, walls,
//! a rim and real holes, and a steel ball rolling on it (rapier, through bevy_rapier3d's
//! re-export). Plain Rust: the Bevy plugin only moves data in and out.

use std::sync::atomic::{AtomicU64, Ordering};

use bevy_rapier3d::rapier::prelude::*;

use super::clearance::Clearance;
use super::config::SimConfig;
use super::handover::HYSTERESIS;
use super::imperfections::{DrawnBoard, take_up_play};
use super::rolling::{PlateStep, Rolling, V3};
use super::servo::Servo;
use super::world::{Bodies, build_world};
use crate::level::{Level, Perturbation};

pub(super) const GRAVITY: f64 = 9.81;

/// How the current run stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    Rolling,
    /// The ball fell through a hole (or left the board).
    Lost,
    GoalReached,
}

/// The ball as the simulation knows it, in the board frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallTruth {
    pub position: [f64; 2],
    /// Height of the centre above the plate's surface.
    pub height: f64,
    pub velocity: [f64; 2],
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("the plate mesh cannot be built: {0}")]
    Mesh(String),
    #[error("invalid simulation setting: {0}")]
    Config(String),
}

/// The simulated board. Same level, config and commands give the same trajectory, bit for bit.
pub struct BoardSim {
    pub(super) level: Level,
    pub(super) config: SimConfig,
    perturbations: Vec<Perturbation>,
    pub(super) world: PhysicsWorld,
    pub(super) plate: RigidBodyHandle,
    pub(super) surfaces: Vec<ColliderHandle>,
    pub(super) ball: RigidBodyHandle,
    pub(super) ball_mass: f64,
    servos: [Servo; 2],
    /// The command each servo acts on (taken at its last pulse).
    latched: [f64; 2],
    /// The plate's angle per axis behind the linkage's play (before the tilt offset).
    plate_angle: [f64; 2],
    pub(super) drawn: DrawnBoard,
    /// The ball's position over the last physics steps (newest at `recent_next - 1`), for a
    /// camera's exposure.
    recent: [[f64; 2]; RECENT],
    recent_next: usize,
    held_tilt: Option<[f64; 2]>,
    status: RunStatus,
    steps: u64,
    /// The stamp of the ball's last placement (see `placement`).
    placement: u64,
    /// Where the open plate is (exact rolling there).
    pub(super) clearance: Clearance,
    /// The ball while exact rolling has it (rapier's ball body is then stale).
    pub(super) rolling: Option<Rolling>,
    /// The tilt at the end of the last step, and the plate's angular velocity over it (its
    /// frame): the plate moves from pose to pose at a constant rate, as rapier's kinematic body.
    last_tilt: [f64; 2],
    pub(super) omega: V3,
    /// Physics steps taken in all, and by exact rolling, since the board was made.
    step_count: [u64; 2],
}

/// Stamps of ball placements, unique in the process (across boards too).
static PLACEMENTS: AtomicU64 = AtomicU64::new(1);

/// Physics steps of ball positions kept for the exposure mean.
const RECENT: usize = 64;

impl BoardSim {
    pub fn new(level: &Level, config: SimConfig) -> Result<BoardSim, SimError> {
        if !(config.physics_hz.is_finite() && config.physics_hz >= 100.0) {
            return Err(SimError::Config(format!(
                "physics_hz must be at least 100, got {}",
                config.physics_hz
            )));
        }
        config.imperfections.check().map_err(SimError::Config)?;
        let Bodies {
            world,
            plate,
            surfaces,
            ball,
            ball_mass,
        } = build_world(level, &config)?;
        let perturbations = config
            .perturbations
            .clone()
            .unwrap_or_else(|| level.perturbations.clone());
        let drawn = config.drawn(level);
        // Without exact rolling nothing asks where the open plate is.
        let clearance = if config.exact_rolling {
            Clearance::new(level, config.ball_radius)
        } else {
            Clearance::none()
        };
        let mut sim = BoardSim {
            level: level.clone(),
            config,
            perturbations,
            world,
            plate,
            surfaces,
            ball,
            ball_mass,
            servos: [Servo::default(); 2],
            latched: [0.0; 2],
            plate_angle: [0.0; 2],
            drawn,
            recent: [[0.0; 2]; RECENT],
            recent_next: 0,
            held_tilt: None,
            status: RunStatus::Rolling,
            steps: 0,
            placement: 0,
            clearance,
            rolling: None,
            last_tilt: [0.0; 2],
            omega: [0.0; 3],
            step_count: [0; 2],
        };
        sim.reset();
        Ok(sim)
    }

    pub fn level(&self) -> &Level {
        &self.level
    }

    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    pub fn perturbations(&self) -> &[Perturbation] {
        &self.perturbations
    }

    pub fn set_perturbations(&mut self, p: Vec<Perturbation>) {
        self.perturbations = p;
    }

    pub fn physics_dt(&self) -> f64 {
        1.0 / self.config.physics_hz
    }

    /// Simulated time since the last reset, seconds.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.physics_dt()
    }

    /// Whether exact rolling has the ball now (the open plate), not rapier's contact solver.
    pub fn rolls_exactly(&self) -> bool {
        self.rolling.is_some()
    }

    /// The share of the physics steps since the board was made that exact rolling took.
    pub fn exact_share(&self) -> f64 {
        self.step_count[1] as f64 / self.step_count[0].max(1) as f64
    }

    pub fn status(&self) -> RunStatus {
        self.status
    }

    pub fn ball_mass(&self) -> f64 {
        self.ball_mass
    }

    /// Ball at the level's start, at rest; board level; servos at neutral.
    pub fn reset(&mut self) {
        self.servos = [Servo::default(); 2];
        self.latched = [0.0; 2];
        self.plate_angle = [0.0; 2];
        self.steps = 0;
        self.last_tilt = self.tilt();
        self.omega = [0.0; 3];
        let start = self.level.start;
        self.place_plate();
        self.place_ball(start, [0.0, 0.0]);
    }

    /// Puts the ball on the plate at `position` with `velocity` (rolling), board frame.
    pub fn place_ball(&mut self, position: [f64; 2], velocity: [f64; 2]) {
        let rot = self.plate_rotation();
        let r = self.config.ball_radius;
        let world_pos = self.board_to_world([position[0], position[1], r]);
        let v = rot * Vector::new(velocity[0] as f32, velocity[1] as f32, 0.0);
        // Rolling without slipping: ω = n × v / r.
        let n = rot * Vector::Z;
        let omega = n.cross(v) / r as f32;
        let body = &mut self.world.bodies[self.ball];
        body.set_translation(world_pos, true);
        body.set_rotation(Rotation::IDENTITY, true);
        body.set_linvel(v, true);
        body.set_angvel(omega, true);
        body.reset_forces(true);
        self.status = RunStatus::Rolling;
        self.rolling = None;
        if self.open(position, velocity, HYSTERESIS) {
            let p = self.pivot_relative(position);
            let v = [velocity[0], velocity[1], 0.0];
            let w = [-velocity[1] / r, velocity[0] / r, 0.0];
            let (rolling, _) = Rolling::from_free_body(p, v, w, self.omega, r);
            self.rolling = Some(rolling);
        }
        self.recent = [position; RECENT];
        self.placement = PLACEMENTS.fetch_add(1, Ordering::Relaxed);
    }

    /// Changes whenever the ball is put somewhere (by `place_ball` or `reset`; a new board has
    /// its own): a sensor whose measurements are in flight drops them when it changes, since
    /// they show the ball where it no longer is, and a filter started afresh would begin there.
    pub fn placement(&self) -> u64 {
        self.placement
    }

    /// Holds the tilt at fixed angles (outer, inner), bypassing the servos; `None` releases it.
    pub fn hold_tilt(&mut self, tilt: Option<[f64; 2]>) {
        self.held_tilt = tilt;
        if let Some(t) = tilt {
            for (axis, tilt) in t.iter().enumerate() {
                let a = tilt - self.drawn.tilt_offset[axis];
                self.servos[axis] = Servo {
                    angle: a,
                    rate: 0.0,
                };
                self.plate_angle[axis] = a;
            }
            if self.steps == 0 {
                self.last_tilt = self.tilt();
            }
            self.place_plate();
        }
    }

    /// Tilt (outer, inner) in radians: positive accelerates the ball toward +x / +y. The
    /// plate's, behind the linkage's play and with the board's offset.
    pub fn tilt(&self) -> [f64; 2] {
        [
            self.plate_angle[0] + self.drawn.tilt_offset[0],
            self.plate_angle[1] + self.drawn.tilt_offset[1],
        ]
    }

    /// The board's drawn imperfections (tilt offsets, surface, pulse phase).
    pub fn drawn(&self) -> &DrawnBoard {
        &self.drawn
    }

    /// The ball's mean position over the last `seconds` (a camera's exposure; at least the
    /// current position).
    pub fn mean_position(&self, seconds: f64) -> [f64; 2] {
        let n = ((seconds * self.config.physics_hz).round() as usize).clamp(1, RECENT);
        let mut sum = [0.0; 2];
        for k in 0..n {
            let p = self.recent[(self.recent_next + RECENT - 1 - k) % RECENT];
            sum[0] += p[0];
            sum[1] += p[1];
        }
        [sum[0] / n as f64, sum[1] / n as f64]
    }

    /// The ball's position `seconds` ago (at most the ring's length of physics steps).
    pub fn position_ago(&self, seconds: f64) -> [f64; 2] {
        let n = ((seconds * self.config.physics_hz).round() as usize).min(RECENT - 1);
        self.recent[(self.recent_next + RECENT - 1 - n) % RECENT]
    }

    pub fn servos(&self) -> [Servo; 2] {
        self.servos
    }

    /// The ball in the board frame.
    pub fn ball(&self) -> BallTruth {
        let r = self.config.ball_radius;
        if let Some(rolling) = &self.rolling {
            let v = rolling.centre_velocity(self.omega, r);
            return BallTruth {
                position: self.on_board(rolling),
                height: r,
                velocity: [v[0], v[1]],
            };
        }
        let body = &self.world.bodies[self.ball];
        let inv = self.plate_rotation().inverse();
        let p = self.world_to_board(body.translation());
        let v = inv * body.linvel();
        BallTruth {
            position: [p[0], p[1]],
            height: p[2],
            velocity: [v.x as f64, v.y as f64],
        }
    }

    /// Advances by `seconds` (whole physics steps) with the servo command `u` held.
    pub fn advance(&mut self, u: [f64; 2], seconds: f64) {
        let steps = (seconds * self.config.physics_hz).round() as u64;
        for _ in 0..steps {
            self.step(u);
        }
    }

    /// One physics step with servo command `u` (outer, inner), radians.
    pub fn step(&mut self, u: [f64; 2]) {
        // A fallen ball is gone; one at the goal may roll on (runs back along the path start there).
        if self.status == RunStatus::Lost {
            return;
        }
        let dt = self.physics_dt();
        let ball = self.ball();
        if self.pulse_due() {
            self.latched = u;
        }
        let u = self.perturbed(self.latched, ball.position);
        if self.held_tilt.is_none() {
            let d = &self.drawn;
            for (axis, command) in u.iter().enumerate() {
                let servo = &mut self.servos[axis];
                servo.step_with_deadband(&d.servos[axis], *command, dt, d.deadband_rad[axis]);
                self.plate_angle[axis] =
                    take_up_play(self.plate_angle[axis], servo.angle, d.backlash_rad[axis]);
            }
        }
        let tilt = self.tilt();
        let plate = PlateStep::between(self.last_tilt, tilt, dt, GRAVITY);
        let before = (std::mem::replace(&mut self.last_tilt, tilt), self.omega);
        self.omega = plate.omega;
        let f = self.surface_accel(ball);
        if let Some(rolling) = self.rolling {
            if let Some(next) = self.roll(rolling, &plate, before.1, f) {
                self.rolling = Some(next);
                self.steps += 1;
                self.step_count[0] += 1;
                self.step_count[1] += 1;
                self.end_step(self.ball());
                return;
            }
            self.hand_to_rapier(rolling, before);
        }
        self.place_plate();
        self.apply_surface_forces(f);
        self.world.step();
        self.steps += 1;
        self.step_count[0] += 1;
        if self.config.exact_rolling {
            self.take_from_rapier();
        }
        // One read of the ball after the step, for the status and the exposure ring.
        self.end_step(self.ball());
    }

    fn end_step(&mut self, now: BallTruth) {
        self.update_status(now);
        self.recent[self.recent_next] = now.position;
        self.recent_next = (self.recent_next + 1) % RECENT;
    }

    /// Whether a servo pulse starts within this physics step (every step without a frame).
    fn pulse_due(&self) -> bool {
        let period = self.config.imperfections.pulse_period_s;
        if period <= 0.0 {
            return true;
        }
        let dt = self.physics_dt();
        let t = self.steps as f64 * dt - self.drawn.pulse_phase_s;
        (t / period).floor() != ((t - dt) / period).floor()
    }

    fn perturbed(&self, u: [f64; 2], ball: [f64; 2]) -> [f64; 2] {
        crate::level::perturbed(&self.perturbations, u, ball)
    }

    fn update_status(&mut self, ball: BallTruth) {
        let [w, d] = self.level.surface;
        let off_board = ball.position[0] < -0.02
            || ball.position[0] > w + 0.02
            || ball.position[1] < -0.02
            || ball.position[1] > d + 0.02;
        if ball.height < 0.0 || off_board {
            self.status = RunStatus::Lost;
        } else if self.status == RunStatus::Rolling {
            let goal = &self.level.goal;
            let (dx, dy) = (
                ball.position[0] - goal.centre[0],
                ball.position[1] - goal.centre[1],
            );
            if (dx * dx + dy * dy).sqrt() < goal.radius {
                self.status = RunStatus::GoalReached;
            }
        }
    }

    pub(super) fn plate_rotation(&self) -> Rotation {
        // Outer ring about the world y axis, inner ring about its x axis; signs so that positive
        // tilt lowers the +x / +y side.
        let [outer, inner] = self.tilt();
        Rotation::from_rotation_y(outer as f32) * Rotation::from_rotation_x(-inner as f32)
    }

    fn pivot(&self) -> Vector {
        Vector::new(
            (self.level.surface[0] / 2.0) as f32,
            (self.level.surface[1] / 2.0) as f32,
            0.0,
        )
    }

    fn plate_pose(&self) -> Pose {
        self.plate_pose_at(self.tilt())
    }

    pub(super) fn plate_pose_at(&self, [outer, inner]: [f64; 2]) -> Pose {
        let rot =
            Rotation::from_rotation_y(outer as f32) * Rotation::from_rotation_x(-inner as f32);
        Pose::from_parts(-(rot * self.pivot()), rot)
    }

    pub(super) fn pivot_xy(&self) -> [f64; 2] {
        [self.level.surface[0] / 2.0, self.level.surface[1] / 2.0]
    }

    /// Where the rolling ball's centre is in the board frame.
    pub(super) fn on_board(&self, rolling: &Rolling) -> [f64; 2] {
        let [cx, cy] = self.pivot_xy();
        [rolling.position[0] + cx, rolling.position[1] + cy]
    }

    /// A board-frame position on the plate as the rolling ball's centre (pivot-relative).
    pub(super) fn pivot_relative(&self, p: [f64; 2]) -> V3 {
        let [cx, cy] = self.pivot_xy();
        [p[0] - cx, p[1] - cy, self.config.ball_radius]
    }

    fn place_plate(&mut self) {
        let pose = self.plate_pose();
        let body = &mut self.world.bodies[self.plate];
        if self.steps == 0 {
            body.set_position(pose, true);
        }
        body.set_next_kinematic_position(pose);
    }

    fn board_to_world(&self, p: [f64; 3]) -> Vector {
        self.plate_pose() * Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
    }

    fn world_to_board(&self, p: Vector) -> [f64; 3] {
        let q = self.plate_pose().inverse() * p;
        [q.x as f64, q.y as f64, q.z as f64]
    }
}
