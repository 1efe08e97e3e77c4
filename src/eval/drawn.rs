//! The drawn scenario's perturbation: one case per seed that nobody chose, so that the table
//! measures what a learner wins back on perturbations it was not tuned on.

use crate::level::{Effect, Perturbation, Region, ServoAxis};
use crate::rng::SplitMix64;

/// The drawn scenario's perturbation on the board of `seed` (`surface` metres): an axis, a
/// rectangle of 30–70 % of the board's width and depth anywhere on it, and either an offset of
/// 0.01–0.03 rad either way (2a's is 0.02) or a gain of 1.3–2 or its inverse, each equally
/// likely. Nobody chose these cases: every seed is a new one.
pub fn drawn_perturbation(seed: u64, surface: [f64; 2]) -> Perturbation {
    let mut r = SplitMix64::new(seed ^ 0xd7a3_11e5_0c3b_9f21);
    let axis = if r.u01() < 0.5 {
        ServoAxis::Outer
    } else {
        ServoAxis::Inner
    };
    let size = [0, 1].map(|i| surface[i] * (0.3 + 0.4 * r.u01()));
    let min = [0, 1].map(|i| (surface[i] - size[i]) * r.u01());
    let max = [0, 1].map(|i| min[i] + size[i]);
    let either = |r: &mut SplitMix64| r.u01() < 0.5;
    let effect = if either(&mut r) {
        let rad = 0.01 + 0.02 * r.u01();
        Effect::Offset(if either(&mut r) { rad } else { -rad })
    } else {
        let factor = 1.3 + 0.7 * r.u01();
        Effect::Gain(if either(&mut r) { factor } else { 1.0 / factor })
    };
    Perturbation {
        axis,
        region: Region { min, max },
        effect,
    }
}

/// A perturbation in words: `0.0213 rad added to the outer servo's signal over x 0.02–0.15 m,
/// y 0.08–0.19 m`.
pub fn describe(p: &Perturbation) -> String {
    let axis = match p.axis {
        ServoAxis::Outer => "outer",
        ServoAxis::Inner => "inner",
    };
    let what = match p.effect {
        Effect::Offset(rad) => format!("{rad:+.4} rad added to the {axis} servo's signal"),
        Effect::Gain(f) => format!("the {axis} servo's signal times {f:.3}"),
        Effect::Reversal => format!("the {axis} servo's signal reversed"),
    };
    let (a, b) = (p.region.min, p.region.max);
    format!(
        "{what} over x {:.3}–{:.3} m, y {:.3}–{:.3} m",
        a[0], b[0], a[1], b[1]
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Scenario;

    /// Every seed draws its own case, inside the board and the stated sizes; the level played
    /// carries it, and identification's bare board does not.
    #[test]
    fn the_drawn_scenario_draws_a_new_perturbation_per_seed() {
        let surface = [0.276, 0.231];
        let drawn: Vec<Perturbation> = (1..=200)
            .map(|seed| drawn_perturbation(seed, surface))
            .collect();
        for p in &drawn {
            for (i, side) in surface.iter().enumerate() {
                let size = p.region.max[i] - p.region.min[i];
                assert!(p.region.min[i] >= 0.0 && p.region.max[i] <= side + 1e-12);
                assert!((0.3 * side..=0.7 * side).contains(&size), "{p:?}");
            }
            match p.effect {
                Effect::Offset(rad) => assert!((0.01..=0.03).contains(&rad.abs()), "{p:?}"),
                Effect::Gain(f) => {
                    let f = if f < 1.0 { 1.0 / f } else { f };
                    assert!((1.3..=2.0 + 1e-12).contains(&f), "{p:?}")
                }
                Effect::Reversal => panic!("no reversal is drawn"),
            }
        }
        let count = |pred: &dyn Fn(&Perturbation) -> bool| drawn.iter().filter(|p| pred(p)).count();
        assert!(count(&|p| p.axis == ServoAxis::Outer) > 60);
        assert!(count(&|p| p.axis == ServoAxis::Inner) > 60);
        assert!(count(&|p| matches!(p.effect, Effect::Offset(_))) > 60);
        assert!(count(&|p| matches!(p.effect, Effect::Gain(_))) > 60);
        assert_ne!(drawn[0], drawn[1]);
        assert_eq!(drawn_perturbation(1, surface), drawn[0]);
        let level = Scenario::Drawn.level(7).unwrap();
        assert_eq!(
            level.perturbations,
            vec![drawn_perturbation(7, level.surface)]
        );
        assert!(
            crate::eval::table::bare_board(&level)
                .perturbations
                .is_empty()
        );
        assert!(Scenario::S1.level(7).unwrap().perturbations.is_empty());
    }
}
