//! The learning controllers of the paper: per axis an LWPR inverse model from the current
//! velocity and the wanted next velocity (LWPR-2), or those plus the ball's position (LWPR-4),
//! to the control signal. The next velocity enters as its change from the current one (the
//! same information; see [`Learner::input`]); the velocity asked for is the planner's plus a
//! pull back to the path ([`wanted_velocity`]). Trained after every tick on what happened,
//! whoever acted; where the model has no confident prediction yet, the PID acts.

use serde::{Deserialize, Serialize};

use std::path::Path;

use super::policy::Signs;
use crate::learning::lwpr::{Lwpr, LwprError, ModelFile};
use crate::ron_file::{FileError, read_ron, write_ron};

/// Which inputs the inverse model takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mapping {
    /// (v, v⁺) → u per axis.
    Lwpr2,
    /// (v, p_outer, p_inner, v⁺) → u per axis.
    Lwpr4,
}

impl Mapping {
    /// Inputs of each axis's model.
    pub fn inputs(self) -> usize {
        match self {
            Mapping::Lwpr2 => 2,
            Mapping::Lwpr4 => 4,
        }
    }
}

/// Per axis, −1 where the estimator found the command acting `negated`, else 1.
pub fn sign_map_sign(negated: [bool; 2]) -> [f64; 2] {
    negated.map(|n| if n { -1.0 } else { 1.0 })
}

/// Scales that bring inputs and output to about unit size for LWPR's metric; the velocity's change
/// over the horizon has the velocity's scale (docs/tuning.md#velocity_scale).
const VELOCITY_SCALE: f64 = 0.1;
const CONTROL_SCALE: f64 = 0.05;
/// A field's linear model is not extrapolated beyond this many standard deviations of its own data
/// (`Params::extrapolation_sd`): a field whose metric stays wider than its data answers far queries
/// wildly (docs/tuning.md#extrapolation_sd).
const EXTRAPOLATION_SD: f64 = 3.0;
/// The same bound along the velocity's change, the input a learner is asked to reach: there the
/// field's slope is the inverse gain a controller needs, so it may reach further
/// (docs/tuning.md#command_extrapolation_sd).
const COMMAND_EXTRAPOLATION_SD: f64 = 6.0;
/// Activation a trustworthy field must reach for the model to act.
const CONFIDENT: f64 = 0.2;
/// Where no field reaches [`CONFIDENT`], a learner acting on LWPR's confidence asks the fields
/// activated above this instead (the nearest ones dominate) and holds its axis level only where
/// none is (docs/tuning.md#uncovered_cutoff).
const UNCOVERED_CUTOFF: f64 = 0.01;
/// Ticks between a command and the velocity it is learned to produce ("the next state"): a command
/// shows in the ball's velocity only after the servo's lag and the sensing latency
/// (docs/tuning.md#horizon_ticks).
pub const HORIZON_TICKS: usize = 7;
/// The learner's own pull back to the path, (m/s) per metre off it: the velocity it is asked for is
/// the planner's plus this times the way back to the path's nearest point. The planner's velocity
/// steers back only by its look-ahead's direction, where the PID adds its own position gain
/// (docs/tuning.md#path_pull).
pub const PATH_PULL: f64 = 3.0;

/// Samples (forgetting-weighted) a field must have seen for the model to act on it.
const MIN_DATA: f64 = 100.0;

/// When the learner's prediction is trusted to act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Support {
    /// A trustworthy field activated above the cutoff that has seen 100+ samples around the
    /// query (within 2.5 σ of its data per input). A learner that starts from nothing needs
    /// this: acting on a field fitted on other data (a ball at rest, say) can lock it out of
    /// ever seeing the data it lacks.
    Data,
    /// Any trustworthy field activated above the cutoff (LWPR's own confidence); where none is, the
    /// weakly activated fields answer ([`UNCOVERED_CUTOFF`]), and where none of those is either,
    /// the learner holds its axis level instead of handing it to the PID (for a learner taught
    /// first, whose fields cover the path, the PID is wrong where the board is reversed). The loop
    /// no longer sets a learner up so (see [`LearnerConfig::default`]); a learner saved with it
    /// acts so (docs/tuning.md#supportactivation).
    Activation,
}

