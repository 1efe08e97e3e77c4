//! What makes a real board differ from its model: servo deadband, backlash and pulse frame, a
//! tilt offset, an uneven surface with dusty patches, lively walls. Each effect has a named
//! parameter with its source; the random parts (offsets, dents, patches, the pulse phase) are
//! drawn from the board's seed, so one seed is one physical board.

use crate::level::{Bump, Imperfections, Unevenness};
use crate::rng::SplitMix64;

/// A patch of rolling resistance above (positive) or below its mean.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Patch {
    centre: [f64; 2],
    radius: f64,
    weight: f64,
}

/// The drawn parts of one board.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnBoard {
    /// θ₀ per axis (outer, inner), radians.
    pub tilt_offset: [f64; 2],
    /// Phase of the servo pulses after each reset, seconds in [0, pulse period).
    pub pulse_phase_s: f64,
    /// The surface's unevenness (the level's own where it has one).
    pub unevenness: Unevenness,
    patches: Vec<Patch>,
    spread: f64,
}

impl DrawnBoard {
    /// Draws the board of `seed` for a surface of `size` whose level gives `unevenness`.
    pub fn draw(imp: &Imperfections, seed: u64, size: [f64; 2], unevenness: &Unevenness) -> Self {
        let mut rng = SplitMix64::new(seed ^ 0xb0a2_d5ee_d000_0000);
        let mut symmetric = |limit: f64| limit * (2.0 * rng.u01() - 1.0);
        let tilt_offset = [
            symmetric(imp.max_tilt_offset_rad),
            symmetric(imp.max_tilt_offset_rad),
        ];
        let pulse_phase_s = imp.pulse_period_s * rng.u01();
        let flat = unevenness.warp == 0.0
            && unevenness.bumps.is_empty()
            && (imp.warp_m > 0.0 || imp.dents > 0);
        let unevenness = if flat {
            let sign = if rng.u01() < 0.5 { -1.0 } else { 1.0 };
            let bumps = (0..imp.dents)
                .map(|_| {
                    let centre = [size[0] * rng.u01(), size[1] * rng.u01()];
                    let depth = imp.dent_depth_m[0]
                        + (imp.dent_depth_m[1] - imp.dent_depth_m[0]) * rng.u01();
                    Bump {
                        centre,
                        radius: 0.01 + 0.015 * rng.u01(),
                        height: -depth,
                    }
                })
                .collect();
            Unevenness {
                warp: sign * imp.warp_m,
                bumps,
            }
        } else {
            unevenness.clone()
        };
        let patches = (0..8)
            .map(|_| Patch {
                centre: [size[0] * rng.u01(), size[1] * rng.u01()],
                radius: 0.02 + 0.03 * rng.u01(),
                weight: 2.0 * rng.u01() - 1.0,
            })
            .collect();
        DrawnBoard {
            tilt_offset,
            pulse_phase_s,
            unevenness,
            patches,
            spread: imp.rolling_spread,
        }
    }

    /// The factor on the mean rolling resistance at `p`: within 1 ± spread.
    pub fn rolling_factor(&self, p: [f64; 2]) -> f64 {
        if self.spread == 0.0 {
            return 1.0;
        }
        let field: f64 = self
            .patches
            .iter()
            .map(|q| {
                let (dx, dy) = (p[0] - q.centre[0], p[1] - q.centre[1]);
                q.weight * (-(dx * dx + dy * dy) / (2.0 * q.radius * q.radius)).exp()
            })
            .sum();
        1.0 + self.spread * field.clamp(-1.0, 1.0)
    }
}

/// The plate's angle behind the gears' and linkage's play: it moves only when the horn pushes
/// it, from either side of a gap of `play` radians.
pub fn take_up_play(plate: f64, horn: f64, play: f64) -> f64 {
    plate.clamp(horn - play, horn + play)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reversing_horn_moves_the_plate_only_after_the_play() {
        let play = 0.5f64.to_radians();
        let mut plate = 0.0;
        // Forward: the plate trails the horn by the play.
        for k in 0..=100 {
            plate = take_up_play(plate, 0.0002 * k as f64, play);
        }
        let top = plate;
        assert!((top - (0.02 - play)).abs() < 1e-12);
        // Back: the plate stays until the horn has crossed the whole gap (2 × play).
        let mut horn = 0.02;
        let mut moved_at = None;
        while horn > -0.02 {
            horn -= 0.0001;
            plate = take_up_play(plate, horn, play);
            if moved_at.is_none() && plate < top {
                moved_at = Some(0.02 - horn);
            }
        }
        let gap = moved_at.unwrap();
        assert!((gap - 2.0 * play).abs() < 2e-4, "moved after {gap} rad");
    }

    #[test]
    fn a_board_is_its_seed() {
        let imp = Imperfections::default();
        let flat = Unevenness::default();
        let a = DrawnBoard::draw(&imp, 7, [0.276, 0.231], &flat);
        assert_eq!(a, DrawnBoard::draw(&imp, 7, [0.276, 0.231], &flat));
        let b = DrawnBoard::draw(&imp, 8, [0.276, 0.231], &flat);
        assert_ne!(a.tilt_offset, b.tilt_offset);
        for board in [&a, &b] {
            assert!(
                board
                    .tilt_offset
                    .iter()
                    .all(|t| t.abs() <= 0.5f64.to_radians())
            );
            assert!((0.0..0.02).contains(&board.pulse_phase_s));
            assert_eq!(board.unevenness.warp.abs(), 0.0004);
            assert_eq!(board.unevenness.bumps.len(), 4);
            for d in &board.unevenness.bumps {
                assert!((-0.0002..=-0.0001).contains(&d.height), "{d:?}");
            }
        }
        // Rolling resistance stays within ±50 % and does vary.
        let factors: Vec<f64> = (0..400)
            .map(|k| {
                a.rolling_factor([
                    0.276 * (k % 20) as f64 / 20.0,
                    0.231 * (k / 20) as f64 / 20.0,
                ])
            })
            .collect();
        assert!(factors.iter().all(|f| (0.5..=1.5).contains(f)));
        let (lo, hi) = factors
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), f| (l.min(*f), h.max(*f)));
        assert!(hi - lo > 0.3, "{lo}..{hi}");
        // A level with its own unevenness keeps it.
        let own = Unevenness {
            warp: -0.0003,
            bumps: Vec::new(),
        };
        assert_eq!(
            DrawnBoard::draw(&imp, 7, [0.276, 0.231], &own).unevenness,
            own
        );
        // The ideal board has nothing.
        let ideal = DrawnBoard::draw(&Imperfections::none(), 7, [0.276, 0.231], &flat);
        assert_eq!(ideal.tilt_offset, [0.0, 0.0]);
        assert_eq!(ideal.unevenness, flat);
        assert_eq!(ideal.rolling_factor([0.1, 0.1]), 1.0);
    }
}
