//! Exact rolling on the open plate: a solid ball rolling without slipping on a flat plate that
//! turns about a fixed pivot in its surface, integrated directly (classic RK4) in the plate's
//! frame. Rapier takes the ball within a band around every contact (walls, rim, holes); this is
//! the rest of the plate, where the contact solver would only compute what this computes exactly.
//!
//! Frame: the plate's (x, y along the surface, z its normal), origin at the pivot. The plate
//! moves as a kinematic body does, at a constant angular velocity Ω over each physics step;
//! between steps Ω jumps and the contact's impulse keeps the ball rolling ([`Rolling::kick`]).
//! Within a step, with no slip at the contact and I = 2/5·m·R², the tangential acceleration is
//! a_t = 5/7·(g_t + f/m) + 2/7·[Ω × (v − R·ṅ) + R·ω × ṅ]_t, and the plate-frame acceleration
//! of the centre is a_t − [2·Ω × u + Ω × (Ω × p)]_t (docs/simulation.md, Exact rolling).

/// A vector in the plate's frame.
pub type V3 = [f64; 3];

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// A 3×3 rotation, row-major: world = M · plate.
pub type Mat3 = [[f64; 3]; 3];

/// The plate's rotation at tilt (outer, inner): about the world's y axis by the outer angle,
/// then about the x axis by minus the inner one (positive tilt lowers the +x / +y side).
pub fn plate_matrix([outer, inner]: [f64; 2]) -> Mat3 {
    let (sa, ca) = outer.sin_cos();
    let (sb, cb) = (-inner).sin_cos();
    // Ry(a) · Rx(b)
    [
        [ca, sa * sb, sa * cb],
        [0.0, cb, -sb],
        [-sa, ca * sb, ca * cb],
    ]
}

/// M · v.
pub fn apply(m: &Mat3, v: V3) -> V3 {
    std::array::from_fn(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// Mᵀ · v.
pub fn apply_transposed(m: &Mat3, v: V3) -> V3 {
    std::array::from_fn(|i| m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2])
}

/// How the plate moves over one physics step: its angular velocity in its own frame (constant
/// over the step) and gravity in its frame at the step's start and end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateStep {
    pub omega: V3,
    pub gravity: [V3; 2],
}

impl PlateStep {
    /// The plate going from tilt `from` to tilt `to` in `dt` seconds under gravity `g` (m/s²).
    pub fn between(from: [f64; 2], to: [f64; 2], dt: f64, g: f64) -> PlateStep {
        // Q = Ry(a)·Rx(b) with a = outer, b = −inner: Ω in the plate's frame is
        // (ḃ, ȧ·cos b, −ȧ·sin b).
        let a_dot = (to[0] - from[0]) / dt;
        let b_dot = -(to[1] - from[1]) / dt;
        let b = -(from[1] + to[1]) / 2.0;
        let down = [0.0, 0.0, -g];
        PlateStep {
            omega: [b_dot, a_dot * b.cos(), -a_dot * b.sin()],
            gravity: [
                apply_transposed(&plate_matrix(from), down),
                apply_transposed(&plate_matrix(to), down),
            ],
        }
    }
}

/// The ball rolling on the plate: its centre (pivot-relative, at one radius above the surface),
/// its velocity relative to the plate, and its spin about the plate's normal, rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rolling {
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub spin: f64,
}

/// What the contact must supply for a step's rolling, per unit of the ball's mass: the force
/// along the surface and the force pressing the ball onto it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLoad {
    pub tangential: f64,
    pub normal: f64,
}

impl Rolling {
    fn centre(&self, r: f64) -> V3 {
        [self.position[0], self.position[1], r]
    }

    /// The centre's velocity in the plate's frame (not relative to the plate): Ω × p + u.
    pub fn centre_velocity(&self, omega: V3, r: f64) -> V3 {
        add(
            cross(omega, self.centre(r)),
            [self.velocity[0], self.velocity[1], 0.0],
        )
    }

