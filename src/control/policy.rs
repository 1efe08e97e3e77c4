//! Who plays and what it is given, as types that admit only the set-ups that mean something:
//! every controller of a policy, the learner and the traditional controller beside it, is given
//! the estimator's sign map or none is.

use super::{Learner, LqrAxis, LqrError, LqrWeights, Mapping, PaperPidGains};
use crate::estimation::AxisModel;

/// The traditional controller: it plays alone, under the teacher, and wherever a learner is not
/// confident.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Traditional {
    /// Our dual PID (across the path, with velocity feed-forward and a lag integral).
    #[default]
    Pid,
    /// The paper's PID on the position error to the desired point, with these gains.
    PaperPid(PaperPidGains),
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
            Traditional::Pid | Traditional::PaperPid(_) => Ok(None),
            Traditional::Lqr(weights) => {
                super::lqr::design_pair(outer, inner, period_s, weights).map(Some)
            }
        }
    }
}

/// Whether the controllers push each axis the way the estimator's sign map found the command
/// acting where the ball is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Signs {
    /// As the paper's controllers: sign-blind.
    #[default]
    Paper,
    /// The way the estimator's sign map found the command acting where the ball is; a learner
    /// learns each command as it acted.
    SignMap,
}

impl Signs {
    /// Per axis, the sign a command is given (and learned) with where the estimator found the
    /// command acting `negated` (`BallState::negated`).
    pub fn sign(self, negated: [bool; 2]) -> [f64; 2] {
        match self {
            Signs::Paper => [1.0; 2],
            Signs::SignMap => super::learner::sign_map_sign(negated),
        }
    }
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

    /// Whether its controllers follow the estimator's sign map.
    pub fn signs(&self) -> Signs {
        match self {
            Policy::Traditional(s) => *s,
            Policy::Learner(l) => l.signs,
        }
    }

    /// The same policy with a fresh learner of `mapping` when none plays (the game's learners
    /// learn from every tick, whoever plays), following the map as the policy did.
    pub fn with_learner_or(self, mapping: Mapping) -> Policy {
        match self {
            Policy::Learner(l) => Policy::Learner(l),
            Policy::Traditional(s) => Policy::Learner(Learner::new(mapping).with_signs(s)),
        }
    }
}

/// The controllers a command names (`--controller`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Our dual PID: across the path, with velocity feed-forward and a lag integral.
    Pid,
    /// The paper's PID: per axis on the position error to the desired point.
    #[value(name = "pid-paper")]
    #[serde(rename = "pid-paper")]
    PidPaper,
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
            ControllerKind::PidPaper => "paper PID",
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
        "the learner was trained {}, and is asked to play {}: its commands were learned with \
         the other sign{}",
        follows(*.learned), follows(*.asked),
        if *.learned == Signs::SignMap { " (give --follow-sign-map)" } else { "" }
    )]
    OtherSigns { learned: Signs, asked: Signs },
    #[error("{0} plays without a learner; a learner was given")]
    LearnerWithoutMapping(ControllerKind),
    #[error("the learner is {given:?}, {kind} needs {wanted:?}")]
    WrongMapping {
        kind: ControllerKind,
        given: Mapping,
        wanted: Mapping,
    },
}

fn follows(signs: Signs) -> &'static str {
    match signs {
        Signs::Paper => "without the estimator's sign map",
        Signs::SignMap => "following the estimator's sign map",
    }
}

impl ControllerKind {
    /// The lower-case name recordings carry (`pid`, `lwpr2`, …).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Pid => "pid",
            ControllerKind::PidPaper => "pid-paper",
            ControllerKind::Lwpr2 => "lwpr2",
            ControllerKind::Lwpr4 => "lwpr4",
            ControllerKind::Lqr => "lqr",
        }
    }

    /// The traditional controller this choice plays with.
    pub fn traditional(self) -> Traditional {
        match self {
            ControllerKind::Lqr => Traditional::Lqr(LqrWeights::default()),
            ControllerKind::PidPaper => Traditional::PaperPid(PaperPidGains::default()),
            _ => Traditional::Pid,
        }
    }

    /// The learner's mapping; `None` for the PID or the LQR alone.
    pub fn mapping(self) -> Option<Mapping> {
        match self {
            ControllerKind::Pid | ControllerKind::PidPaper | ControllerKind::Lqr => None,
            ControllerKind::Lwpr2 => Some(Mapping::Lwpr2),
            ControllerKind::Lwpr4 => Some(Mapping::Lwpr4),
        }
    }

    /// A fresh learner set up as `config`, following the map as `signs` says, for a learning
    /// controller; `None` for the others.
    pub fn fresh_learner(self, config: super::LearnerConfig, signs: Signs) -> Option<Learner> {
        self.mapping()
            .map(|m| Learner::with_config(m, config).with_signs(signs))
    }

    /// Who plays: the traditional controller alone, or `learner` (fresh when `None`) beside it
    /// for a learning controller, all of them following the map as `signs` says.
    pub fn policy(self, signs: Signs, learner: Option<Learner>) -> Result<Policy, PolicyError> {
        match (self.mapping(), learner) {
            (None, Some(_)) => Err(PolicyError::LearnerWithoutMapping(self)),
            (None, None) => Ok(Policy::Traditional(signs)),
            (Some(wanted), Some(l)) if l.mapping != wanted => Err(PolicyError::WrongMapping {
                kind: self,
                given: l.mapping,
                wanted,
            }),
            (Some(_), Some(l)) if l.signs != signs => Err(PolicyError::OtherSigns {
                learned: l.signs,
                asked: signs,
            }),
            (Some(_), Some(l)) => Ok(Policy::Learner(l)),
            (Some(m), None) => Ok(Policy::Learner(Learner::new(m).with_signs(signs))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_controller_follows_the_sign_map_as_asked_and_a_learner_keeps_what_it_learned_with() {
        for kind in [
            ControllerKind::Pid,
            ControllerKind::PidPaper,
            ControllerKind::Lqr,
        ] {
            let p = kind.policy(Signs::SignMap, None).unwrap();
            assert_eq!(p.signs(), Signs::SignMap);
            assert!(p.learner().is_none());
        }
        for kind in [ControllerKind::Lwpr2, ControllerKind::Lwpr4] {
            for signs in [Signs::Paper, Signs::SignMap] {
                let p = kind.policy(signs, None).unwrap();
                assert_eq!(p.learner().map(|l| l.mapping), kind.mapping());
                assert_eq!(p.signs(), signs);
                assert_eq!(p.learner().unwrap().signs, signs);
            }
            let learned = kind.fresh_learner(Default::default(), Signs::SignMap);
            assert_eq!(
                kind.policy(Signs::Paper, learned).unwrap_err(),
                PolicyError::OtherSigns {
                    learned: Signs::SignMap,
                    asked: Signs::Paper
                }
            );
        }
        assert_eq!(Signs::Paper.sign([true, false]), [1.0, 1.0]);
        assert_eq!(Signs::SignMap.sign([true, false]), [-1.0, 1.0]);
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