/// How a learner is set up: every constant of the learning controller, the protocol's
/// `learner` entry (each left out takes the default below).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerConfig {
    /// Position scale of LWPR-4's metric per axis, metres: the initial fields are about half
    /// this wide.
    pub position_scale: [f64; 2],
    pub support: Support,
    /// The velocity's scale for LWPR's metric, m/s ([`VELOCITY_SCALE`]).
    pub velocity_scale: f64,
    /// The command's scale, radians ([`CONTROL_SCALE`]).
    pub control_scale: f64,
    /// A field's linear model reaches this many SDs of its data ([`EXTRAPOLATION_SD`]).
    pub extrapolation_sd: f64,
    /// The same along the velocity's change ([`COMMAND_EXTRAPOLATION_SD`]).
    pub command_extrapolation_sd: f64,
    /// Activation a trustworthy field must reach to act ([`CONFIDENT`]).
    pub confident: f64,
    /// The weak activation asked where none is confident ([`UNCOVERED_CUTOFF`]).
    pub uncovered_cutoff: f64,
    /// Samples a field must have seen to act ([`MIN_DATA`]).
    pub min_data: f64,
    /// Ticks from a command to the velocity it is learned to produce ([`HORIZON_TICKS`]).
    pub horizon_ticks: usize,
    /// (m/s) per metre of pull back to the path in the velocity asked for ([`PATH_PULL`]).
    pub path_pull: f64,
    /// LWPR's initial distance metric, spherical ([`INIT_D`]).
    pub init_d: f64,
    /// LWPR's metric learning rate ([`INIT_ALPHA`]).
    pub init_alpha: f64,
    /// Activation below which LWPR adds a field ([`W_GEN`]).
    pub w_gen: f64,
}

/// LWPR's initial metric, learning rate and field-adding threshold for the learners
/// (docs/tuning.md#init_alpha).
const INIT_D: f64 = 4.0;
const INIT_ALPHA: f64 = 100.0;
const W_GEN: f64 = 0.2;

impl LearnerConfig {
    /// The velocity a learner is asked for: the planner's `desired` one plus the path pull from
    /// `position` back to the path's `nearest` point.
    pub fn wanted_velocity(
        &self,
        desired: [f64; 2],
        nearest: [f64; 2],
        position: [f64; 2],
    ) -> [f64; 2] {
        [0, 1].map(|i| desired[i] + self.path_pull * (nearest[i] - position[i]))
    }

    /// What no learner can be set up with, named by its entry.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("position_scale[0]", self.position_scale[0]),
            ("position_scale[1]", self.position_scale[1]),
            ("velocity_scale", self.velocity_scale),
            ("control_scale", self.control_scale),
            ("extrapolation_sd", self.extrapolation_sd),
            ("command_extrapolation_sd", self.command_extrapolation_sd),
            ("confident", self.confident),
            ("uncovered_cutoff", self.uncovered_cutoff),
            ("init_d", self.init_d),
            ("init_alpha", self.init_alpha),
            ("w_gen", self.w_gen),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} is {v}; it must be a positive number"));
            }
        }
        for (name, v) in [
            ("confident", self.confident),
            ("uncovered_cutoff", self.uncovered_cutoff),
            ("w_gen", self.w_gen),
        ] {
            if v >= 1.0 {
                return Err(format!("{name} is {v}; an activation is below 1"));
            }
        }
        if !(self.min_data.is_finite() && self.min_data >= 0.0) {
            return Err(format!("min_data is {}; at least 0", self.min_data));
        }
        if !(self.path_pull.is_finite() && self.path_pull >= 0.0) {
            return Err(format!("path_pull is {}; at least 0", self.path_pull));
        }
        if !(1..=100).contains(&self.horizon_ticks) {
            return Err(format!(
                "horizon_ticks is {}; between 1 and 100",
                self.horizon_ticks
            ));
        }
        Ok(())
    }
}

impl Default for LearnerConfig {
    /// The learner's one set-up, taught first or not. Wide in position: the position dependence
    /// (2a's offset in half the board) is learned by the metrics narrowing where it matters;
    /// narrower fields from the start starve the mazes' learner of data. A reversal, which wide
    /// fields cannot resolve, is taken out of the mapping: the command is learned as it acts, with
    /// the sign the estimator found where the ball is (`learning::plugin`;
    /// docs/tuning.md#learnerconfigdefault).
    fn default() -> Self {
        LearnerConfig {
            position_scale: [1.0, 1.0],
            support: Support::Data,
            velocity_scale: VELOCITY_SCALE,
            control_scale: CONTROL_SCALE,
            extrapolation_sd: EXTRAPOLATION_SD,
            command_extrapolation_sd: COMMAND_EXTRAPOLATION_SD,
            confident: CONFIDENT,
            uncovered_cutoff: UNCOVERED_CUTOFF,
            min_data: MIN_DATA,
            horizon_ticks: HORIZON_TICKS,
            path_pull: PATH_PULL,
            init_d: INIT_D,
            init_alpha: INIT_ALPHA,
            w_gen: W_GEN,
        }
    }
}

/// Both axes' inverse models.
#[derive(Debug, Clone)]
pub struct Learner {
    pub mapping: Mapping,
    pub config: LearnerConfig,
    /// Whether its commands are learned and given with the estimator's sign map (the same
    /// model then serves a board reversed in one region, 2b) or as sent, as the paper's.
    pub signs: Signs,
    models: [Lwpr; 2],
}

