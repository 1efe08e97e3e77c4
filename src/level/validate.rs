//! The semantic rules a level must keep, each reported with the item it concerns.

use super::format::{Effect, Level, Vec2};
use super::geometry::{distance, point_segment_distance, segment_segment_distance, sub};
use super::load::Problem;

/// Width of the board's frame around the playing surface, metres.
pub const FRAME_WIDTH: f64 = 0.02;

/// Tolerance for "on the edge" comparisons, metres.
const EPS: f64 = 1e-9;

/// Every rule the level breaks; empty when it is valid.
pub fn validate(level: &Level) -> Vec<Problem> {
    let mut c = Checker {
        level,
        out: Vec::new(),
    };
    let [w, d] = level.surface;
    if !finite(&level.surface) || w <= 0.0 || d <= 0.0 {
        c.report(
            "surface".into(),
            format!("size must be finite and positive, got {w} × {d} m"),
        );
        return c.out; // Nothing else can be placed on a surface without a size.
    }
    c.walls();
    c.holes();
    c.start_and_goal();
    c.path();
    c.markers();
    c.unevenness();
    c.perturbations();
    if let Some(Err(e)) = level.imperfections.as_ref().map(|i| i.check()) {
        c.report("imperfections".into(), e);
    }
    c.out
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The problems found so far on a level whose surface has a size.
struct Checker<'a> {
    level: &'a Level,
    out: Vec<Problem>,
}

