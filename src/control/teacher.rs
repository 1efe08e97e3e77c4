//! Scripted teachers: controllers that know something about the board the learner must find
//! out for itself, used for the first runs of a session to give the learner good data (the
//! paper used a person's play for this in scenario 2b).

use serde::{Deserialize, Serialize};

/// What the teacher knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TeacherKind {
    /// That the outer axis is reversed in the bottom half of the board (scenario 2b): it is the
    /// PID with its outer command negated there.
    ReversalAware,
}

/// A teacher and for how many runs it plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Teacher {
    pub kind: TeacherKind,
    pub runs: usize,
}

impl Teacher {
    /// The teacher's command from the PID's, for a ball at `position` on a board `depth` metres
    /// deep (y).
    pub fn correct(&self, pid_u: [f64; 2], position: [f64; 2], depth: f64) -> [f64; 2] {
        match self.kind {
            TeacherKind::ReversalAware if position[1] < depth / 2.0 => [-pid_u[0], pid_u[1]],
            TeacherKind::ReversalAware => pid_u,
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
        assert_eq!(t.correct([0.1, 0.2], [0.1, 0.05], 0.2), [-0.1, 0.2]);
        assert_eq!(t.correct([0.1, 0.2], [0.1, 0.15], 0.2), [0.1, 0.2]);
        assert!(t.plays(2) && !t.plays(3));
    }
}