impl Learner {
    pub fn new(mapping: Mapping) -> Learner {
        Learner::with_config(mapping, LearnerConfig::default())
    }

    pub fn with_config(mapping: Mapping, config: LearnerConfig) -> Learner {
        let n_in = mapping.inputs();
        let make = || {
            let mut m = Lwpr::new(n_in, 1).expect("valid sizes");
            let p = m.params_mut();
            let v = config.velocity_scale;
            let norm: Vec<f64> = match mapping {
                Mapping::Lwpr2 => vec![v, v],
                Mapping::Lwpr4 => vec![v, config.position_scale[0], config.position_scale[1], v],
            };
            p.norm_in = norm;
            p.norm_out = vec![config.control_scale];
            p.extrapolation_sd = Some(config.extrapolation_sd);
            p.extrapolation_sd_in = vec![config.extrapolation_sd; n_in];
            p.extrapolation_sd_in[n_in - 1] = config.command_extrapolation_sd;
            // Fields weighed by their fit as well as their activation: a wide field grown over two
            // regimes must not outvote a local one that fits (docs/tuning.md#weight_by_fit).
            p.weight_by_fit = true;
            p.set_init_d_spherical(config.init_d)
                .expect("checked positive");
            // The distance metric's learning rate: fields shrink faster to where their data agree
            // (docs/tuning.md#init_alpha).
            p.set_init_alpha(config.init_alpha)
                .expect("checked positive");
            p.w_gen = config.w_gen;
            m
        };
        Learner {
            mapping,
            config,
            signs: Signs::Paper,
            models: [make(), make()],
        }
    }

    /// The same learner, learning and acting with `signs` (a fresh one: its data so far were
    /// learned with its own).
    pub fn with_signs(self, signs: Signs) -> Learner {
        Learner { signs, ..self }
    }

    /// Axis `axis`'s input: the velocity and the change to the next velocity, with the position for
    /// LWPR-4. The change rather than the next velocity itself: along the path the two velocities
    /// are nearly equal, and a local linear fit of (v, v⁺) weighed the command against their common
    /// part; the change is what the command makes (docs/tuning.md#the-velocity-change-input).
    fn input(
        &self,
        axis: usize,
        velocity: [f64; 2],
        position: [f64; 2],
        next_velocity: [f64; 2],
    ) -> Vec<f64> {
        match self.mapping {
            Mapping::Lwpr2 => vec![velocity[axis], next_velocity[axis] - velocity[axis]],
            Mapping::Lwpr4 => vec![
                velocity[axis],
                position[0],
                position[1],
                next_velocity[axis] - velocity[axis],
            ],
        }
    }

    /// The command per axis to send that should turn `velocity` into `wanted` by the next
    /// tick, where the model is confident; `negated` is the estimator's finding where the ball
    /// is (used as [`Learner::signs`] says).
    pub fn command(
        &self,
        velocity: [f64; 2],
        position: [f64; 2],
        wanted: [f64; 2],
        negated: [bool; 2],
    ) -> [Option<f64>; 2] {
        let sign = self.signs.sign(negated);
        [0, 1].map(|axis| {
            let x = self.input(axis, velocity, position, wanted);
            if self.config.support == Support::Data && !self.supported(axis, &x) {
                return None;
            }
            let covered = self.models[axis]
                .predict_covered(&x, self.config.confident)
                .ok()?[0];
            // Uncovered, a learner that acts on LWPR's confidence asks the weakly activated
            // fields, else holds its axis level, rather than hand it to the PID (see
            // `Support::Activation`); the data rule never gets here uncovered (a supported query
            // has an activated trustworthy field).
            let u = match (covered, self.config.support) {
                (Some(u), _) => u,
                (None, Support::Activation) => self.models[axis]
                    .predict_covered(&x, self.config.uncovered_cutoff)
                    .ok()?[0]
                    .unwrap_or(0.0),
                (None, Support::Data) => return None,
            };
            u.is_finite().then_some(sign[axis] * u)
        })
    }

    /// Whether a trustworthy field activated above `CONFIDENT` has seen data around `x`: a
    /// field fitted on one kind of data (a ball at rest, say) extrapolates to others badly, and
    /// a learner that acts on that can lock itself out of ever seeing them.
    fn supported(&self, axis: usize, x: &[f64]) -> bool {
        let model = &self.models[axis];
        let norm = &model.params().norm_in;
        let xn: Vec<f64> = x.iter().zip(norm).map(|(v, n)| v / n).collect();
        let n = xn.len();
        model.receptive_fields(0).iter().any(|rf| {
            if !rf.trustworthy || rf.n_data[0] < self.config.min_data {
                return false;
            }
            let dx: Vec<f64> = (0..n).map(|i| xn[i] - rf.c[i]).collect();
            let q: f64 = (0..n)
                .map(|j| dx[j] * (0..n).map(|i| rf.d[i + j * n] * dx[i]).sum::<f64>())
                .sum();
            let inside =
                (0..n).all(|i| (xn[i] - rf.mean_x[i]).abs() <= 2.5 * rf.var_x[i].sqrt() + 0.02);
            (-0.5 * q).exp() > self.config.confident && inside
        })
    }

