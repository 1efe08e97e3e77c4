//! The level's walls and rim as obstacles to the ball's centre: how far the ball is from them,
//! and where it must be instead when an estimate puts it inside one. A ball that meets a wall
//! ends almost stopped against it (a rolling ball keeps its spin; restitution 0.1–0.6 gives
//! nearly the same outcome), so the velocity into the wall is dropped.

use super::Level;

/// The ball's radius, metres: BRIO's steel ball is 12 mm across (a fact of the game, not the
/// simulator's parameter).
pub const BALL_RADIUS_M: f64 = 0.006;

/// One wall as a box on the surface: centre, unit direction along it, half length and half
/// thickness.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WallBox {
    centre: [f64; 2],
    along: [f64; 2],
    half_length: f64,
    half_thickness: f64,
}

/// The level's walls and the frame's rim, as obstacles to the ball's centre.
#[derive(Debug, Clone, PartialEq)]
pub struct WallMap {
    walls: Vec<WallBox>,
    surface: [f64; 2],
    ball_radius: f64,
}

impl WallMap {
    pub fn for_level(level: &Level, ball_radius: f64) -> WallMap {
        let walls = level
            .walls
            .iter()
            .filter_map(|w| {
                let (dx, dy) = (w.to[0] - w.from[0], w.to[1] - w.from[1]);
                let len = dx.hypot(dy);
                (len > 1e-9).then(|| WallBox {
                    centre: [(w.from[0] + w.to[0]) / 2.0, (w.from[1] + w.to[1]) / 2.0],
                    along: [dx / len, dy / len],
                    half_length: len / 2.0,
                    half_thickness: w.thickness / 2.0,
                })
            })
            .collect();
        WallMap {
            walls,
            surface: level.surface,
            ball_radius,
        }
    }

    /// `position` moved out of any wall (and inside the rim), and `velocity` without its part
    /// into a wall the ball touches.
    pub fn constrain(&self, position: [f64; 2], velocity: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let r = self.ball_radius;
        let (mut p, mut v) = (position, velocity);
        if !(p.iter().chain(&v).all(|x| x.is_finite())) {
            return (position, velocity);
        }
        // Two passes: a ball in a corner is pushed out of one wall into the other.
        for _ in 0..2 {
            for wall in &self.walls {
                if let Some((out, normal)) = push_out(wall, p, r) {
                    p = out;
                    stop_into(&mut v, normal);
                }
            }
            for axis in 0..2 {
                let (lo, hi) = (r, self.surface[axis] - r);
                if lo >= hi {
                    continue;
                }
                let mut normal = [0.0; 2];
                if p[axis] < lo {
                    p[axis] = lo;
                    normal[axis] = 1.0;
                } else if p[axis] > hi {
                    p[axis] = hi;
                    normal[axis] = -1.0;
                }
                stop_into(&mut v, normal);
            }
        }
        (p, v)
    }
}

impl WallMap {
    /// Room between the ball at `p` and the nearest wall or the rim (metres, negative inside
    /// one), and the unit direction away from it.
    pub fn room(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let r = self.ball_radius;
        let mut best = (f64::INFINITY, [0.0, 0.0]);
        for wall in &self.walls {
            let (gap, away) = gap_to_box(wall, p);
            if gap - r < best.0 {
                best = (gap - r, away);
            }
        }
        let rims = [
            (p[0], [1.0, 0.0]),
            (self.surface[0] - p[0], [-1.0, 0.0]),
            (p[1], [0.0, 1.0]),
            (self.surface[1] - p[1], [0.0, -1.0]),
        ];
        for (gap, away) in rims {
            if gap - r < best.0 {
                best = (gap - r, away);
            }
        }
        best
    }
}

/// Distance from `p` to `wall`'s box (negative inside), and the direction away from it.
fn gap_to_box(wall: &WallBox, p: [f64; 2]) -> (f64, [f64; 2]) {
    let [ax, ay] = wall.along;
    let (bx, by) = (-ay, ax);
    let q = [p[0] - wall.centre[0], p[1] - wall.centre[1]];
    let (s, t) = (q[0] * ax + q[1] * ay, q[0] * bx + q[1] * by);
    let (hx, hy) = (wall.half_length, wall.half_thickness);
    let (ds, dt) = (s.abs() - hx, t.abs() - hy);
    let (gap, ns, nt) = if ds > 0.0 || dt > 0.0 {
        let (es, et) = (ds.max(0.0), dt.max(0.0));
        let d = es.hypot(et);
        (d, es / d * s.signum_or_one(), et / d * t.signum_or_one())
    } else if dt >= ds {
        (dt, 0.0, t.signum_or_one())
    } else {
        (ds, s.signum_or_one(), 0.0)
    };
    (gap, [ns * ax + nt * bx, ns * ay + nt * by])
}

/// A level of `surface` with `walls` and nothing else, for tests: a straight path along the
/// bottom from start to goal.
#[cfg(test)]
pub(crate) fn bare_level(surface: [f64; 2], walls: Vec<super::Wall>) -> Level {
    let (start, goal) = ([0.01, 0.01], [surface[0] - 0.01, 0.01]);
    Level {
        walls,
        name: "t".into(),
        description: String::new(),
        surface,
        holes: Vec::new(),
        start,
        goal: super::Goal {
            centre: goal,
            radius: 0.01,
        },
        path: vec![start, goal],
        markers: Vec::new(),
        unevenness: Default::default(),
        perturbations: Vec::new(),
        imperfections: None,
    }
}

