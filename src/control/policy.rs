//! Who plays and what it is given, as types that admit only the set-ups that mean something:
//! a learner decides its own signs, so following the estimator's sign map is a choice of the
//! traditional controller alone.

use super::{Learner, LqrAxis, LqrError, LqrWeights, Mapping};
use crate::estimation::AxisModel;

/// The traditional controller: it plays alone, under the teacher, and wherever a learner is not
/// confident.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Traditional {
    /// The paper's dual PID.
    #[default]
    Pid,
    /// A discrete LQR per axis, designed on the estimator's model with these weights.
    Lqr(LqrWeights),
}

impl Traditional {
    /// The LQR per axis on the estimator's axis models at the loop's period, when it is the one
    /// chosen (every app designs it here).
    pub fn design(
        &self,
        outer: &AxisModel,
        inner: &AxisModel,
        period_s: f64,
    ) -> Result<Option<[LqrAxis; 2]>, LqrError> {
        match self {
            Traditional::Pid => Ok(None),
            Traditional::Lqr(weights) => {
                super::lqr::design_pair(outer, inner, period_s, weights).map(Some)
            }
        }
    }
}

/// Which way the traditional controller alone pushes each axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Signs {
    /// As the paper's controllers: sign-blind.
    #[default]
    Paper,
    /// The way the estimator's sign map found the command acting where the ball is (as the PID
    /// beside LWPR-4 does).
    SignMap,
}

/// Who plays (besides a teacher for the first runs).
// Built once per app and moved into the Learn stage: the size of a learner costs nothing here.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Policy {
    /// The traditional controller alone.
    Traditional(Signs),
    /// A learner (fresh or pretrained) where it is confident, the traditional controller
    /// elsewhere.
    Learner(Learner),
}

impl Default for Policy {
    fn default() -> Self {
        Policy::Traditional(Signs::Paper)
    }
}

impl Policy {
    /// The learner, when one plays.
    pub fn learner(&self) -> Option<&Learner> {
        match self {
            Policy::Learner(l) => Some(l),
            Policy::Traditional(_) => None,
        }
    }

    pub fn into_learner(self) -> Option<Learner> {
        match self {
            Policy::Learner(l) => Some(l),
            Policy::Traditional(_) => None,
        }
    }

    /// The signs of the traditional controller when it plays alone.
    pub fn signs_alone(&self) -> Signs {
        match self {
            Policy::Traditional(s) => *s,
            Policy::Learner(_) => Signs::Paper,
        }
    }

    /// The same policy with a fresh learner of `mapping` when none plays (the game's learners
    /// learn from every tick, whoever plays).
    pub fn with_learner_or(self, mapping: Mapping) -> Policy {
        match self {
            Policy::Learner(l) => Policy::Learner(l),
            Policy::Traditional(_) => Policy::Learner(Learner::new(mapping)),
        }
    }
}

/// The controllers a command names (`--controller`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// The paper's dual PID.
    Pid,
    /// LWPR per axis from (v, v⁺) to u, learning online, the PID where it is not confident.
    Lwpr2,
    /// LWPR per axis from (v, p_outer, p_inner, v⁺) to u, likewise.
    Lwpr4,
    /// A discrete LQR per axis on the identified model (the model-based baseline).
    Lqr,
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ControllerKind::Pid => "PID",
            ControllerKind::Lwpr2 => "LWPR-2",
            ControllerKind::Lwpr4 => "LWPR-4",
            ControllerKind::Lqr => "LQR",
        })
    }
}

/// A set-up that does not mean anything.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyError {
    #[error(
        "following the estimator's sign map is for the PID or the LQR alone: {0} decides its \
         own sign (LWPR-4 follows the map, LWPR-2 does not)"
    )]
    SignMapWithLearner(ControllerKind),
    #[error("{0} plays without a learner; a learner was given")]
    LearnerWithoutMapping(ControllerKind),
    #[error("the learner is {given:?}, {kind} needs {wanted:?}")]
    WrongMapping {
        kind: ControllerKind,
        given: Mapping,
        wanted: Mapping,
    },
}

