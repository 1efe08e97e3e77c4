//! Room past the holes: the level's route is moved sideways, away from the holes it passes
//! close to, as far as the walls and a bound on the shift allow. The measured BRIO routes are
//! traced by hand and pass some holes with 2.5–6 mm between the ball and the edge where 15 mm was
//! to be had (brio-hard at (0.247, 0.045), midway between two holes 45 mm apart but 5.5 mm from
//! the upper one); a ball tracked to within a few millimetres falls there.
//!
//! The shift is a field of offsets along the resampled route, relaxed under three pulls: holes
//! whose edge is nearer than `hole_reach` push the route away, walls and the rim nearer than
//! `wall_room` push it back, and the offsets of neighbours pull together so the route stays
//! smooth. Where nothing is near, the offset stays exactly zero and the route its own.

use serde::{Deserialize, Serialize};

use crate::level::WallMap;
use crate::level::geometry::{distance, point_at_arc_length};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClearanceConfig {
    /// Holes whose edge is nearer the route than this (metres, from the ball's centre) push it.
    pub hole_reach: f64,
    /// Room kept between the ball and walls or the rim, metres.
    pub wall_room: f64,
    /// Largest sideways shift of the route, metres.
    pub max_shift: f64,
}

impl Default for ClearanceConfig {
    /// The shift's bound from the boards' geometry (corridors 25–30 mm wide, the ball 12 mm); the
    /// reach chosen on brio-hard: a far reach pushes the route against walls, where the ball
    /// bounces (docs/tuning.md#route-clearance).
    fn default() -> Self {
        ClearanceConfig {
            hole_reach: 0.009,
            wall_room: 0.003,
            max_shift: 0.010,
        }
    }
}

/// Spacing of the resampled route, metres.
const SPACING: f64 = 0.002;
const ITERATIONS: usize = 400;
/// Step of the relaxation (per metre of push) and weight of the smoothing between neighbours.
const STEP: f64 = 0.2;
const SMOOTHING: f64 = 0.5;
const SMOOTHING_PASSES: usize = 8;
/// Push of a wall per metre it is nearer than `wall_room`, against a hole's one.
const WALL_STIFFNESS: f64 = 2.0;

