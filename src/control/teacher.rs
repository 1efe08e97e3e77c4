//! Scripted teachers: controllers that know something about the board the learner must find
//! out for itself, used for the first runs of a session to give the learner good data (the
//! paper used a person's play for this in scenario 2b, and found the reversal "hard to learn
//! even for the human subject").

use serde::{Deserialize, Serialize};

use crate::rng::SplitMix64;

/// What the teacher knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TeacherKind {
    /// That the outer axis is reversed in the bottom half of the board (scenario 2b): it is the
    /// PID with its outer command negated there. It knows the reversal's edge exactly.
    ReversalAware,
    /// The same, wrong the way a person is: each run it takes the edge to lie a drawn 10–30 mm
    /// off, either way, judges the side from where the ball was 150–250 ms before, and pushes
    /// with a drawn gain; its draws come from `seed` and the run's number.
    PersonLike { seed: u64 },
}

/// How far off a person-like teacher takes the reversal's edge, metres (either way).
const EDGE_OFF_M: [f64; 2] = [0.010, 0.030];
/// How late it judges which side of the edge the ball is on, seconds.
const LATE_S: [f64; 2] = [0.150, 0.250];
/// The gain on its command, against the PID's: a person pushes harder or softer run to run.
const GAIN: [f64; 2] = [0.6, 1.4];

/// How a teacher plays one run: where it takes the edge, how late it judges, how hard it pushes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeacherRun {
    /// Added to the reversal's edge (y), metres.
    pub edge_offset_m: f64,
    /// The ball's position it judges the side by is this old, seconds.
    pub late_s: f64,
    /// Times the PID's command.
    pub gain: f64,
}

impl TeacherRun {
    /// The scripted teacher's: the edge where it is, at once, the PID's command.
    pub const EXACT: TeacherRun = TeacherRun {
        edge_offset_m: 0.0,
        late_s: 0.0,
        gain: 1.0,
    };
}

/// A teacher and for how many runs it plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Teacher {
    pub kind: TeacherKind,
    pub runs: usize,
}

impl Teacher {
    /// How it plays run number `run` (0-based).
    pub fn run(&self, run: usize) -> TeacherRun {
        match self.kind {
            TeacherKind::ReversalAware => TeacherRun::EXACT,
            TeacherKind::PersonLike { seed } => {
                let mut rng =
                    SplitMix64::new(seed ^ (run as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
                let within = |r: &mut SplitMix64, [a, b]: [f64; 2]| a + (b - a) * r.u01();
                let off = within(&mut rng, EDGE_OFF_M);
                let side = if rng.u01() < 0.5 { -1.0 } else { 1.0 };
                TeacherRun {
                    edge_offset_m: side * off,
                    late_s: within(&mut rng, LATE_S),
                    gain: within(&mut rng, GAIN),
                }
            }
        }
    }

    /// The teacher's command from the PID's, on a board `depth` metres deep (y), judging the
    /// side by `judged`, the ball's position as long ago as `style` is late.
    pub fn correct(
        &self,
        pid_u: [f64; 2],
        judged: [f64; 2],
        depth: f64,
        style: &TeacherRun,
    ) -> [f64; 2] {
        let u = pid_u.map(|v| style.gain * v);
        if judged[1] < depth / 2.0 + style.edge_offset_m {
            [-u[0], u[1]]
        } else {
            u
        }
    }

    /// Whether the teacher plays run number `run` (0-based).
    pub fn plays(&self, run: usize) -> bool {
        run < self.runs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reversal_aware_negates_the_outer_axis_only_in_the_bottom_half() {
        let t = Teacher {
            kind: TeacherKind::ReversalAware,
            runs: 3,
        };
        let exact = t.run(0);
        assert_eq!(exact, TeacherRun::EXACT);
        assert_eq!(t.correct([0.1, 0.2], [0.1, 0.05], 0.2, &exact), [-0.1, 0.2]);
        assert_eq!(t.correct([0.1, 0.2], [0.1, 0.15], 0.2, &exact), [0.1, 0.2]);
        assert!(t.plays(2) && !t.plays(3));
    }

    /// A person-like teacher's runs differ, each within the stated ranges, the same for the
    /// same seed and run; it takes the edge where it thinks it is.
    #[test]
    fn a_person_like_teacher_is_wrong_within_its_ranges_and_differently_each_run() {
        let t = Teacher {
            kind: TeacherKind::PersonLike { seed: 7 },
            runs: 40,
        };
        let runs: Vec<TeacherRun> = (0..40).map(|k| t.run(k)).collect();
        for r in &runs {
            let off = r.edge_offset_m.abs();
            assert!((EDGE_OFF_M[0]..=EDGE_OFF_M[1]).contains(&off), "{r:?}");
            assert!((LATE_S[0]..=LATE_S[1]).contains(&r.late_s), "{r:?}");
            assert!((GAIN[0]..=GAIN[1]).contains(&r.gain), "{r:?}");
        }
        assert!(runs.iter().any(|r| r.edge_offset_m > 0.0));
        assert!(runs.iter().any(|r| r.edge_offset_m < 0.0));
        assert_ne!(runs[0], runs[1]);
        assert_eq!(t.run(3), runs[3]);
        let other = Teacher {
            kind: TeacherKind::PersonLike { seed: 8 },
            runs: 40,
        };
        assert_ne!(other.run(3), runs[3]);
        // The edge taken 20 mm high: a ball 10 mm above the true edge is judged below it.
        let style = TeacherRun {
            edge_offset_m: 0.02,
            late_s: 0.2,
            gain: 0.5,
        };
        assert_eq!(
            t.correct([0.1, 0.2], [0.1, 0.11], 0.2, &style),
            [-0.05, 0.1]
        );
        assert_eq!(t.correct([0.1, 0.2], [0.1, 0.13], 0.2, &style), [0.05, 0.1]);
    }
}
