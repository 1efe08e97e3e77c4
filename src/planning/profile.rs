//! The speed along the path, as a player plays a maze: slower into corners (from the path's
//! curvature) and past holes (from the distance to the nearest hole's edge), as fast as the top
//! speed on open straights, and braking ahead of a slow part rather than in it.

use serde::{Deserialize, Serialize};

use crate::level::geometry::{distance, point_at_arc_length};

/// How the speed follows the path: the top speed on straights, √(a·r) on a bend of radius r, slower
/// past holes, braking ahead of each slow part (docs/tuning.md#profileconfigdefault).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProfileConfig {
    /// Sideways acceleration a turn may ask of the ball, m/s²: v ≤ √(a·r) on a bend of radius r.
    pub lateral_accel: f64,
    /// Deceleration ahead of a slow part, m/s²: v² ≤ v_ahead² + 2·a·distance.
    pub braking_accel: f64,
    /// The slowest speed anywhere, m/s (so a run always progresses).
    pub min_speed: f64,
    /// Within this distance of a hole's edge (metres, from the path) the speed is `min_speed`;
    /// beyond it the speed may rise by `hole_gain` (m/s per metre of gap): a deviation grows with
    /// the speed, so the speed is kept in proportion to the room the hole leaves.
    pub hole_slow: f64,
    pub hole_gain: f64,
    /// Half the arc length over which the heading change is measured for the curvature, metres.
    pub curvature_window: f64,
}

impl Default for ProfileConfig {
    fn default() -> Self {
        ProfileConfig {
            lateral_accel: 0.3,
            braking_accel: 0.15,
            min_speed: 0.02,
            hole_slow: 0.006,
            hole_gain: 4.0,
            curvature_window: 0.01,
        }
    }
}

/// Spacing of the profile's samples along the path, metres.
const STEP: f64 = 0.001;

/// The speed limit at every millimetre of the path, braked for each direction of travel. The
/// top speed is applied when asked (`speed_at`): braking to a limit commutes with a constant cap,
/// so race mode can change the top speed without recomputing the profile.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    /// Limits braked for forward runs, indexed by arc length from the path's first point.
    forward: Vec<f64>,
    /// The same for reverse runs, same indexing.
    reverse: Vec<f64>,
    length: f64,
}

impl SpeedProfile {
    /// The profile of `path` past holes given as (centre, radius).
    pub fn new(path: &[[f64; 2]], holes: &[([f64; 2], f64)], config: &ProfileConfig) -> Self {
        let length: f64 = path.windows(2).map(|w| distance(w[0], w[1])).sum();
        let n = (length / STEP).ceil() as usize + 1;
        let at = |s: f64| point_at_arc_length(path, s.clamp(0.0, length)).unwrap_or([0.0; 2]);
        let limit: Vec<f64> = (0..n)
            .map(|i| {
                let s = (i as f64 * STEP).min(length);
                let p = at(s);
                let curve = curvature_limit(
                    at(s - config.curvature_window),
                    p,
                    at(s + config.curvature_window),
                    config,
                );
                curve
                    .min(hole_limit(p, holes, config))
                    .max(config.min_speed)
            })
            .collect();
        let mut forward = limit.clone();
        let mut reverse = limit;
        let reach = 2.0 * config.braking_accel * STEP;
        // Forward runs brake ahead of what lies at larger arc length, reverse runs the other way.
        for i in (0..n.saturating_sub(1)).rev() {
            forward[i] = forward[i].min((forward[i + 1].powi(2) + reach).sqrt());
        }
        for i in 1..n {
            reverse[i] = reverse[i].min((reverse[i - 1].powi(2) + reach).sqrt());
        }
        SpeedProfile {
            forward,
            reverse,
            length,
        }
    }

    /// The speed at arc length `s` from the path's first point, for a run going `forward` or
    /// not, capped at `top`.
    pub fn speed_at(&self, s: f64, forward: bool, top: f64) -> f64 {
        let limits = if forward {
            &self.forward
        } else {
            &self.reverse
        };
        let i = ((s / STEP).round().max(0.0) as usize).min(limits.len().saturating_sub(1));
        limits.get(i).map_or(top, |v| v.min(top))
    }

