//! The protocol a table is played by: every setting of the loop that a result depends on, read
//! from one file (`protocols/paper.ron`, built in), each entry falling back on its typed default.
//! Its hash goes beside every table, so two tables played by different protocols never pass for
//! one.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::control::{
    ControllerKind, HoleHandover, LearnerConfig, LqrWeights, PaperPidGains, PidGains, Traditional,
};
use crate::estimation::EstimatorSettings;
use crate::planning::PlannerConfig;
use crate::ron_file::FileError;
use crate::runs::RunRules;

/// The committed protocol, compiled in: what `eval` plays by unless given `--protocol FILE`.
pub const BUILT_IN: &str = include_str!("../../protocols/paper.ron");

/// The loop's settings a table depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Protocol {
    /// The desired point's look-ahead and the speed profile along the path.
    pub planner: PlannerConfig,
    /// Our dual PID (`pid`), alone and, when chosen, beside the learners.
    pub pid: PidGains,
    /// The paper's PID (`pid-paper`), alone and, when chosen, beside the learners.
    pub pid_paper: PaperPidGains,
    /// The traditional controller the learners fall back on and learn from at first.
    pub learners_fall_back_on: Fallback,
    /// The LQR's weights (designed on each board's identified model).
    pub lqr: LqrWeights,
    /// How a fresh learner is set up.
    pub learner: LearnerConfig,
    /// Random exploration on the learner's commands, radians.
    pub exploration: f64,
    /// Where near a hole the traditional controller takes the command from the learner.
    pub hole_handover: HoleHandover,
    /// When a run ends and how it is scored.
    pub rules: RunRules,
    /// Runs a scenario's teacher plays before the controller.
    pub teacher_runs: usize,
    /// Simulated seconds of excitation each board's estimator is identified from.
    pub identification_s: f64,
    /// The estimator's chosen settings (process noise, gate, the sign-tolerant pair), put on
    /// each board's identified model.
    pub estimator: EstimatorSettings,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            planner: PlannerConfig::default(),
            pid: PidGains::default(),
            pid_paper: PaperPidGains::default(),
            learners_fall_back_on: Fallback::PidPaper,
            lqr: LqrWeights::default(),
            learner: LearnerConfig::default(),
            exploration: crate::control::exploration::LEARNER_EXPLORATION,
            hole_handover: HoleHandover::default(),
            rules: RunRules::default(),
            teacher_runs: 40,
            identification_s: 60.0,
            estimator: EstimatorSettings::default(),
        }
    }
}

/// Which PID the learners fall back on where they cannot predict yet (and learn from first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Fallback {
    /// The paper's PID, as in the paper.
    #[default]
    PidPaper,
    /// Our dual PID.
    Pid,
}

impl Fallback {
    /// The controller it is.
    pub fn controller(self) -> ControllerKind {
        match self {
            Fallback::PidPaper => ControllerKind::PidPaper,
            Fallback::Pid => ControllerKind::Pid,
        }
    }
}

impl Protocol {
    /// The traditional controller `controller` plays with, by this protocol's gains and weights:
    /// itself for the PIDs and the LQR, the fallback the protocol names for a learner.
    pub fn traditional(&self, controller: ControllerKind) -> Traditional {
        let own = match controller.mapping() {
            Some(_) => self.learners_fall_back_on.controller(),
            None => controller,
        };
        match own {
            ControllerKind::Lqr => Traditional::Lqr(self.lqr),
            ControllerKind::PidPaper => Traditional::PaperPid(self.pid_paper),
            _ => Traditional::Pid,
        }
    }
}

/// A protocol with where it came from and the hash of its text.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedProtocol {
    pub protocol: Protocol,
    /// The file it was read from, or `built-in protocols/paper.ron`.
    pub origin: String,
    /// BLAKE3 of the file's bytes, hex.
    pub hash: String,
}

impl LoadedProtocol {
    /// The built-in protocol.
    pub fn built_in() -> LoadedProtocol {
        let path = Path::new("protocols/paper.ron");
        LoadedProtocol::parse(BUILT_IN, path, "built-in protocols/paper.ron")
            .expect("the built-in protocol parses (tested)")
    }

    /// Reads the protocol at `path`.
    pub fn read(path: &Path) -> Result<LoadedProtocol, FileError> {
        let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
        LoadedProtocol::parse(&text, path, &path.display().to_string())
    }

