//! The paper's findings judged on a table: each a paired difference per seed between two
//! columns of one row, with a bootstrap 95 % interval over the seeds. A finding holds when the
//! interval excludes zero in the paper's direction, does not hold when it excludes zero the other
//! way, and is undecided otherwise.

use crate::control::ControllerKind;
use crate::rng::SplitMix64;

use super::scenario::{Scenario, Taught};
use super::table::Table;

/// What a finding compares per seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measure {
    /// Mean RMSOE over all late runs (a failed run scored on what it played), mm; the paper's
    /// direction is `a` below `b`.
    Rmsoe,
    /// Share of the late runs finished; "`a` finishes where `b` does not" is `a`'s share above
    /// `b`'s by more than half of the runs.
    Finished,
}

impl Measure {
    /// The paper's direction (−1: `a − b` below the margin, 1: above it) and the margin.
    fn paper_side(self) -> (f64, f64) {
        match self {
            Measure::Rmsoe => (-1.0, 0.0),
            Measure::Finished => (1.0, 0.5),
        }
    }
}

/// Fewer seeds than this decide nothing: a bootstrap over two or three seeds spans little more
/// than their own values.
pub const MIN_SEEDS: usize = 5;

/// One of the paper's findings, as a paired difference `a − b` in one row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finding {
    pub claim: &'static str,
    pub row: (Scenario, Taught),
    pub a: ControllerKind,
    pub b: ControllerKind,
    pub measure: Measure,
}

/// The paper's findings (Öfjäll & Felsberg, table I and section V), against its own PID.
pub const PAPER: [Finding; 7] = [
    Finding {
        claim: "In 1, LWPR-2 beats the PID (3.5 against 6.0 mm)",
        row: (Scenario::S1, Taught::None),
        a: ControllerKind::Lwpr2,
        b: ControllerKind::PidPaper,
        measure: Measure::Rmsoe,
    },
    Finding {
        claim: "In 1, LWPR-4 beats the PID (3.7 against 6.0 mm)",
        row: (Scenario::S1, Taught::None),
        a: ControllerKind::Lwpr4,
        b: ControllerKind::PidPaper,
        measure: Measure::Rmsoe,
    },
    Finding {
        claim: "In 2a, LWPR-2 beats the PID (11.5 against 15.5 mm)",
        row: (Scenario::S2a, Taught::None),
        a: ControllerKind::Lwpr2,
        b: ControllerKind::PidPaper,
        measure: Measure::Rmsoe,
    },
    Finding {
        claim: "In 2a, LWPR-4 beats LWPR-2 (6.5 against 11.5 mm)",
        row: (Scenario::S2a, Taught::None),
        a: ControllerKind::Lwpr4,
        b: ControllerKind::Lwpr2,
        measure: Measure::Rmsoe,
    },
    Finding {
        claim: "In 2b, taught first, LWPR-4 finishes where the PID does not",
        row: (Scenario::S2b, Taught::PersonLike),
        a: ControllerKind::Lwpr4,
        b: ControllerKind::PidPaper,
        measure: Measure::Finished,
    },
    Finding {
        claim: "In 2b, taught first, LWPR-4 finishes where LWPR-2 does not",
        row: (Scenario::S2b, Taught::PersonLike),
        a: ControllerKind::Lwpr4,
        b: ControllerKind::Lwpr2,
        measure: Measure::Finished,
    },
    Finding {
        claim: "In 3, LWPR-4 finishes where the PID does not",
        row: (Scenario::S3, Taught::None),
        a: ControllerKind::Lwpr4,
        b: ControllerKind::PidPaper,
        measure: Measure::Finished,
    },
];

/// What the intervals say of a finding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Holds,
    DoesNotHold,
    Undecided,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Undecided => "undecided",
        })
    }
}

/// A mean over seeds and its bootstrap 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub mean: f64,
    pub low: f64,
    pub high: f64,
    pub seeds: usize,
}

/// Resamples of the seeds a bootstrap draws.
pub const RESAMPLES: usize = 10_000;

/// The mean of `values` and the percentile bootstrap 95 % interval of it over them (the seeds
/// resampled with replacement, [`RESAMPLES`] times, from a fixed stream so that a page made
/// twice is the same); `None` without values.
pub fn bootstrap(values: &[f64]) -> Option<Interval> {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let mut rng = SplitMix64::new(0xb007_57a9);
    let mut means: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            (0..n)
                .map(|_| values[((rng.u01() * n as f64) as usize).min(n - 1)])
                .sum::<f64>()
                / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * RESAMPLES as f64) as usize).min(RESAMPLES - 1)];
    Some(Interval {
        mean,
        low: at(0.025),
        high: at(0.975),
        seeds: n,
    })
}

