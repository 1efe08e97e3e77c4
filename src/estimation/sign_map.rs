//! Where on the board each axis's command acts negated, as the estimator has found it: per
//! position cell, the ticks its sign-tolerant pair followed the negated filter against all its
//! ticks there. The pair alone answers only for the moment, some ticks after the ball crossed
//! into a reversed region (it needs the innovations to tell); the map answers the moment the
//! ball arrives where the sign was found before, so a controller can push the right way at once
//! and a learner can learn the command as it acts (see `learning::plugin`). A cell that holds
//! both signs (a reversal's edge runs through it) answers from its finer cells. The pair's
//! verdict lags the ball, so each tick's verdict is tallied where the ball was some ticks before.

use std::collections::{HashMap, VecDeque};

/// Side of the map's cells, metres (docs/tuning.md#cell_m-and-min_ticks).
pub const CELL_M: f64 = 0.01;
/// Side of the finer cells that place an edge inside a cell holding both signs: a reversal's edge
/// can run through a cell, and with cells alone the forward runs overshot the bend there
/// (docs/tuning.md#fine_cell_m-and-mixed_share).
pub const FINE_CELL_M: f64 = 0.00125;
/// A cell holds both signs on an axis when between this share and its complement of its ticks found
/// the command negated; elsewhere its finer cells are not asked (on a maze, with no reversal, they
/// answered falsely where the ball had rested at walls;
/// docs/tuning.md#fine_cell_m-and-mixed_share).
pub const MIXED_SHARE: f64 = 0.2;
/// Ticks a cell (fine or not) must have seen before its majority counts (an unseen cell: the
/// command acts as given; docs/tuning.md#cell_m-and-min_ticks).
pub const MIN_TICKS: u32 = 10;

/// Ticks by which the pair's verdict lags the ball: the command shows in the measured motion only
/// after the servo's lag and the sensing latency, and the pair switches only when the innovations
/// (about 10 ticks of memory) say so; tallied where the ball is, a verdict marks the cells past a
/// reversal's edge with the sign before it (docs/tuning.md#verdict_lag_ticks).
pub const VERDICT_LAG_TICKS: usize = 10;

/// The map's chosen constants (the protocol's `estimator.sign_map`; each left out takes the
/// default above).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SignMapTuning {
    /// [`CELL_M`].
    pub cell_m: f64,
    /// [`FINE_CELL_M`].
    pub fine_cell_m: f64,
    /// [`MIXED_SHARE`].
    pub mixed_share: f64,
    /// [`MIN_TICKS`].
    pub min_ticks: u32,
    /// [`VERDICT_LAG_TICKS`].
    pub verdict_lag_ticks: usize,
}

impl Default for SignMapTuning {
    fn default() -> Self {
        SignMapTuning {
            cell_m: CELL_M,
            fine_cell_m: FINE_CELL_M,
            mixed_share: MIXED_SHARE,
            min_ticks: MIN_TICKS,
            verdict_lag_ticks: VERDICT_LAG_TICKS,
        }
    }
}

impl SignMapTuning {
    /// What no map can be kept by, named by its entry under `sign_map.`.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [("cell_m", self.cell_m), ("fine_cell_m", self.fine_cell_m)] {
            if !(v.is_finite() && v > 1e-5) {
                return Err(format!(
                    "sign_map.{name} is {v}; it must be above 0.00001 m"
                ));
            }
        }
        if !(0.0..0.5).contains(&self.mixed_share) {
            return Err(format!(
                "sign_map.mixed_share is {}; it must be at least 0 and below 0.5",
                self.mixed_share
            ));
        }
        if self.verdict_lag_ticks > 500 {
            return Err(format!(
                "sign_map.verdict_lag_ticks is {}; at most 500",
                self.verdict_lag_ticks
            ));
        }
        Ok(())
    }
}

/// Ticks of one cell: per axis those found negated, and all.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Tally {
    negated: [u32; 2],
    ticks: u32,
}

impl Tally {
    fn add(&mut self, negated: [bool; 2]) {
        self.ticks = self.ticks.saturating_add(1);
        for (count, negated) in self.negated.iter_mut().zip(negated) {
            *count = count.saturating_add(u32::from(negated));
        }
    }

    /// Per axis, the share of its ticks found negated (when it has seen `min_ticks`).
    fn shares(&self, min_ticks: u32) -> Option<[f64; 2]> {
        (self.ticks >= min_ticks)
            .then(|| self.negated.map(|c| f64::from(c) / f64::from(self.ticks)))
    }
}