    /// The ball's angular velocity in the plate's frame, as rolling without slip makes it.
    pub fn angular_velocity(&self, omega: V3, r: f64) -> V3 {
        [
            omega[0] - self.velocity[1] / r,
            omega[1] + self.velocity[0] / r,
            self.spin,
        ]
    }

    /// The ball of a free body (centre `p`, velocity `v`, angular velocity `w`, all in the
    /// plate's frame, pivot-relative) on a plate turning at `omega`, and how far it is from
    /// rolling: its contact point's slip and its normal speed off the plate (m/s), and its
    /// height error (m).
    pub fn from_free_body(p: V3, v: V3, w: V3, omega: V3, r: f64) -> (Rolling, [f64; 3]) {
        let rel = add(v, scale(cross(omega, p), -1.0));
        let rolling = Rolling {
            position: [p[0], p[1]],
            velocity: [rel[0], rel[1]],
            spin: w[2],
        };
        // The contact point's velocity against the plate's there.
        let n = [0.0, 0.0, 1.0];
        let contact = add(
            add(v, scale(cross(w, n), -r)),
            scale(cross(omega, [p[0], p[1], 0.0]), -1.0),
        );
        let slip = (contact[0].powi(2) + contact[1].powi(2)).sqrt();
        (rolling, [slip, rel[2].abs(), (p[2] - r).abs()])
    }

    /// The plate's angular velocity jumped by `d_omega` at the step's start (its frame): the
    /// contact's impulse keeps the ball rolling. Returns the plate's normal speed change under
    /// the ball (m/s; negative: it drops away).
    pub fn kick(&mut self, d_omega: V3, r: f64) -> f64 {
        let [x, y] = self.position;
        let [dx, dy, dz] = d_omega;
        self.velocity[0] += 5.0 / 7.0 * dz * y - dy * r;
        self.velocity[1] += -5.0 / 7.0 * dz * x + dx * r;
        dx * y - dy * x
    }

    /// Rates of (position, velocity, spin) on a plate turning at `omega` with gravity `g` and
    /// an extra force per mass `f` at the centre (along the surface), and what the contact
    /// bears doing it.
    fn rates(&self, omega: V3, g: V3, f: [f64; 2], r: f64) -> ([f64; 4], f64, ContactLoad) {
        let [ux, uy] = self.velocity;
        let u = [ux, uy, 0.0];
        let p = self.centre(r);
        let n_dot = [omega[1], -omega[0], 0.0];
        let v = self.centre_velocity(omega, r);
        let w = self.angular_velocity(omega, r);
        let coupling = add(
            cross(omega, add(v, scale(n_dot, -r))),
            scale(cross(w, n_dot), r),
        );
        let a_t = [
            5.0 / 7.0 * (g[0] + f[0]) + 2.0 / 7.0 * coupling[0],
            5.0 / 7.0 * (g[1] + f[1]) + 2.0 / 7.0 * coupling[1],
        ];
        let frame = add(scale(cross(omega, u), 2.0), cross(omega, cross(omega, p)));
        let spin_rate = -(ux * omega[0] + uy * omega[1]) / r;
        let load = ContactLoad {
            tangential: ((a_t[0] - g[0] - f[0]).powi(2) + (a_t[1] - g[1] - f[1]).powi(2)).sqrt(),
            normal: frame[2] - g[2],
        };
        (
            [ux, uy, a_t[0] - frame[0], a_t[1] - frame[1]],
            spin_rate,
            load,
        )
    }

    /// One step of `dt` over which the plate turns as `plate` says and `f` (per mass, along
    /// the surface) acts at the centre: classic RK4, gravity interpolated across the step.
    /// Returns what the contact bore at the step's start (for the friction limit).
    pub fn step(&mut self, plate: &PlateStep, f: [f64; 2], r: f64, dt: f64) -> ContactLoad {
        let [g0, g1] = plate.gravity;
        let mid = scale(add(g0, g1), 0.5);
        let at = |s: &Rolling, g: V3| {
            let (d, spin, _) = s.rates(plate.omega, g, f, r);
            (d, spin)
        };
        let (d1, spin1, load) = self.rates(plate.omega, g0, f, r);
        let moved = |s: &Rolling, d: ([f64; 4], f64), h: f64| Rolling {
            position: [s.position[0] + h * d.0[0], s.position[1] + h * d.0[1]],
            velocity: [s.velocity[0] + h * d.0[2], s.velocity[1] + h * d.0[3]],
            spin: s.spin + h * d.1,
        };
        let k1 = (d1, spin1);
        let k2 = at(&moved(self, k1, dt / 2.0), mid);
        let k3 = at(&moved(self, k2, dt / 2.0), mid);
        let k4 = at(&moved(self, k3, dt), g1);
        let w = |i: usize| (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]) / 6.0;
        let spin = (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) / 6.0;
        *self = moved(self, ([w(0), w(1), w(2), w(3)], spin), dt);
        load
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.006;
    const G: f64 = 9.81;