/// The ratio Σ num / Σ den over `pairs` (num, den) per seed, and its percentile bootstrap 95 %
/// interval with the seeds resampled as [`bootstrap`] does; `None` without pairs, or where a
/// resample's denominator is not positive in more than a fortieth of the resamples.
pub fn bootstrap_ratio(pairs: &[(f64, f64)]) -> Option<Interval> {
    let finite = pairs.iter().all(|(a, b)| a.is_finite() && b.is_finite());
    let ratio = |picked: &mut dyn Iterator<Item = (f64, f64)>| {
        let (num, den) = picked.fold((0.0, 0.0), |(n, d), (a, b)| (n + a, d + b));
        (den > 0.0).then_some(num / den)
    };
    if pairs.is_empty() || !finite {
        return None;
    }
    let n = pairs.len();
    let mean = ratio(&mut pairs.iter().copied())?;
    let mut rng = SplitMix64::new(0xb007_57a9);
    let mut ratios: Vec<f64> = (0..RESAMPLES)
        .filter_map(|_| {
            let mut picked = (0..n).map(|_| pairs[((rng.u01() * n as f64) as usize).min(n - 1)]);
            ratio(&mut picked)
        })
        .collect();
    if ratios.len() < RESAMPLES - RESAMPLES / 40 {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    let m = ratios.len();
    let at = |q: f64| ratios[((q * m as f64) as usize).min(m - 1)];
    Some(Interval {
        mean,
        low: at(0.025),
        high: at(0.975),
        seeds: n,
    })
}

/// A finding judged: its per-seed differences' mean and interval, and the verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    pub finding: Finding,
    pub interval: Option<Interval>,
    pub verdict: Verdict,
}

impl Finding {
    /// The paired differences `a − b`, one per seed both cells have.
    pub fn differences(&self, table: &Table) -> Vec<f64> {
        let per_seed = |c| table.per_seed(self.row, c);
        let (a, b) = (per_seed(self.a), per_seed(self.b));
        a.iter()
            .filter_map(|(seed, sa)| {
                let (_, sb) = b.iter().find(|(s, _)| s == seed)?;
                let (x, y) = match self.measure {
                    Measure::Rmsoe => (sa.all_mean_mm, sb.all_mean_mm),
                    Measure::Finished => (
                        sa.finished as f64 / sa.of.max(1) as f64,
                        sb.finished as f64 / sb.of.max(1) as f64,
                    ),
                };
                (x.is_finite() && y.is_finite()).then_some(x - y)
            })
            .collect()
    }

    /// The finding judged on `table`: it holds when the interval lies beyond the margin on the
    /// paper's side, does not when it lies on the other, and is undecided when it straddles
    /// the margin or fewer than [`MIN_SEEDS`] seeds have both cells.
    pub fn judge(&self, table: &Table) -> Judged {
        let interval = bootstrap(&self.differences(table));
        let (towards, margin) = self.measure.paper_side();
        let beyond = |v: f64| towards * (v - margin);
        let verdict = match interval {
            Some(i) if i.seeds < MIN_SEEDS => Verdict::Undecided,
            Some(i) if beyond(i.low) > 0.0 && beyond(i.high) > 0.0 => Verdict::Holds,
            Some(i) if beyond(i.low) <= 0.0 && beyond(i.high) <= 0.0 => Verdict::DoesNotHold,
            _ => Verdict::Undecided,
        };
        Judged {
            finding: *self,
            interval,
            verdict,
        }
    }
}

impl Judged {
    /// A line of the results page.
    pub fn line(&self) -> String {
        let f = &self.finding;
        let (unit, scale) = match f.measure {
            Measure::Rmsoe => ("mm", 1.0),
            Measure::Finished => ("% of late runs finished", 100.0),
        };
        match self.interval {
            Some(i) => format!(
                "- {}: **{}** — {} − {}: {:+.2} {unit} (95 % interval {:+.2} to {:+.2}, {} seeds)",
                f.claim,
                self.verdict,
                f.a,
                f.b,
                scale * i.mean,
                scale * i.low,
                scale * i.high,
                i.seeds
            ),
            None => format!(
                "- {}: **{}** — no seed has both {} and {}",
                f.claim, self.verdict, f.a, f.b
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ratios_interval_holds_it_and_needs_a_positive_denominator() {
        let pairs = [(1.0, 2.0), (0.5, 2.0), (1.5, 2.5), (0.8, 1.5), (1.2, 2.0)];
        let r = bootstrap_ratio(&pairs).unwrap();
        assert!((r.mean - 5.0 / 10.0).abs() < 1e-12);
        assert!(r.low < r.mean && r.mean < r.high, "{r:?}");
        assert!(bootstrap_ratio(&[(1.0, -1.0), (1.0, -2.0)]).is_none());
        assert!(bootstrap_ratio(&[]).is_none());
    }

    #[test]
    fn the_interval_holds_the_mean_and_narrows_with_agreeing_seeds() {
        let spread = bootstrap(&[1.0, -0.5, 2.0, 0.2, 1.4]).unwrap();
        assert!(spread.low < spread.mean && spread.mean < spread.high);
        assert!((spread.mean - 0.82).abs() < 1e-12);
        let tight = bootstrap(&[1.0, 1.1, 0.9, 1.05, 0.95]).unwrap();
        assert!(tight.high - tight.low < spread.high - spread.low);
        assert!(tight.low > 0.8 && tight.high < 1.2, "{tight:?}");
        let same = bootstrap(&[0.3; 4]).unwrap();
        assert_eq!((same.low, same.high), (0.3, 0.3));
        assert_eq!(bootstrap(&[1.0, 2.0]), bootstrap(&[1.0, 2.0]));
        assert!(bootstrap(&[]).is_none());
        assert!(bootstrap(&[1.0, f64::NAN]).is_none());
    }
}