/// Negated where more than half the ticks found it so; demanding a larger share did not help
/// against 2a's false reversed cells (docs/tuning.md#the-majority-share).
fn majority(shares: [f64; 2]) -> [f64; 2] {
    shares.map(|s| if s > 0.5 { -1.0 } else { 1.0 })
}

/// Per cell and per fine cell, the ticks seen and those found negated.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SignMap {
    tuning: SignMapTuning,
    cells: HashMap<(i64, i64), Tally>,
    fine: HashMap<(i64, i64), Tally>,
    /// Where the ball was over the last [`VERDICT_LAG_TICKS`] ticks, the oldest first.
    trail: VecDeque<[f64; 2]>,
}

impl SignMap {
    /// An empty map kept by `tuning`.
    pub fn new(tuning: SignMapTuning) -> SignMap {
        SignMap {
            tuning,
            ..SignMap::default()
        }
    }

    fn cell(position: [f64; 2], side: f64) -> Option<(i64, i64)> {
        position.iter().all(|p| p.is_finite()).then(|| {
            (
                (position[0] / side).floor() as i64,
                (position[1] / side).floor() as i64,
            )
        })
    }

    /// One tick of the estimator with the ball at `position`: per axis, whether the command
    /// appeared to act negated. The verdict is tallied where the ball was
    /// [`VERDICT_LAG_TICKS`] ticks before (none until the trail is that long).
    pub fn observe(&mut self, position: [f64; 2], negated: [bool; 2]) {
        self.trail.push_back(position);
        if self.trail.len() > self.tuning.verdict_lag_ticks
            && let Some(then) = self.trail.pop_front()
        {
            self.tally(then, negated);
        }
    }

    /// The ball's track is broken (a new run, or the estimate went stale): the verdicts to come
    /// are not tallied where the ball was before the break.
    pub fn lose_track(&mut self) {
        self.trail.clear();
    }

    /// Counts one verdict at `position`.
    fn tally(&mut self, position: [f64; 2], negated: [bool; 2]) {
        let (Some(cell), Some(fine)) = (
            Self::cell(position, self.tuning.cell_m),
            Self::cell(position, self.tuning.fine_cell_m),
        ) else {
            return;
        };
        self.cells.entry(cell).or_default().add(negated);
        self.fine.entry(fine).or_default().add(negated);
    }

    /// The sign each axis's command acts with at `position`: −1 where most of the cell's ticks
    /// found it negated, else +1 (and +1 in a cell seen fewer than [`MIN_TICKS`] times); in a
    /// cell holding both signs, its fine cell's majority once that has seen [`MIN_TICKS`].
    pub fn sign_at(&self, position: [f64; 2]) -> [f64; 2] {
        let t = &self.tuning;
        let shares = |map: &HashMap<(i64, i64), Tally>, side| {
            Self::cell(position, side)
                .and_then(|c| map.get(&c))
                .and_then(|tally| tally.shares(t.min_ticks))
        };
        let Some(coarse) = shares(&self.cells, t.cell_m) else {
            return [1.0, 1.0];
        };
        let mixed = coarse
            .iter()
            .any(|s| (t.mixed_share..=1.0 - t.mixed_share).contains(s));
        match shares(&self.fine, t.fine_cell_m) {
            Some(fine) if mixed => majority(fine),
            _ => majority(coarse),
        }
    }