/// Removes the part of `v` against `normal` (pointing out of the wall), if any.
fn stop_into(v: &mut [f64; 2], normal: [f64; 2]) {
    let into = v[0] * normal[0] + v[1] * normal[1];
    if into < 0.0 {
        v[0] -= into * normal[0];
        v[1] -= into * normal[1];
    }
}

/// Where a ball of radius `r` at `p` overlapping `wall` would touch it from outside, and the
/// outward normal there; `None` when it does not overlap.
fn push_out(wall: &WallBox, p: [f64; 2], r: f64) -> Option<([f64; 2], [f64; 2])> {
    let (gap, normal) = gap_to_box(wall, p);
    let depth = r - gap;
    (depth > 0.0).then(|| ([p[0] + depth * normal[0], p[1] + depth * normal[1]], normal))
}

trait SignumOrOne {
    fn signum_or_one(self) -> f64;
}

impl SignumOrOne for f64 {
    /// The sign, +1 at zero (a centre exactly on the midline leaves by the positive side).
    fn signum_or_one(self) -> f64 {
        if self < 0.0 { -1.0 } else { 1.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::level::Wall;

    fn level_with_wall() -> Level {
        let wall = Wall {
            from: [0.05, 0.1],
            to: [0.15, 0.1],
            thickness: 0.005,
            height: 0.006,
        };
        bare_level([0.2, 0.2], vec![wall])
    }

    #[test]
    fn a_ball_in_a_wall_is_pushed_out_and_stops_against_it() {
        let map = WallMap::for_level(&level_with_wall(), 0.006);
        // 2 mm into the wall's lower face (face at 0.0975, centre allowed up to 0.0915).
        let (p, v) = map.constrain([0.1, 0.0935], [0.03, 0.05]);
        assert!((p[1] - 0.0915).abs() < 1e-12 && p[0] == 0.1, "{p:?}");
        // The part into the wall is gone, the part along it stays.
        assert_eq!(v, [0.03, 0.0]);
        // Moving away from the wall it keeps its velocity.
        let (_, away) = map.constrain([0.1, 0.0935], [0.0, -0.05]);
        assert_eq!(away, [0.0, -0.05]);
    }

    #[test]
    fn a_free_ball_is_left_alone() {
        let map = WallMap::for_level(&level_with_wall(), 0.006);
        let (p, v) = map.constrain([0.1, 0.05], [0.1, -0.2]);
        assert_eq!((p, v), ([0.1, 0.05], [0.1, -0.2]));
        // Past the wall's end, beside where it would be.
        let free = [0.15 + 0.0061, 0.1];
        assert_eq!(map.constrain(free, [-0.1, 0.0]).0, free);
    }

    #[test]
    fn the_rim_holds_the_ball_on_the_surface_and_a_centre_inside_a_wall_leaves_by_the_near_face() {
        let map = WallMap::for_level(&level_with_wall(), 0.006);
        let (p, v) = map.constrain([-0.01, 0.25], [-0.1, 0.1]);
        assert_eq!(p, [0.006, 0.194]);
        assert_eq!(v, [0.0, 0.0]);
        // 1 mm above the wall's midline: out through the upper face.
        let (p, _) = map.constrain([0.1, 0.101], [0.0, 0.0]);
        assert!((p[1] - (0.1025 + 0.006)).abs() < 1e-12, "{p:?}");
        // Near the end: out along the wall through its end face.
        let (p, _) = map.constrain([0.1495, 0.1], [0.0, 0.0]);
        assert!((p[0] - 0.156).abs() < 1e-12 && p[1] == 0.1, "{p:?}");
    }

    #[test]
    fn room_is_the_gap_to_the_nearest_wall_or_rim_and_points_away_from_it() {
        let map = WallMap::for_level(&level_with_wall(), 0.006);
        // 10 mm below the wall's lower face (0.0975): 4 mm of room, away is down.
        let (room, away) = map.room([0.1, 0.0875]);
        assert!(
            (room - 0.004).abs() < 1e-12 && away == [0.0, -1.0],
            "{room} {away:?}"
        );
        // Off the wall's end, diagonally: the distance to its corner.
        let (room, away) = map.room([0.153, 0.1065]);
        assert!((room - (0.005 - 0.006)).abs() < 1e-12, "{room}");
        assert!((away[0] - 0.6).abs() < 1e-12 && (away[1] - 0.8).abs() < 1e-12);
        // Near the rim the rim is nearest.
        let (room, away) = map.room([0.008, 0.05]);
        assert!((room - 0.002).abs() < 1e-12 && away == [1.0, 0.0]);
    }

    #[test]
    fn non_finite_input_passes_through_unchanged() {
        let map = WallMap::for_level(&level_with_wall(), 0.006);
        let (p, _) = map.constrain([f64::NAN, 0.1], [0.0, 0.0]);
        assert!(p[0].is_nan());
    }
}
