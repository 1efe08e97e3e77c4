//! Exploration for a learner that trains on its own actions. An inverse model fitted only on
//! data its own commands produced sees the command vary only with the wanted velocity, so the
//! noise of the outcome flattens the fitted gain a little every round until the learner is too
//! timid to finish (measured in scenario 2b). A small random command, held over the learner's
//! horizon so it shows in the outcome, is variation the outcome's noise cannot explain away.

use crate::rng::SplitMix64;

/// The learners' exploration, radians, whoever taught them and wherever they play: none, since the
/// learners pull back to the path themselves (`learner::PATH_PULL`); `eval --explore` still sets it
/// (docs/tuning.md#learner_exploration).
pub const LEARNER_EXPLORATION: f64 = 0.0;

/// Piecewise-constant random offsets per axis, uniform in ±`amplitude`.
#[derive(Debug, Clone)]
pub struct Exploration {
    amplitude: f64,
    hold_ticks: u32,
    rng: SplitMix64,
    current: [f64; 2],
    left: u32,
}

impl Exploration {
    pub fn new(amplitude: f64, hold_ticks: u32, seed: u64) -> Exploration {
        Exploration {
            amplitude,
            hold_ticks: hold_ticks.max(1),
            rng: SplitMix64::new(seed),
            current: [0.0; 2],
            left: 0,
        }
    }

    /// The offsets for this tick.
    pub fn offsets(&mut self) -> [f64; 2] {
        if self.amplitude == 0.0 {
            return [0.0; 2];
        }
        if self.left == 0 {
            self.current = [0, 1].map(|_| self.amplitude * (2.0 * self.rng.u01() - 1.0));
            self.left = self.hold_ticks;
        }
        self.left -= 1;
        self.current
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_are_held_bounded_and_centred() {
        let mut e = Exploration::new(0.01, 8, 3);
        let values: Vec<[f64; 2]> = (0..8000).map(|_| e.offsets()).collect();
        for block in values.chunks(8) {
            assert!(block.iter().all(|v| *v == block[0]));
        }
        assert!(
            values
                .iter()
                .all(|v| v[0].abs() <= 0.01 && v[1].abs() <= 0.01)
        );
        let mean = values.iter().map(|v| v[0]).sum::<f64>() / values.len() as f64;
        assert!(mean.abs() < 0.001, "{mean}");
        assert!(Exploration::new(0.0, 8, 3).offsets() == [0.0; 2]);
    }
}
