//! Where on the board each axis's command acts negated, as the estimator has found it: per
//! position cell, the ticks its sign-tolerant pair followed the negated filter against all its
//! ticks there. The pair alone answers only for the moment, some ticks after the ball crossed
//! into a reversed region (it needs the innovations to tell); the map answers the moment the
//! ball arrives where the sign was found before, so a controller can push the right way at once
//! and a learner can learn the command as it acts (see `learning::plugin`).

use std::collections::HashMap;

/// Side of a cell, metres. LWPR-4 beside the map in 2b, tuning seeds 101–105, late runs
/// finished of 150 (with [`MIN_TICKS`] at 25): 0.005 m 146, 0.01 m 140, 0.02 m 150; at 10
/// ticks, 0.01 m 150 (3.4 mm), 0.02 m 149 (3.1 mm).
pub const CELL_M: f64 = 0.01;
/// Ticks a cell must have seen before its majority counts (an unseen cell: the command acts as
/// given). Same runs as [`CELL_M`], at 0.01 m: 3 ticks 148, 10 150, 25 140, 100 138.
pub const MIN_TICKS: u32 = 10;

/// Per cell and axis, ticks found negated; per cell, ticks seen.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SignMap {
    cells: HashMap<(i64, i64), ([u32; 2], u32)>,
}

impl SignMap {
    fn cell(position: [f64; 2]) -> Option<(i64, i64)> {
        position.iter().all(|p| p.is_finite()).then(|| {
            (
                (position[0] / CELL_M).floor() as i64,
                (position[1] / CELL_M).floor() as i64,
            )
        })
    }

    /// One tick of the estimator with the ball at `position`: per axis, whether the command
    /// appeared to act negated.
    pub fn observe(&mut self, position: [f64; 2], negated: [bool; 2]) {
        let Some(cell) = Self::cell(position) else {
            return;
        };
        let (counts, ticks) = self.cells.entry(cell).or_insert(([0; 2], 0));
        *ticks = ticks.saturating_add(1);
        for (count, negated) in counts.iter_mut().zip(negated) {
            *count = count.saturating_add(u32::from(negated));
        }
    }

    /// The sign each axis's command acts with at `position`: −1 where most of the cell's ticks
    /// found it negated, else +1 (and +1 in a cell seen fewer than [`MIN_TICKS`] times).
    pub fn sign_at(&self, position: [f64; 2]) -> [f64; 2] {
        match Self::cell(position).and_then(|c| self.cells.get(&c)) {
            Some(&(counts, ticks)) if ticks >= MIN_TICKS => counts.map(|c| {
                if 2 * u64::from(c) > u64::from(ticks) {
                    -1.0
                } else {
                    1.0
                }
            }),
            _ => [1.0, 1.0],
        }
    }

    /// Forgets everything (another board).
    pub fn clear(&mut self) {
        self.cells.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unseen_board_acts_as_given() {
        let map = SignMap::default();
        assert_eq!(map.sign_at([0.1, 0.1]), [1.0, 1.0]);
        assert_eq!(map.sign_at([f64::NAN, 0.1]), [1.0, 1.0]);
    }

    #[test]
    fn a_region_found_reversed_on_one_axis_answers_negated_there_only() {
        let mut map = SignMap::default();
        for i in 0..200 {
            let x = 0.005 + 0.0001 * f64::from(i % 40);
            // Bottom half reversed on the outer axis, with the estimator's occasional misreading.
            map.observe([x, 0.05], [i % 7 != 0, false]);
            map.observe([x, 0.15], [i % 9 == 0, false]);
        }
        assert_eq!(map.sign_at([0.006, 0.051]), [-1.0, 1.0]);
        assert_eq!(map.sign_at([0.006, 0.151]), [1.0, 1.0]);
        // A cell next to the seen ones is unseen.
        assert_eq!(map.sign_at([0.025, 0.05]), [1.0, 1.0]);
        map.clear();
        assert_eq!(map.sign_at([0.006, 0.051]), [1.0, 1.0]);
    }

    #[test]
    fn a_cell_answers_only_after_enough_ticks_and_a_non_finite_position_is_ignored() {
        let mut map = SignMap::default();
        for _ in 0..MIN_TICKS - 1 {
            map.observe([0.1, 0.1], [true, true]);
        }
        map.observe([f64::NAN, 0.1], [true, true]);
        assert_eq!(map.sign_at([0.1, 0.1]), [1.0, 1.0]);
        map.observe([0.1, 0.1], [true, true]);
        assert_eq!(map.sign_at([0.1, 0.1]), [-1.0, -1.0]);
    }
}
