//! Where exact rolling and rapier meet: which of them has the ball (the band around contacts,
//! the friction and lift-off limits), the hand-overs both ways, and the surface's force on the
//! ball that both apply.

use bevy_rapier3d::rapier::prelude::*;

use super::board::{BallTruth, BoardSim, GRAVITY};
use super::plate::slope;
use super::rolling::{PlateStep, Rolling, V3, apply, apply_transposed, plate_matrix};

/// How near a contact exact rolling may take the ball (plus two steps of its travel), metres:
/// rapier must see a contact coming, not start inside it.
const BAND: f64 = 0.0005;
/// Extra room before exact rolling takes the ball back from rapier, metres.
pub(super) const HYSTERESIS: f64 = 0.0005;
/// How close to rolling a ball rapier has must be for exact rolling to take it: contact slip
/// and normal speed (m/s), height error (m).
const ROLLING_TOLERANCE: [f64; 3] = [0.002, 0.002, 5e-5];

impl BoardSim {
    /// Whether exact rolling may have a ball at `position` rolling at `velocity`, `extra`
    /// metres beyond the band.
    pub(super) fn open(&self, position: [f64; 2], velocity: [f64; 2], extra: f64) -> bool {
        let travel = 2.0
            * (velocity[0] * velocity[0] + velocity[1] * velocity[1]).sqrt()
            * self.physics_dt();
        self.config.exact_rolling && self.clearance.at(position) > BAND + extra + travel
    }

    /// One step of exact rolling from `rolling`, or `None` where rapier must take the ball: near
    /// a contact, where the plate would drop away under it, or where rolling needs more
    /// friction than there is.
    pub(super) fn roll(
        &self,
        mut rolling: Rolling,
        plate: &PlateStep,
        omega: V3,
        f: [f64; 2],
    ) -> Option<Rolling> {
        let r = self.config.ball_radius;
        if !self.open(self.on_board(&rolling), rolling.velocity, 0.0) {
            return None;
        }
        let dt = self.physics_dt();
        let d_omega = std::array::from_fn(|i| plate.omega[i] - omega[i]);
        let drop = rolling.kick(d_omega, r);
        if drop < -0.5 * GRAVITY * dt {
            return None;
        }
        // The load is the step's start's: past the limit, the stepped copy is dropped.
        let load = rolling.step(plate, f, r, dt);
        (load.tangential <= 0.8 * self.config.friction * load.normal).then_some(rolling)
    }

    /// Gives rapier's bodies the ball and plate as they were at this step's start.
    pub(super) fn hand_to_rapier(&mut self, rolling: Rolling, (tilt, omega): ([f64; 2], V3)) {
        let r = self.config.ball_radius;
        let q = plate_matrix(tilt);
        let world = |v: V3| {
            let w = apply(&q, v);
            Vector::new(w[0] as f32, w[1] as f32, w[2] as f32)
        };
        let p = [rolling.position[0], rolling.position[1], r];
        let (v, w) = (
            rolling.centre_velocity(omega, r),
            rolling.angular_velocity(omega, r),
        );
        let pose = self.plate_pose_at(tilt);
        self.world.bodies[self.plate].set_position(pose, false);
        let body = &mut self.world.bodies[self.ball];
        body.set_translation(world(p), false);
        body.set_linvel(world(v), false);
        body.set_angvel(world(w), true);
        self.rolling = None;
    }

    /// Exact rolling takes the ball from rapier where it rolls on the open plate.
    pub(super) fn take_from_rapier(&mut self) {
        let r = self.config.ball_radius;
        let body = &self.world.bodies[self.ball];
        let q = plate_matrix(self.tilt());
        let local = |v: Vector| apply_transposed(&q, [v.x as f64, v.y as f64, v.z as f64]);
        let (p, v, w) = (
            local(body.translation()),
            local(body.linvel()),
            local(body.angvel()),
        );
        let (rolling, off) = Rolling::from_free_body(p, v, w, self.omega, r);
        if off.iter().zip(ROLLING_TOLERANCE).all(|(e, tol)| *e < tol)
            && self.open(self.on_board(&rolling), rolling.velocity, HYSTERESIS)
            && self.touching()
        {
            self.rolling = Some(rolling);
        }
    }

    /// Whether the ball touches the playing surface in rapier's world.
    pub(super) fn touching(&self) -> bool {
        let narrow = &self.world.narrow_phase;
        self.surfaces.iter().any(|&s| {
            narrow
                .contact_pairs_with(s)
                .any(|pair| pair.has_any_active_contact())
        })
    }

    /// Rolling resistance and the pull of the uneven surface on a ball on the plate, per unit
    /// of its mass, along the surface.
    pub(super) fn surface_accel(&self, ball: BallTruth) -> [f64; 2] {
        let g = slope(&self.drawn.unevenness, self.level.surface, ball.position);
        let mut f = [-GRAVITY * g[0], -GRAVITY * g[1]];
        let speed = (ball.velocity[0].powi(2) + ball.velocity[1].powi(2)).sqrt();
        if speed > 0.0 {
            // Never more than stops the ball within this step (a rolling ball takes 5/7 of a
            // force at its centre), so it comes to rest instead of jittering.
            let mu = self.config.rolling_resistance * self.drawn.rolling_factor(ball.position);
            let magnitude = (mu * GRAVITY).min(1.4 * speed / self.physics_dt());
            f[0] -= magnitude * ball.velocity[0] / speed;
            f[1] -= magnitude * ball.velocity[1] / speed;
        }
        f
    }

    /// The surface's force `f` (per mass) on rapier's ball, while it touches the plate.
    pub(super) fn apply_surface_forces(&mut self, f: [f64; 2]) {
        let touching = self.touching();
        let rot = self.plate_rotation();
        let m = self.ball_mass;
        let body = &mut self.world.bodies[self.ball];
        body.reset_forces(false);
        if touching {
            let f = Vector::new((m * f[0]) as f32, (m * f[1]) as f32, 0.0);
            body.add_force(rot * f, true);
        }
    }
}