impl ControllerKind {
    /// The lower-case name recordings carry (`pid`, `lwpr2`, …).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Pid => "pid",
            ControllerKind::Lwpr2 => "lwpr2",
            ControllerKind::Lwpr4 => "lwpr4",
            ControllerKind::Lqr => "lqr",
        }
    }

    /// The traditional controller this choice plays with.
    pub fn traditional(self) -> Traditional {
        match self {
            ControllerKind::Lqr => Traditional::Lqr(LqrWeights::default()),
            _ => Traditional::Pid,
        }
    }

    /// The learner's mapping; `None` for the PID or the LQR alone.
    pub fn mapping(self) -> Option<Mapping> {
        match self {
            ControllerKind::Pid | ControllerKind::Lqr => None,
            ControllerKind::Lwpr2 => Some(Mapping::Lwpr2),
            ControllerKind::Lwpr4 => Some(Mapping::Lwpr4),
        }
    }

    /// A fresh learner set up as `config` for a learning controller; `None` for the others.
    pub fn fresh_learner(self, config: super::LearnerConfig) -> Option<Learner> {
        self.mapping().map(|m| Learner::with_config(m, config))
    }

    /// Who plays: the traditional controller alone with `signs`, or `learner` (fresh when
    /// `None`) for a learning controller.
    pub fn policy(self, signs: Signs, learner: Option<Learner>) -> Result<Policy, PolicyError> {
        match (self.mapping(), learner) {
            (None, Some(_)) => Err(PolicyError::LearnerWithoutMapping(self)),
            (None, None) => Ok(Policy::Traditional(signs)),
            (Some(_), _) if signs != Signs::Paper => Err(PolicyError::SignMapWithLearner(self)),
            (Some(wanted), Some(l)) if l.mapping != wanted => Err(PolicyError::WrongMapping {
                kind: self,
                given: l.mapping,
                wanted,
            }),
            (Some(_), Some(l)) => Ok(Policy::Learner(l)),
            (Some(m), None) => Ok(Policy::Learner(Learner::new(m))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_traditional_controller_alone_follows_the_sign_map() {
        for kind in [ControllerKind::Pid, ControllerKind::Lqr] {
            let p = kind.policy(Signs::SignMap, None).unwrap();
            assert_eq!(p.signs_alone(), Signs::SignMap);
            assert!(p.learner().is_none());
        }
        for kind in [ControllerKind::Lwpr2, ControllerKind::Lwpr4] {
            assert_eq!(
                kind.policy(Signs::SignMap, None).unwrap_err(),
                PolicyError::SignMapWithLearner(kind)
            );
            let p = kind.policy(Signs::Paper, None).unwrap();
            assert_eq!(p.learner().map(|l| l.mapping), kind.mapping());
        }
    }

    #[test]
    fn a_learner_must_be_of_the_controllers_mapping() {
        let lwpr2 = Learner::new(Mapping::Lwpr2);
        assert!(matches!(
            ControllerKind::Lwpr4.policy(Signs::Paper, Some(lwpr2.clone())),
            Err(PolicyError::WrongMapping { .. })
        ));
        assert_eq!(
            ControllerKind::Pid
                .policy(Signs::Paper, Some(lwpr2.clone()))
                .unwrap_err(),
            PolicyError::LearnerWithoutMapping(ControllerKind::Pid)
        );
        assert!(
            ControllerKind::Lwpr2
                .policy(Signs::Paper, Some(lwpr2))
                .is_ok()
        );
    }

    #[test]
    fn only_the_lqr_choice_designs_an_lqr() {
        assert_eq!(ControllerKind::Pid.traditional(), Traditional::Pid);
        assert_eq!(ControllerKind::Lwpr4.traditional(), Traditional::Pid);
        assert!(matches!(
            ControllerKind::Lqr.traditional(),
            Traditional::Lqr(_)
        ));
    }
}