    fn parse(text: &str, path: &Path, origin: &str) -> Result<LoadedProtocol, FileError> {
        let protocol: Protocol = ron::from_str(text).map_err(|e| FileError::Syntax {
            path: path.to_path_buf(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        protocol
            .check()
            .map_err(|what| FileError::invalid(path, what))?;
        Ok(LoadedProtocol {
            protocol,
            origin: origin.to_string(),
            hash: blake3::hash(text.as_bytes()).to_hex().to_string(),
        })
    }

    /// The line a table prints: which protocol, and its hash's first 16 digits.
    pub fn line(&self) -> String {
        format!("protocol: {} (blake3 {})", self.origin, self.short_hash())
    }

    pub fn short_hash(&self) -> &str {
        &self.hash[..16]
    }
}

impl Protocol {
    /// What no loop can play by, named by its entry.
    fn check(&self) -> Result<(), String> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("{name} is {v}; it must be a number at least 0"))
            }
        };
        let p = &self.pid;
        finite("pid.kp", p.kp)?;
        finite("pid.ki", p.ki)?;
        finite("pid.kd", p.kd)?;
        finite("pid.ki_lag", p.ki_lag)?;
        finite("pid.limit", p.limit)?;
        self.pid_paper.check("pid_paper")?;
        self.learner
            .check()
            .map_err(|what| format!("learner.{what}"))?;
        self.hole_handover
            .check()
            .map_err(|what| format!("hole_handover.{what}"))?;
        finite("exploration", self.exploration)?;
        if self.exploration > 0.1 {
            return Err(format!(
                "exploration is {} rad; at most 0.1",
                self.exploration
            ));
        }
        if !(self.identification_s.is_finite() && self.identification_s >= 10.0) {
            return Err(format!(
                "identification_s is {}; identification needs at least 10 s",
                self.identification_s
            ));
        }
        self.estimator
            .check()
            .map_err(|what| format!("estimator.{what}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_protocol_reads_and_a_changed_entry_changes_it_and_its_hash() {
        let built_in = LoadedProtocol::built_in();
        let changed = BUILT_IN.replacen("kp: 4.0", "kp: 5.5", 1);
        assert_ne!(changed, BUILT_IN, "the built-in file names pid.kp as 4.0");
        let read = LoadedProtocol::parse(&changed, Path::new("p.ron"), "p.ron").unwrap();
        assert_eq!(read.protocol.pid.kp, 5.5);
        assert_eq!(
            Protocol {
                pid: PidGains {
                    kp: built_in.protocol.pid.kp,
                    ..read.protocol.pid
                },
                ..read.protocol.clone()
            },
            built_in.protocol
        );
        assert_ne!(read.hash, built_in.hash);
    }

    #[test]
    fn a_missing_entry_is_its_default_and_a_bad_one_is_named() {
        let p = LoadedProtocol::parse("(teacher_runs: 7)", Path::new("p.ron"), "p.ron").unwrap();
        assert_eq!(p.protocol.teacher_runs, 7);
        assert_eq!(p.protocol.pid, PidGains::default());
        let e = LoadedProtocol::parse("(exploration: 0.5)", Path::new("p.ron"), "p.ron");
        let message = e.unwrap_err().to_string();
        assert!(message.starts_with("p.ron: exploration"), "{message}");
        let e = LoadedProtocol::parse("(\n  exploraton: 0.0)", Path::new("p.ron"), "p.ron");
        let message = e.unwrap_err().to_string();
        assert!(message.starts_with("p.ron:2:"), "{message}");
        let e = LoadedProtocol::parse(
            "(estimator: (sign: (forget: 1.5)))",
            Path::new("p.ron"),
            "p.ron",
        );
        let message = e.unwrap_err().to_string();
        assert!(
            message.starts_with("p.ron: estimator.sign.forget"),
            "{message}"
        );
        for (text, named) in [
            (
                "(estimator: (sign_map: (cell_m: 0.0)))",
                "p.ron: estimator.sign_map.cell_m",
            ),
            ("(learner: (confident: 2.0))", "p.ron: learner.confident"),
            (
                "(hole_handover: (blend_m: -1.0))",
                "p.ron: hole_handover.blend_m",
            ),
            ("(pid_paper: (kp: -1.0))", "p.ron: pid_paper.kp"),
        ] {
            let e = LoadedProtocol::parse(text, Path::new("p.ron"), "p.ron");
            let message = e.unwrap_err().to_string();
            assert!(message.starts_with(named), "{text}: {message}");
        }
    }
}