    /// Seconds to travel the whole path at the profile's speed capped at `top`.
    pub fn duration_s(&self, forward: bool, top: f64) -> f64 {
        let limits = if forward {
            &self.forward
        } else {
            &self.reverse
        };
        // Sample i stands for the millimetre after it; the last one, for what is left.
        let n = limits.len();
        let rest = self.length - (n.saturating_sub(1)) as f64 * STEP;
        limits
            .iter()
            .enumerate()
            .map(|(i, v)| if i + 1 < n { STEP } else { rest.max(0.0) } / v.min(top))
            .sum()
    }
}

/// The fastest speed through the bend at `b` (from `a` to `c`): √(a_lat·r), with r from the
/// heading change over the arc between them.
fn curvature_limit(a: [f64; 2], b: [f64; 2], c: [f64; 2], config: &ProfileConfig) -> f64 {
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
    let (lu, lv) = (u[0].hypot(u[1]), v[0].hypot(v[1]));
    if lu < 1e-9 || lv < 1e-9 {
        return f64::INFINITY;
    }
    let turn = (u[0] * v[1] - u[1] * v[0])
        .atan2(u[0] * v[0] + u[1] * v[1])
        .abs();
    if turn < 1e-9 {
        return f64::INFINITY;
    }
    let radius = (lu + lv) / turn;
    (config.lateral_accel * radius).sqrt()
}

/// The speed allowed at `p` by the nearest hole's edge: the slowest within `hole_slow`, rising
/// linearly with the gap beyond it.
fn hole_limit(p: [f64; 2], holes: &[([f64; 2], f64)], config: &ProfileConfig) -> f64 {
    let clearance = holes
        .iter()
        .map(|&(c, r)| distance(p, c) - r)
        .fold(f64::INFINITY, f64::min);
    config.min_speed + config.hole_gain * (clearance - config.hole_slow).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.2 m straight, a right-angle corner, 0.2 m straight.
    fn corner() -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [0.2, 0.0], [0.2, 0.2]]
    }

    #[test]
    fn slows_into_a_corner_and_brakes_ahead_of_it() {
        let config = ProfileConfig::default();
        let p = SpeedProfile::new(&corner(), &[], &config);
        let top = 0.2;
        let straight = p.speed_at(0.05, true, top);
        let before = p.speed_at(0.19, true, top);
        let at = p.speed_at(0.2, true, top);
        assert_eq!(straight, top);
        assert!(at < 0.5 * top, "{at}");
        // Braking starts before the corner, not in it; past it the speed rises again.
        assert!(at < before && before < straight, "{before}");
        let leaving = p.speed_at(0.205, true, top);
        assert!(leaving > at && leaving < top, "{leaving}");
        assert_eq!(p.speed_at(0.25, true, top), top);
        // √(a·r) with r = 2w / (π/2).
        let r = 2.0 * config.curvature_window / std::f64::consts::FRAC_PI_2;
        assert!(
            (at - (config.lateral_accel * r).sqrt()).abs() < 0.002,
            "{at}"
        );
    }

    #[test]
    fn braking_follows_the_direction_of_travel() {
        let p = SpeedProfile::new(&corner(), &[], &ProfileConfig::default());
        // 15 mm before the corner going forward is 15 mm after it going in reverse.
        let fwd = p.speed_at(0.185, true, 0.1);
        let rev = p.speed_at(0.215, false, 0.1);
        assert!((fwd - rev).abs() < 1e-9);
        assert!(p.speed_at(0.185, false, 0.1) > fwd);
    }

    #[test]
    fn slows_past_a_hole_and_not_far_from_it() {
        let config = ProfileConfig::default();
        let path = [[0.0, 0.0], [0.4, 0.0]];
        // A hole whose edge is 5 mm from the path at x = 0.2.
        let p = SpeedProfile::new(&path, &[([0.2, 0.0125], 0.0075)], &config);
        assert!((p.speed_at(0.2, true, 0.1) - config.min_speed).abs() < 1e-9);
        assert_eq!(p.speed_at(0.02, true, 0.1), 0.1);
        assert_eq!(p.speed_at(0.38, true, 0.1), 0.1);
        // The duration is longer than at the top speed throughout.
        assert!(p.duration_s(true, 0.1) > 0.4 / 0.1 + 0.1);
    }

    #[test]
    fn a_straight_path_runs_at_the_top_speed() {
        let p = SpeedProfile::new(&[[0.0, 0.0], [0.3, 0.0]], &[], &ProfileConfig::default());
        for k in 0..=30 {
            assert_eq!(p.speed_at(0.01 * k as f64, k % 2 == 0, 0.07), 0.07);
        }
        assert!((p.duration_s(true, 0.07) - 0.3 / 0.07).abs() < 1e-9);
    }
}