impl Checker<'_> {
    fn report(&mut self, item: String, message: String) {
        self.out.push(Problem {
            location: None,
            item,
            message,
        })
    }

    /// Whether `p` lies on the surface, at least `margin` from its edges.
    fn inside(&self, p: Vec2, margin: f64) -> bool {
        let [w, d] = self.level.surface;
        p[0] >= margin - EPS
            && p[0] <= w - margin + EPS
            && p[1] >= margin - EPS
            && p[1] <= d - margin + EPS
    }

    fn outside_msg(&self, p: Vec2) -> String {
        let [w, d] = self.level.surface;
        format!("({}, {}) lies outside the {w} × {d} m surface", p[0], p[1])
    }

    /// A point that must be finite and on the surface; whether it is.
    fn check_point(&mut self, item: String, p: Vec2) -> bool {
        if !finite(&p) {
            self.report(item, "every number must be finite (no NaN or inf)".into());
            return false;
        }
        if !self.inside(p, 0.0) {
            let message = self.outside_msg(p);
            self.report(item, message);
            return false;
        }
        true
    }

    fn walls(&mut self) {
        for (i, wall) in self.level.walls.iter().enumerate() {
            let item = format!("wall {i}");
            if !finite(&[
                wall.from[0],
                wall.from[1],
                wall.to[0],
                wall.to[1],
                wall.thickness,
                wall.height,
            ]) {
                self.report(item, "every number must be finite (no NaN or inf)".into());
                continue;
            }
            if wall.thickness <= 0.0 || wall.height <= 0.0 {
                self.report(
                    item.clone(),
                    format!(
                        "thickness and height must be positive, got {} and {} m",
                        wall.thickness, wall.height
                    ),
                );
            }
            if distance(wall.from, wall.to) <= 0.0 {
                self.report(item.clone(), "from and to are the same point".into());
            }
            for p in [wall.from, wall.to] {
                if !self.inside(p, 0.0) {
                    let message = format!("end {}", self.outside_msg(p));
                    self.report(item.clone(), message);
                }
            }
        }
    }

    fn holes(&mut self) {
        let holes = &self.level.holes;
        for (i, hole) in holes.iter().enumerate() {
            let item = format!("hole {i}");
            if !finite(&[hole.centre[0], hole.centre[1], hole.radius]) {
                self.report(item, "every number must be finite (no NaN or inf)".into());
                continue;
            }
            if hole.radius <= 0.0 {
                self.report(
                    item.clone(),
                    format!("radius must be positive, got {} m", hole.radius),
                );
                continue;
            }
            if !self.inside(hole.centre, hole.radius) {
                let message = format!(
                    "centre {} or too close to its edge for radius {} m",
                    self.outside_msg(hole.centre),
                    hole.radius
                );
                self.report(item.clone(), message);
            }
            for (j, other) in holes.iter().enumerate().skip(i + 1) {
                if other.radius > 0.0
                    && distance(hole.centre, other.centre) < hole.radius + other.radius - EPS
                {
                    self.report(item.clone(), format!("overlaps hole {j}"));
                }
            }
        }
    }

    fn start_and_goal(&mut self) {
        let level = self.level;
        if self.check_point("start".into(), level.start) {
            for (j, hole) in level.holes.iter().enumerate() {
                if distance(level.start, hole.centre) < hole.radius {
                    self.report("start".into(), format!("lies inside hole {j}"));
                }
            }
            for (j, wall) in level.walls.iter().enumerate() {
                if point_segment_distance(level.start, wall.from, wall.to) < wall.thickness / 2.0 {
                    self.report("start".into(), format!("lies inside wall {j}"));
                }
            }
        }
        if self.check_point("goal".into(), level.goal.centre)
            && !(level.goal.radius > 0.0 && level.goal.radius.is_finite())
        {
            self.report(
                "goal".into(),
                format!(
                    "radius must be positive and finite, got {} m",
                    level.goal.radius
                ),
            );
        }
    }

    fn path(&mut self) {
        let level = self.level;
        if level.path.len() < 2 {
            self.report(
                "path".into(),
                format!("needs at least 2 points, has {}", level.path.len()),
            );
        }
        let mut path_ok = true;
        for (i, p) in level.path.iter().enumerate() {
            path_ok &= self.check_point(format!("path point {i}"), *p);
        }
        if !path_ok {
            return;
        }
        for (i, seg) in level.path.windows(2).enumerate() {
            for (j, wall) in level.walls.iter().enumerate() {
                if wall.thickness > 0.0
                    && segment_segment_distance(seg[0], seg[1], wall.from, wall.to)
                        < wall.thickness / 2.0
                {
                    self.report(
                        format!("path point {i}"),
                        format!("the segment to point {} crosses wall {j}", i + 1),
                    );
                }
            }
        }
    }

    fn markers(&mut self) {
        let level = self.level;
        let mut markers_ok = level.markers.len() == 4;
        if !markers_ok {
            self.report(
                "markers".into(),
                format!(
                    "needs exactly 4 markers (red, green, blue, yellow), has {}",
                    level.markers.len()
                ),
            );
        }
        // Markers sit on the plate or on the frame around it (up to FRAME_WIDTH outside the
        // surface), where the ball cannot cover them.
        for (i, m) in level.markers.iter().enumerate() {
            let item = format!("marker {i}");
            if !finite(m) {
                self.report(item, "every number must be finite (no NaN or inf)".into());
                markers_ok = false;
            } else if !self.inside(*m, -FRAME_WIDTH) {
                self.report(
                    item,
                    format!(
                        "({}, {}) lies more than {FRAME_WIDTH} m outside the surface",
                        m[0], m[1]
                    ),
                );
                markers_ok = false;
            }
        }
        if !markers_ok {
            return;
        }
        let [w, d] = level.surface;
        let m = &level.markers;
        for a in 0..4 {
            for b in a + 1..4 {
                for c in b + 1..4 {
                    let (u, v) = (sub(m[b], m[a]), sub(m[c], m[a]));
                    let area2 = (u[0] * v[1] - u[1] * v[0]).abs();
                    // Three nearly collinear markers make the homography ill-conditioned.
                    if area2 < 0.01 * w * d {
                        self.report(
                            format!("marker {c}"),
                            format!("markers {a}, {b} and {c} are (nearly) collinear or coincide"),
                        );
                    }
                }
            }
        }
    }

    fn unevenness(&mut self) {
        let uneven = &self.level.unevenness;
        if !uneven.warp.is_finite() || uneven.warp.abs() > 0.005 {
            self.report(
                "unevenness".into(),
                format!(
                    "warp must be finite and at most 5 mm, got {} m",
                    uneven.warp
                ),
            );
        }
        for (i, b) in uneven.bumps.iter().enumerate() {
            if !finite(&[b.centre[0], b.centre[1], b.radius, b.height])
                || b.radius <= 0.0
                || b.height.abs() > 0.005
            {
                self.report(
                    format!("bump {i}"),
                    format!(
                        "needs finite numbers, a positive radius and |height| ≤ 5 mm, got radius {} m, height {} m",
                        b.radius, b.height
                    ),
                );
            } else if !self.inside(b.centre, 0.0) {
                let message = self.outside_msg(b.centre);
                self.report(format!("bump {i}"), message);
            }
        }
    }

    fn perturbations(&mut self) {
        let level = self.level;
        for (i, p) in level.perturbations.iter().enumerate() {
            let item = format!("perturbation {i}");
            let (lo, hi) = (p.region.min, p.region.max);
            if !lo.iter().chain(&hi).all(|v| v.is_finite()) {
                self.report(item, "region corners must be finite".into());
            } else if !(lo[0] < hi[0] && lo[1] < hi[1]) {
                self.report(item, format!("region min {lo:?} must be below max {hi:?}"));
            } else if !(self.inside(lo, 0.0) && self.inside(hi, 0.0)) {
                self.report(
                    item,
                    format!(
                        "region {lo:?}..{hi:?} must lie on the surface (0..{}, 0..{} m)",
                        level.surface[0], level.surface[1]
                    ),
                );
            } else {
                match p.effect {
                    Effect::Offset(u) if !(u.is_finite() && u.abs() < 1.0) => self.report(
                        item,
                        format!("offset must be finite and below 1 rad, got {u}"),
                    ),
                    Effect::Gain(k) if !(k.is_finite() && k.abs() <= 10.0) => {
                        self.report(item, format!("gain must be finite and within ±10, got {k}"))
                    }
                    _ => {}
                }
            }
        }
    }
}