    #[test]
    fn on_a_still_tilted_plate_the_ball_rolls_at_five_sevenths_of_g_sin_tilt() {
        let tilt = [2f64.to_radians(), -1f64.to_radians()];
        let plate = PlateStep::between(tilt, tilt, 1e-3, G);
        let mut ball = Rolling {
            position: [0.0, 0.0],
            velocity: [0.0, 0.0],
            spin: 0.0,
        };
        for _ in 0..1000 {
            ball.step(&plate, [0.0, 0.0], R, 1e-3);
        }
        let g = plate.gravity[0];
        for (axis, g) in g.iter().take(2).enumerate() {
            let expected = 0.5 * 5.0 / 7.0 * g;
            assert!(
                (ball.position[axis] - expected).abs() < 1e-9,
                "axis {axis}: {} vs {expected}",
                ball.position[axis]
            );
        }
        // Positive outer tilt rolls the ball toward +x, positive inner toward +y.
        assert!(ball.position[0] > 0.0 && ball.position[1] < 0.0);
    }

    #[test]
    fn on_a_turntable_the_ball_circles_the_pivot_at_two_sevenths_of_its_rate() {
        // The classic result: a ball rolling on a turntable turning at w moves on a circle at
        // 2/7·w in the room; started at rest on it, the circle is about the pivot. In the
        // plate's frame the ball goes round backwards at 5/7·w.
        let mut ball = Rolling {
            position: [0.05, 0.0],
            velocity: [0.0, 0.0],
            spin: 0.0,
        };
        let w = 1.0;
        let plate = PlateStep {
            omega: [0.0, 0.0, w],
            gravity: [[0.0, 0.0, -G]; 2],
        };
        ball.kick([0.0, 0.0, w], R);
        for _ in 0..1000 {
            ball.step(&plate, [0.0, 0.0], R, 1e-3);
        }
        let [x, y] = ball.position;
        assert!((x.hypot(y) - 0.05).abs() < 1e-9, "radius {}", x.hypot(y));
        assert!(
            (y.atan2(x) + 5.0 / 7.0 * w).abs() < 1e-9,
            "angle {}",
            y.atan2(x)
        );
    }

    #[test]
    fn free_body_of_a_rolling_ball_reads_back_as_rolling() {
        let omega = [0.3, -0.2, 0.01];
        let ball = Rolling {
            position: [0.04, -0.03],
            velocity: [0.1, 0.05],
            spin: 2.0,
        };
        let p = [0.04, -0.03, R];
        let (back, off) = Rolling::from_free_body(
            p,
            ball.centre_velocity(omega, R),
            ball.angular_velocity(omega, R),
            omega,
            R,
        );
        assert!(off.iter().all(|e| *e < 1e-12), "{off:?}");
        for (a, b) in back.velocity.iter().zip(ball.velocity) {
            assert!((a - b).abs() < 1e-12);
        }
        assert_eq!(back.spin, ball.spin);
    }

    #[test]
    fn the_plate_matrix_is_a_rotation_lowering_the_positive_sides() {
        let m = plate_matrix([0.1, 0.2]);
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| m[k][i] * m[k][j]).sum();
                assert!((dot - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
        assert!(apply(&m, [1.0, 0.0, 0.0])[2] < 0.0);
        assert!(apply(&m, [0.0, 1.0, 0.0])[2] < 0.0);
    }
}