    /// Forgets everything (another board).
    pub fn clear(&mut self) {
        self.cells.clear();
        self.fine.clear();
        self.trail.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_verdict_is_counted_where_the_ball_was_when_the_command_acted() {
        // The ball climbs at 1 mm a tick across an edge at y = 0.1155 (negated below); the
        // pair's verdict follows the ball's sign VERDICT_LAG_TICKS ticks late.
        let mut map = SignMap::default();
        let lag = VERDICT_LAG_TICKS as f64;
        for _ in 0..MIN_TICKS {
            for k in 0..60 {
                let y = 0.090 + 0.001 * f64::from(k);
                map.observe([0.0801, y], [y - 0.001 * lag < 0.1155, false]);
            }
            map.lose_track();
        }
        assert_eq!(map.sign_at([0.0801, 0.1149]), [-1.0, 1.0]);
        for y in [0.1161, 0.1171, 0.1181, 0.1201] {
            assert_eq!(
                map.sign_at([0.0801, y]),
                [1.0, 1.0],
                "above the edge at {y}"
            );
        }
    }

    /// The map keeps to its tuning: a cell counts after its `min_ticks`, a verdict is tallied
    /// `verdict_lag_ticks` late, and a bad entry is named.
    #[test]
    fn the_map_is_kept_by_its_tuning() {
        let quick = SignMapTuning {
            min_ticks: 3,
            verdict_lag_ticks: 0,
            ..SignMapTuning::default()
        };
        let mut map = SignMap::new(quick);
        let mut usual = SignMap::default();
        for _ in 0..3 {
            map.observe([0.05, 0.05], [true, false]);
            usual.observe([0.05, 0.05], [true, false]);
        }
        assert_eq!(map.sign_at([0.05, 0.05]), [-1.0, 1.0]);
        assert_eq!(usual.sign_at([0.05, 0.05]), [1.0, 1.0]);
        assert!(SignMapTuning::default().check().is_ok());
        let bad = SignMapTuning {
            mixed_share: 0.7,
            ..SignMapTuning::default()
        };
        assert!(
            bad.check()
                .unwrap_err()
                .starts_with("sign_map.mixed_share is 0.7")
        );
    }

    #[test]
    fn a_broken_track_tallies_nothing_at_the_place_before_the_break() {
        let mut map = SignMap::default();
        for _ in 0..VERDICT_LAG_TICKS {
            map.observe([0.05, 0.05], [false; 2]);
        }
        map.lose_track();
        // A new run elsewhere, found negated from its start.
        for _ in 0..VERDICT_LAG_TICKS + MIN_TICKS as usize {
            map.observe([0.2, 0.2], [true; 2]);
        }
        assert_eq!(map.sign_at([0.2, 0.2]), [-1.0, -1.0]);
        assert_eq!(
            map.sign_at([0.05, 0.05]),
            [1.0, 1.0],
            "its verdicts were never counted at the old place"
        );
        assert!(!map.cells.contains_key(&(5, 5)));
    }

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
            map.tally([x, 0.05], [i % 7 != 0, false]);
            map.tally([x, 0.15], [i % 9 == 0, false]);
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
            map.tally([0.1, 0.1], [true, true]);
        }
        map.tally([f64::NAN, 0.1], [true, true]);
        assert_eq!(map.sign_at([0.1, 0.1]), [1.0, 1.0]);
        map.tally([0.1, 0.1], [true, true]);
        assert_eq!(map.sign_at([0.1, 0.1]), [-1.0, -1.0]);
    }

    #[test]
    fn an_edge_inside_a_cell_is_placed_by_its_fine_cells_where_they_have_seen_enough() {
        let (coarse, fine) = (CELL_M, FINE_CELL_M);
        // A reversal below y = 0.1155, inside the coarse cell [0.11, 0.12): seen often along
        // x = 0.0801 across the edge, and at one other place of the coarse cell rarely.
        let mut map = SignMap::default();
        for k in 0..400 {
            let y = 0.110 + (0.0099 * f64::from(k)) / 400.0;
            map.tally([0.0801, y], [y < 0.1155, false]);
        }
        assert_eq!(map.sign_at([0.0801, 0.1149]), [-1.0, 1.0]);
        assert_eq!(map.sign_at([0.0801, 0.1163]), [1.0, 1.0]);
        // Where the fine cell has seen too little (9 ticks, none negated), the coarse cell's
        // majority answers (negated: 56 % of it lies below the edge).
        let rarely = [0.0801 + 5.0 * fine, 0.1101];
        assert_eq!((rarely[0] / coarse).floor(), (0.0801 / coarse).floor());
        for _ in 0..MIN_TICKS - 1 {
            map.tally(rarely, [false, false]);
        }
        assert_eq!(map.sign_at(rarely), [-1.0, 1.0]);
        map.tally(rarely, [false, false]);
        assert_eq!(
            map.sign_at(rarely),
            [1.0, 1.0],
            "its own ticks count from 10 on"
        );
    }

    #[test]
    fn a_cell_with_one_sign_is_not_overruled_by_a_fine_cell_that_misread() {
        // Ball resting at a wall: one fine cell saw 20 ticks misread as negated, the rest of
        // its cell 400 ticks as given; the cell holds one sign (5 % negated) and answers.
        let mut map = SignMap::default();
        for k in 0..400 {
            map.tally([0.0501 + 0.0098 * f64::from(k) / 400.0, 0.0505], [false; 2]);
        }
        let wall = [0.0512, 0.0595];
        for _ in 0..20 {
            map.tally(wall, [true, false]);
        }
        assert_eq!(map.sign_at(wall), [1.0, 1.0]);
    }
}
