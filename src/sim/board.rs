//! The simulated labyrinth: a kinematic plate on a two-axis gimbal driven by two servos, walls,
//! a rim and real holes, and a steel ball rolling on it (rapier, through bevy_rapier3d's
//! re-export). Plain Rust: the Bevy plugin only moves data in and out.

use std::sync::atomic::{AtomicU64, Ordering};

use bevy_rapier3d::rapier::prelude::*;
use serde::{Deserialize, Serialize};

use super::imperfections::{DrawnBoard, take_up_play};
use super::plate::slope;
use super::servo::{Servo, ServoParams};
use super::world::{Bodies, build_world};
use crate::level::Imperfections;
use crate::level::{Level, Perturbation};

pub(super) const GRAVITY: f64 = 9.81;

/// Physical settings of the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Physics steps per second (independent of the loop rate). 1000 Hz: the contact spring (200
    /// Hz) is resolved by five steps a period; 500 Hz halves the cost but is another board
    /// (docs/tuning.md#physics_hz).
    pub physics_hz: f64,
    pub servo: ServoParams,
    /// Rolling resistance coefficient of steel on wood.
    pub rolling_resistance: f64,
    pub ball_radius: f64,
    /// kg/m³ (steel: 7850).
    pub ball_density: f64,
    /// Friction of the ball on the plate.
    pub friction: f64,
    /// Restitution of the ball on walls and rim: 0.4 for steel on wood on the realistic board
    /// (0.1 on the ideal one).
    pub wall_restitution: f64,
    /// Friction of the ball on walls and rim: 0.4 on the realistic board (μk ≈ 0.3, μs ≈ 0.5
    /// for steel on wood); the plate's on the ideal one.
    #[serde(default = "default_friction")]
    pub wall_friction: f64,
    /// Height of the frame's rim around the surface, metres.
    pub rim_height: f64,
    /// Rapier's velocity-solver iterations: a rolling ball against a plate needs few.
    pub solver_iterations: usize,
    /// Overrides the level's perturbations when set (`Some(vec![])`: none).
    pub perturbations: Option<Vec<Perturbation>>,
    /// How far the board is from the ideal one (none by default: `SimConfig::realistic` has them).
    #[serde(default = "Imperfections::none")]
    pub imperfections: Imperfections,
    /// Draws the board's random parts (tilt offsets, dents, dust, the pulse phase).
    #[serde(default)]
    pub board_seed: u64,
}

fn default_friction() -> f64 {
    0.6
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            physics_hz: 1000.0,
            servo: ServoParams::default(),
            rolling_resistance: 0.0012,
            ball_radius: 0.006,
            ball_density: 7850.0,
            friction: 0.6,
            wall_restitution: 0.1,
            wall_friction: 0.6,
            rim_height: 0.015,
            solver_iterations: 1,
            perturbations: None,
            imperfections: Imperfections::none(),
            board_seed: 0,
        }
    }
}

impl SimConfig {
    /// The ideal board: the servo model exact, a flat even surface, sluggish walls.
    pub fn ideal() -> SimConfig {
        SimConfig::default()
    }

    /// The stand-in for a real board: every imperfection at its sourced default, the random
    /// parts drawn from `board_seed` (one seed, one physical board), lively wooden walls.
    pub fn realistic(board_seed: u64) -> SimConfig {
        SimConfig {
            wall_restitution: 0.4,
            wall_friction: 0.4,
            imperfections: Imperfections::default(),
            board_seed,
            ..SimConfig::default()
        }
    }

    /// The board these settings draw for `level` (its servos, play, surface and offsets).
    pub fn drawn(&self, level: &Level) -> DrawnBoard {
        DrawnBoard::draw(
            &self.imperfections,
            self.board_seed,
            level.surface,
            &level.unevenness,
            &self.servo,
        )
    }

    /// These settings with a level's own imperfections (a flat board and a maze board are
    /// different wood), where the level gives them and the board is not the ideal one.
    pub fn for_level(mut self, level: &Level) -> SimConfig {
        if self.imperfections != Imperfections::none()
            && let Some(own) = &level.imperfections
        {
            self.imperfections = own.clone();
        }
        self
    }
}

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
    level: Level,
    config: SimConfig,
    perturbations: Vec<Perturbation>,
    world: PhysicsWorld,
    plate: RigidBodyHandle,
    surfaces: Vec<ColliderHandle>,
    ball: RigidBodyHandle,
    ball_mass: f64,
    servos: [Servo; 2],
    /// The command each servo acts on (taken at its last pulse).
    latched: [f64; 2],
    /// The plate's angle per axis behind the linkage's play (before the tilt offset).
    plate_angle: [f64; 2],
    drawn: DrawnBoard,
    /// The ball's position over the last physics steps (newest at `recent_next - 1`), for a
    /// camera's exposure.
    recent: [[f64; 2]; RECENT],
    recent_next: usize,
    held_tilt: Option<[f64; 2]>,
    status: RunStatus,
    steps: u64,
    /// The stamp of the ball's last placement (see `placement`).
    placement: u64,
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
        self.place_plate();
        self.apply_surface_forces(ball);
        self.world.step();
        self.steps += 1;
        // One read of the ball after the step, for the status and the exposure ring.
        let now = self.ball();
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

    /// Rolling resistance and the pull of the uneven surface, while the ball touches the plate.
    fn apply_surface_forces(&mut self, ball: BallTruth) {
        let narrow = &self.world.narrow_phase;
        let touching = self.surfaces.iter().any(|&s| {
            narrow
                .contact_pairs_with(s)
                .any(|pair| pair.has_any_active_contact())
        });
        let rot = self.plate_rotation();
        let dt = self.physics_dt();
        let body = &mut self.world.bodies[self.ball];
        body.reset_forces(false);
        if !touching {
            return;
        }
        let m = self.ball_mass;
        let g = slope(&self.drawn.unevenness, self.level.surface, ball.position);
        let mut f = [-m * GRAVITY * g[0], -m * GRAVITY * g[1]];
        let speed = (ball.velocity[0].powi(2) + ball.velocity[1].powi(2)).sqrt();
        if speed > 0.0 {
            // Never more than stops the ball within this step (a rolling ball takes 5/7 of a
            // force at its centre), so it comes to rest instead of jittering.
            let mu = self.config.rolling_resistance * self.drawn.rolling_factor(ball.position);
            let magnitude = (mu * m * GRAVITY).min(1.4 * m * speed / dt);
            f[0] -= magnitude * ball.velocity[0] / speed;
            f[1] -= magnitude * ball.velocity[1] / speed;
        }
        body.add_force(rot * Vector::new(f[0] as f32, f[1] as f32, 0.0), true);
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

    fn plate_rotation(&self) -> Rotation {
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
        let rot = self.plate_rotation();
        Pose::from_parts(-(rot * self.pivot()), rot)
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
