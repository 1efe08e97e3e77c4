//! How far the ball is from anything but the open plate: the distance its surface can roll
//! before it may touch a wall or the rim, or its centre reach a hole's opening. A grid of exact
//! distances, read as a lower bound, decides where exact rolling may take the ball.

use super::plate::hole_opening_radius;
use crate::level::Level;

/// Side of a grid cell, metres.
const CELL: f64 = 0.001;

/// The clearance over the plate, sampled at cell centres.
#[derive(Debug, Clone)]
pub struct Clearance {
    nx: usize,
    ny: usize,
    values: Vec<f32>,
}

impl Clearance {
    pub fn new(level: &Level, ball_radius: f64) -> Clearance {
        let [w, d] = level.surface;
        let nx = (w / CELL).ceil().max(1.0) as usize;
        let ny = (d / CELL).ceil().max(1.0) as usize;
        let mut values = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let p = [(i as f64 + 0.5) * CELL, (j as f64 + 0.5) * CELL];
                values.push(exact(level, ball_radius, p) as f32);
            }
        }
        Clearance { nx, ny, values }
    }

    /// No open plate anywhere.
    pub fn none() -> Clearance {
        Clearance {
            nx: 0,
            ny: 0,
            values: Vec::new(),
        }
    }

    /// A lower bound on the clearance at `p` (board frame), metres; negative off the grid.
    pub fn at(&self, p: [f64; 2]) -> f64 {
        let (i, j) = ((p[0] / CELL).floor(), (p[1] / CELL).floor());
        if !(i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny) {
            return -1.0;
        }
        // The exact clearance changes by at most the distance moved: at most half a cell's
        // diagonal from the cell's centre.
        f64::from(self.values[j as usize * self.nx + i as usize])
            - CELL * std::f64::consts::FRAC_1_SQRT_2
    }
}

/// The clearance at `p`: the least of the ball's surface to each wall (a capsule around it,
/// which holds the wall's box) and to the rim, and of its centre to each hole's opening.
pub fn exact(level: &Level, ball_radius: f64, p: [f64; 2]) -> f64 {
    let [w, d] = level.surface;
    let mut c = p[0].min(w - p[0]).min(p[1]).min(d - p[1]) - ball_radius;
    for wall in &level.walls {
        let (a, b) = (wall.from, wall.to);
        let reach = wall.thickness / 2.0 + ball_radius;
        // The segment is no nearer than its bounding box: skip a wall that cannot lower c.
        let gap_x = (a[0].min(b[0]) - p[0]).max(p[0] - a[0].max(b[0]));
        let gap_y = (a[1].min(b[1]) - p[1]).max(p[1] - a[1].max(b[1]));
        if gap_x.max(gap_y) - reach >= c {
            continue;
        }
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len2 = ex * ex + ey * ey;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (qx, qy) = (a[0] + t * ex - p[0], a[1] + t * ey - p[1]);
        c = c.min(qx.hypot(qy) - wall.thickness / 2.0 - ball_radius);
    }
    for hole in &level.holes {
        let (dx, dy) = (p[0] - hole.centre[0], p[1] - hole.centre[1]);
        let opening = hole_opening_radius(hole.radius);
        if dx.abs().max(dy.abs()) - opening >= c {
            continue;
        }
        c = c.min(dx.hypot(dy) - opening);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::level::find_level;
    use proptest::prelude::*;

    static HARD: std::sync::LazyLock<(Level, Clearance)> = std::sync::LazyLock::new(|| {
        let level = find_level("brio-hard").unwrap();
        let grid = Clearance::new(&level, 0.006);
        (level, grid)
    });

    proptest! {
        #[test]
        fn the_grid_never_claims_more_room_than_there_is(x in 0.0..1.0f64, y in 0.0..1.0f64) {
            let (level, grid) = &*HARD;
            let p = [x * level.surface[0], y * level.surface[1]];
            let (bound, truth) = (grid.at(p), exact(level, 0.006, p));
            prop_assert!(bound <= truth + 1e-6, "{bound} > {truth}");
            prop_assert!(bound >= truth - 2.0 * CELL, "{bound} far below {truth}");
        }
    }

    #[test]
    fn beside_a_wall_the_clearance_is_the_gap_to_it() {
        let level = find_level("brio-hard").unwrap();
        let wall = &level.walls[0];
        let mid = [
            (wall.from[0] + wall.to[0]) / 2.0,
            (wall.from[1] + wall.to[1]) / 2.0,
        ];
        assert!(exact(&level, 0.006, mid) < 0.0);
        assert_eq!(Clearance::new(&level, 0.006).at([-0.01, 0.05]), -1.0);
    }
}