/// `path` moved away from `holes` (centre, radius) within `walls`; the path itself when no
/// hole is near it. The first and last points stay where they are (the start and the goal).
pub fn clear_of_holes(
    path: &[[f64; 2]],
    holes: &[([f64; 2], f64)],
    walls: &WallMap,
    config: &ClearanceConfig,
) -> Vec<[f64; 2]> {
    let length: f64 = path.windows(2).map(|w| distance(w[0], w[1])).sum();
    // (A NaN length, from a broken path, leaves the path as it is too.)
    if holes.is_empty() || path.len() < 2 || length.is_nan() || length <= 2.0 * SPACING {
        return path.to_vec();
    }
    let n = (length / SPACING).ceil() as usize + 1;
    let mut base: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let s = (i as f64 * length / (n - 1) as f64).min(length);
            point_at_arc_length(path, s).unwrap_or(path[0])
        })
        .collect();
    // The ends exactly (the start and the goal), not as the arithmetic of arc lengths puts them.
    base[0] = path[0];
    base[n - 1] = path[path.len() - 1];
    let push = |p: [f64; 2]| -> [f64; 2] {
        let mut f = [0.0; 2];
        for &(c, r) in holes {
            let d = distance(p, c);
            let edge = d - r;
            if edge < config.hole_reach && d > 1e-9 {
                let k = config.hole_reach - edge;
                f[0] += k * (p[0] - c[0]) / d;
                f[1] += k * (p[1] - c[1]) / d;
            }
        }
        let (room, away) = walls.room(p);
        if room < config.wall_room {
            // Walls push twice as hard as holes; where a hole faces a wall the route may still
            // graze it. A much stiffer wall makes this explicit relaxation unstable
            // (docs/tuning.md#route-clearance).
            let k = WALL_STIFFNESS * (config.wall_room - room);
            f[0] += k * away[0];
            f[1] += k * away[1];
        }
        f
    };
    let mut offset = vec![[0.0f64; 2]; n];
    for _ in 0..ITERATIONS {
        let previous = offset.clone();
        for i in 1..n - 1 {
            let p = [base[i][0] + previous[i][0], base[i][1] + previous[i][1]];
            let f = push(p);
            let mut o = previous[i];
            for k in 0..2 {
                let neighbours = (previous[i - 1][k] + previous[i + 1][k]) / 2.0;
                o[k] += STEP * f[k] + SMOOTHING * (neighbours - o[k]);
            }
            let shift = o[0].hypot(o[1]);
            if shift > config.max_shift {
                o = [
                    o[0] * config.max_shift / shift,
                    o[1] * config.max_shift / shift,
                ];
            }
            offset[i] = o;
        }
    }
    if offset.iter().all(|o| *o == [0.0, 0.0]) {
        return path.to_vec();
    }
    // The pushes switch between walls from one sample to the next; a few passes of a binomial
    // filter take out the ripple they leave (about a millimetre, well inside the wall room).
    for _ in 0..SMOOTHING_PASSES {
        let previous = offset.clone();
        for i in 1..n - 1 {
            for k in 0..2 {
                offset[i][k] =
                    (previous[i - 1][k] + 2.0 * previous[i][k] + previous[i + 1][k]) / 4.0;
            }
        }
    }
    base.iter()
        .zip(&offset)
        .map(|(b, o)| [b[0] + o[0], b[1] + o[1]])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::level::walls::bare_level;

    fn open_board() -> WallMap {
        WallMap::for_level(&bare_level([0.3, 0.2], Vec::new()), 0.006)
    }

    fn room_to(path: &[[f64; 2]], hole: ([f64; 2], f64)) -> f64 {
        let (c, r) = hole;
        (0..=1000)
            .map(|i| {
                let s =
                    i as f64 / 1000.0 * path.windows(2).map(|w| distance(w[0], w[1])).sum::<f64>();
                distance(point_at_arc_length(path, s).unwrap(), c) - r
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_route_past_a_hole_moves_away_from_it_and_keeps_its_ends() {
        let path = [[0.02, 0.1], [0.28, 0.1]];
        let hole = ([0.15, 0.113], 0.0075);
        let cleared = clear_of_holes(&path, &[hole], &open_board(), &ClearanceConfig::default());
        let before = room_to(&path, hole);
        let after = room_to(&cleared, hole);
        assert!((before - 0.0055).abs() < 1e-6);
        assert!(after > before + 0.0025, "room {before} -> {after}");
        assert_eq!(cleared[0], path[0]);
        assert_eq!(*cleared.last().unwrap(), path[1]);
        // Smooth: no step between neighbours much larger than the spacing.
        for w in cleared.windows(2) {
            assert!(distance(w[0], w[1]) < 2.0 * SPACING, "{w:?}");
        }
    }

    #[test]
    fn a_route_midway_between_two_holes_stays_and_one_far_from_holes_is_unchanged() {
        let path = vec![[0.02, 0.1], [0.28, 0.1]];
        let pair = [([0.15, 0.115], 0.0075), ([0.15, 0.085], 0.0075)];
        let cleared = clear_of_holes(&path, &pair, &open_board(), &ClearanceConfig::default());
        assert!(cleared.iter().all(|p| (p[1] - 0.1).abs() < 1e-9));
        let far = [([0.15, 0.16], 0.0075)];
        assert_eq!(
            clear_of_holes(&path, &far, &open_board(), &ClearanceConfig::default()),
            path
        );
    }

    #[test]
    fn the_rim_stops_the_shift() {
        // A hole above a route 10 mm from the lower rim: pushed down, it keeps 3 mm of room.
        let path = [[0.02, 0.016], [0.28, 0.016]];
        let hole = ([0.15, 0.027], 0.0075);
        let cleared = clear_of_holes(&path, &[hole], &open_board(), &ClearanceConfig::default());
        let lowest = cleared.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        assert!(lowest > 0.006 + 0.002, "lowest {lowest}");
        assert!(lowest < 0.0155, "moved down: {lowest}");
    }
}