    /// Learns from one tick: at `velocity` and `position`, command `u` as sent led to
    /// `next_velocity`; `negated` is the estimator's finding there (used as [`Learner::signs`]
    /// says).
    pub fn learn(
        &mut self,
        velocity: [f64; 2],
        position: [f64; 2],
        u: [f64; 2],
        negated: [bool; 2],
        next_velocity: [f64; 2],
    ) -> Result<(), LwprError> {
        let sign = self.signs.sign(negated);
        for (axis, command) in u.iter().enumerate() {
            let x = self.input(axis, velocity, position, next_velocity);
            self.models[axis].update(&x, &[sign[axis] * command])?;
        }
        Ok(())
    }

    pub fn receptive_fields(&self) -> usize {
        self.models
            .iter()
            .map(|m| m.receptive_fields(0).len())
            .sum()
    }

    pub fn models(&self) -> &[Lwpr; 2] {
        &self.models
    }
}

/// A learner as written to a file by `--save-model`.
#[derive(Serialize, Deserialize)]
struct LearnerFile {
    format: String,
    version: u32,
    mapping: Mapping,
    #[serde(default)]
    config: LearnerConfig,
    /// Absent in files saved before every controller could follow the map: LWPR-4 followed it
    /// then, LWPR-2 did not.
    #[serde(default)]
    signs: Option<Signs>,
    outer: ModelFile,
    inner: ModelFile,
}

const LEARNER_FORMAT: &str = "labyrinth-learner";
/// 2: the input holds the velocity's change, not the next velocity (a version 1 learner would
/// answer the wrong question). 3: LWPR-2 learns commands as sent, no longer signed by the
/// estimator's sign map; LWPR-4 still is, so its version 2 files are the same and still load.
const LEARNER_VERSION: u32 = 3;

impl Learner {
    /// Writes both axes' models (RON, floats exact).
    pub fn save(&self, path: &Path) -> Result<(), FileError> {
        let [outer, inner] = [0, 1].map(|i| self.models[i].to_document());
        let file = LearnerFile {
            format: LEARNER_FORMAT.into(),
            version: LEARNER_VERSION,
            mapping: self.mapping,
            config: self.config,
            signs: Some(self.signs),
            outer,
            inner,
        };
        // Whole or not at all: a crash mid-save keeps the old model.
        write_ron(path, &file, ron::ser::PrettyConfig::new().depth_limit(3))
    }

    /// Reads a learner written by [`Learner::save`]; it must be of `mapping`.
    pub fn load(path: &Path, mapping: Mapping) -> Result<Learner, FileError> {
        let file: LearnerFile = read_ron(path)?;
        let same_meaning = file.version == LEARNER_VERSION
            || (file.version == 2 && file.mapping == Mapping::Lwpr4);
        if file.format != LEARNER_FORMAT || !same_meaning {
            return Err(FileError::invalid(
                path,
                format!(
                    "not a learner of version {LEARNER_VERSION} (format {:?}, version {}, {:?}; \
                 learners saved before the velocity-change input, and LWPR-2 learners saved \
                 while they followed the estimator's sign map, must be trained again)",
                    file.format, file.version, file.mapping
                ),
            ));
        }
        if file.mapping != mapping {
            return Err(FileError::invalid(
                path,
                format!(
                    "the model is {:?}, the controller asked for is {mapping:?}",
                    file.mapping
                ),
            ));
        }
        if let Err(what) = file.config.check() {
            return Err(FileError::invalid(path, format!("config.{what}")));
        }
        let mut models = Vec::new();
        for (name, doc) in [("outer", file.outer), ("inner", file.inner)] {
            let m = Lwpr::from_document(doc)
                .map_err(|e| FileError::invalid(path, format!("{name} axis: {e}")))?;
            if m.params().n_in != mapping.inputs() || m.params().n_out != 1 {
                return Err(FileError::invalid(
                    path,
                    format!("{name} axis has the wrong input size"),
                ));
            }
            models.push(m);
        }
        let inner = models.pop().expect("two models");
        let outer = models.pop().expect("two models");
        let signs = file.signs.unwrap_or(match mapping {
            Mapping::Lwpr2 => Signs::Paper,
            Mapping::Lwpr4 => Signs::SignMap,
        });
        Ok(Learner {
            mapping,
            config: file.config,
            signs,
            models: [outer, inner],
        })
    }
}

#[cfg(test)]
mod tests;
