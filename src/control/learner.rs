//! The learning controllers of the paper: per axis an LWPR inverse model from the current
//! velocity and the wanted next velocity (LWPR-2), or those plus the ball's position (LWPR-4),
//! to the control signal. The next velocity enters as its change from the current one (the
//! same information; see [`Learner::input`]); the velocity asked for is the planner's plus a
//! pull back to the path ([`wanted_velocity`]). Trained after every tick on what happened,
//! whoever acted; where the model has no confident prediction yet, the PID acts.

use serde::{Deserialize, Serialize};

use std::path::Path;

use crate::learning::lwpr::{Lwpr, LwprError, ModelFile};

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

    /// Per axis, the sign this mapping's commands are learned and given with where the
    /// estimator found the command acting `negated` (`BallState::negated`). The estimator's sign
    /// map is a function of the ball's position, so only the mapping that is told the position
    /// follows it: LWPR-4 learns each command as it acted, one mapping over a board reversed in
    /// one region (2b); LWPR-2 maps velocities alone, as the paper's (v, v⁺) → u, and learns
    /// commands as sent, so that in 2b its two halves' opposite commands meet in one model.
    pub fn sign(self, negated: [bool; 2]) -> [f64; 2] {
        match self {
            Mapping::Lwpr2 => [1.0; 2],
            Mapping::Lwpr4 => sign_map_sign(negated),
        }
    }
}

/// Per axis, −1 where the estimator found the command acting `negated`, else 1.
pub fn sign_map_sign(negated: [bool; 2]) -> [f64; 2] {
    negated.map(|n| if n { -1.0 } else { 1.0 })
}

/// Scales that bring inputs and output to about unit size for LWPR's metric (the velocity's
/// change over the horizon has the velocity's scale: at 0.05 LWPR-4 in 2b finished 254 of 300
/// late runs on the tuning seeds 101–110, at 0.2 176, at 0.1 290).
const VELOCITY_SCALE: f64 = 0.1;
const CONTROL_SCALE: f64 = 0.05;
/// A field's linear model is not extrapolated beyond this many standard deviations of its own
/// data (`Params::extrapolation_sd`). A field whose metric stays wider than its data (fitted on
/// a narrow band of the path) answered queries 9 σ away in position with −1 rad, and a run of
/// 2b ended against the wall (tuning seed 117, run 82). LWPR-4 in 2b, tuning seeds 101–120,
/// late runs finished of 600: unbounded 439, 2 σ 375, 2.5 σ 499, 3 σ 522, 3.5 σ 484.
const EXTRAPOLATION_SD: f64 = 3.0;
/// The same bound along the input the learner is asked to reach, the velocity's change: there
/// the field's slope is the inverse gain a controller needs (a larger change, a larger command,
/// up to the servo's limit), and at 3 σ a ball far from its usual speed (running at twice the
/// planner's toward a turn, or stuck at rest on a dusty patch) got a few mrad where it needed
/// tens, and ran to the wall (2b, tuning seed 104, run 96). LWPR-4 in 2b, tuning seeds
/// 101–120, late runs finished of 600: 3 σ 549, 4.5 σ 564, 6 σ 575, 9 σ 546, unbounded 516;
/// scenarios 1, 2a and 3 on 101–103 within 0.07 mm (with [`UNCOVERED_CUTOFF`]).
const COMMAND_EXTRAPOLATION_SD: f64 = 6.0;
/// Activation a trustworthy field must reach for the model to act.
const CONFIDENT: f64 = 0.2;
/// Where no field reaches [`CONFIDENT`], a learner acting on LWPR's confidence asks the fields
/// activated above this instead (the nearest ones dominate) and holds its axis level only where
/// none is: a ball that cut the maze's turn near 2b's reversal had the inner axis held level
/// for 0.6 s while it had to climb, and missed the turn in every forward run after (tuning seed
/// 101). LWPR-4 in 2b (with [`COMMAND_EXTRAPOLATION_SD`]), tuning seeds 101–120, late runs
/// finished of 600: held level 575, 0.01 581, 0.001 562.
const UNCOVERED_CUTOFF: f64 = 0.01;
/// Ticks between a command and the velocity it is learned to produce ("the next state"): a
/// command shows in the ball's velocity only after the servo's lag and the sensing latency, so
/// the velocity one tick later says little about it. First measured on flat-sine (RMSOE of runs
/// 31–60, LWPR-2): 2.0 mm at 1 tick, 1.5 at 5, 1.07 at 8, 1.26 at 10. Re-chosen with the
/// [`PATH_PULL`] on the realistic board's tuning seeds (runs 171–200, no exploration): LWPR-4 in
/// scenario 3 (101–103) 1.59 mm at 6 ticks, 1.61 at 7, 1.74 at 8, 2.35 at 10 (the PID 1.66); in 2b
/// (101–120) 531, 549 and 557 of 600 late runs finished at 6, 7 and 8. 7: the learners at or
/// below the PID in 1, 2a and 3 on 101–103 (at 8 LWPR-4 is above it in 3), for 8 fewer in 2b.
pub const HORIZON_TICKS: usize = 7;
/// The learner's own pull back to the path, (m/s) per metre off it: the velocity it is asked for
/// is the planner's plus this times the way back to the path's nearest point. The planner's
/// velocity points at the look-ahead point, which steers back only by its direction (3 s⁻¹ at
/// 20 mm and 0.06 m/s, less where the profile slows), where the PID adds its own position gain
/// on top. LWPR-4, realistic board, tuning seeds, runs 171–200: in scenario 1 (101–105, with the
/// exploration then on) 2.08 mm without, 1.99 at 1, 1.96 at 2, 2.03 at 3, 2.13 at 4 (the PID
/// 1.91); without exploration (101–103, 8 ticks) LWPR-4 / LWPR-2 at 2: 1.79 / 1.89 in 1, 1.96 /
/// 2.16 in 2a, 1.77 / 1.82 in 3; at 3: 1.74 / 1.84, 1.83 / 1.95, 1.74 / 1.78; at 4: 1.77 / 1.86,
/// 1.84 / 1.97, 1.81 / 1.81. In 2b (101–120, 7 ticks) 497, 549 and 529 of 600 late runs
/// finished at 2, 3 and 4.
pub const PATH_PULL: f64 = 3.0;

/// The velocity a learner is asked for: the planner's `desired` one plus the [`PATH_PULL`] from
/// `position` back to the path's `nearest` point.
pub fn wanted_velocity(desired: [f64; 2], nearest: [f64; 2], position: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|i| desired[i] + PATH_PULL * (nearest[i] - position[i]))
}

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
    /// Any trustworthy field activated above the cutoff (LWPR's own confidence); where none is,
    /// the weakly activated fields answer ([`UNCOVERED_CUTOFF`]), and where none of those is
    /// either, the learner holds its axis level instead of handing it to the PID. For a learner
    /// taught first, whose fields already cover the path: where the PID is wrong (2b's bottom
    /// half) the stricter rule hands it the ball at the worst places, and so does handing it the
    /// uncovered queries (2b on the tuning seeds 101–110, late runs finished: 250 of 300
    /// holding level, 53 with the PID there; 111–120: 153 and 129). The loop no longer sets a
    /// learner up so (see [`LearnerConfig::default`]); a learner saved with it acts so.
    Activation,
}

/// How a learner is set up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LearnerConfig {
    /// Position scale of LWPR-4's metric per axis, metres: the initial fields are about half
    /// this wide.
    pub position_scale: [f64; 2],
    pub support: Support,
}

impl Default for LearnerConfig {
    /// The learner's one set-up, taught first or not. Wide in position: the position dependence
    /// (2a's offset in half the board) is learned by the metrics narrowing where it matters.
    /// Chosen beside the sign map (of 0.01 m cells then) on the tuning seeds 101–105 (LWPR-4, runs 171–200 pooled, in 1,
    /// 2a, 2b and 3; 2026-12-21): 1 m 1.73, 1.76, 3.87 (150 of 150 finished), 1.56 mm; 0.5 m
    /// 1.68, 1.91, 3.22 (149), 1.55; 2 m 1.75, 1.98, 3.23 (145), 1.56. Narrower fields from the
    /// start left LWPR-4 with too little data per field (scenario 1, ideal board, seed 1,
    /// earlier: 5.8 mm at 0.2 m, 1.1 mm at 1 m), and fields of 1 × 0.03 m stalled the ball on
    /// brio-hard (tuning seeds 101–103, runs 121–150 finished: 28, 3 and 21 of 30 against 29, 26
    /// and 28). 2b's reversal, which wide fields cannot resolve, is taken out of the mapping: the
    /// command is learned as it acts, with the sign the estimator found where the ball is
    /// (`learning::plugin`). Until 2026-12-21 a learner taught first (2b's teacher, recordings)
    /// had fields of 0.1 × 0.03 m acting on LWPR's confidence instead (2b, tuning seeds 101–105:
    /// 145 of 150 late runs; one set-up now: 150).
    fn default() -> Self {
        LearnerConfig {
            position_scale: [1.0, 1.0],
            support: Support::Data,
        }
    }
}

/// Both axes' inverse models.
#[derive(Debug, Clone)]
pub struct Learner {
    pub mapping: Mapping,
    pub config: LearnerConfig,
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
            let norm: Vec<f64> = match mapping {
                Mapping::Lwpr2 => vec![VELOCITY_SCALE, VELOCITY_SCALE],
                Mapping::Lwpr4 => vec![
                    VELOCITY_SCALE,
                    config.position_scale[0],
                    config.position_scale[1],
                    VELOCITY_SCALE,
                ],
            };
            p.norm_in = norm;
            p.norm_out = vec![CONTROL_SCALE];
            p.extrapolation_sd = Some(EXTRAPOLATION_SD);
            p.extrapolation_sd_in = vec![EXTRAPOLATION_SD; n_in];
            p.extrapolation_sd_in[n_in - 1] = COMMAND_EXTRAPOLATION_SD;
            // Fields weighed by their fit as well as their activation: a field grown wide over
            // both halves of 2b's board (data spread 54 mm in y, cross-validated error 32 mrad)
            // answered a query in the reversed half with −37 mrad at activation 0.98 where the
            // local field (7 mrad, activation 0.8) said +9, and the ball ran away in every run
            // after (tuning seed 114, exploration 0.02). LWPR-4 in 2b, tuning seeds 101–120, late
            // runs finished: 542 of 600 against 522, boards with 27 or more of 30 18 against 16;
            // also leaving out fields worse than 25 mrad: 531 (15 mrad: 513).
            p.weight_by_fit = true;
            p.set_init_d_spherical(4.0).expect("positive");
            // The distance metric's learning rate: fields that shrink faster to where their
            // data agree. Tuning seeds 101–120, LWPR-4 in 2b, late runs finished of 600:
            // 50 → 542, 100 → 568, 150 → 547, 200 → 519; brio-hard (runs 121–150, of 600)
            // 548 → 553; scenarios 1, 2a, 3 on 101–103 within 0.14 mm (1 better by 0.14).
            p.set_init_alpha(100.0).expect("positive");
            p.w_gen = 0.2;
            m
        };
        Learner {
            mapping,
            config,
            models: [make(), make()],
        }
    }

    /// Axis `axis`'s input: the velocity and the change to the next velocity, with the position
    /// for LWPR-4. The change rather than the next velocity itself: along the path the two
    /// velocities are nearly equal, and a local linear fit of (v, v⁺) weighed the command
    /// against their common part; the change is what the command makes. LWPR-4 in 2b, tuning
    /// seeds 101–120, late runs finished: 439 of 600 against 390 with (v, v⁺) (the outer axis's
    /// learned gain had been a third of the teacher's on some boards), scenarios 1, 2a and 3
    /// within 0.1 mm (101–103).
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
    /// is (see [`Mapping::sign`]).
    pub fn command(
        &self,
        velocity: [f64; 2],
        position: [f64; 2],
        wanted: [f64; 2],
        negated: [bool; 2],
    ) -> [Option<f64>; 2] {
        let sign = self.mapping.sign(negated);
        [0, 1].map(|axis| {
            let x = self.input(axis, velocity, position, wanted);
            if self.config.support == Support::Data && !self.supported(axis, &x) {
                return None;
            }
            let covered = self.models[axis].predict_covered(&x, CONFIDENT).ok()?[0];
            // Uncovered, a learner that acts on LWPR's confidence asks the weakly activated
            // fields, else holds its axis level, rather than hand it to the PID (see
            // `Support::Activation`); the data rule never gets here uncovered (a supported query
            // has an activated trustworthy field).
            let u = match (covered, self.config.support) {
                (Some(u), _) => u,
                (None, Support::Activation) => self.models[axis]
                    .predict_covered(&x, UNCOVERED_CUTOFF)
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
            if !rf.trustworthy || rf.n_data[0] < MIN_DATA {
                return false;
            }
            let dx: Vec<f64> = (0..n).map(|i| xn[i] - rf.c[i]).collect();
            let q: f64 = (0..n)
                .map(|j| dx[j] * (0..n).map(|i| rf.d[i + j * n] * dx[i]).sum::<f64>())
                .sum();
            let inside =
                (0..n).all(|i| (xn[i] - rf.mean_x[i]).abs() <= 2.5 * rf.var_x[i].sqrt() + 0.02);
            (-0.5 * q).exp() > CONFIDENT && inside
        })
    }

    /// Learns from one tick: at `velocity` and `position`, command `u` as sent led to
    /// `next_velocity`; `negated` is the estimator's finding there (see [`Mapping::sign`]).
    pub fn learn(
        &mut self,
        velocity: [f64; 2],
        position: [f64; 2],
        u: [f64; 2],
        negated: [bool; 2],
        next_velocity: [f64; 2],
    ) -> Result<(), LwprError> {
        let sign = self.mapping.sign(negated);
        for (axis, command) in u.iter().enumerate() {
            let x = self.input(axis, velocity, position, next_velocity);
            self.models[axis].update(&x, &[sign[axis] * command])?;
        }
        Ok(())
    }

    pub fn receptive_fields(&self) -> usize {
        self.models.iter().map(|m| m.num_rfs()[0]).sum()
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
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let [outer, inner] = [0, 1].map(|i| self.models[i].to_document());
        let file = LearnerFile {
            format: LEARNER_FORMAT.into(),
            version: LEARNER_VERSION,
            mapping: self.mapping,
            config: self.config,
            outer,
            inner,
        };
        let config = ron::ser::PrettyConfig::new().depth_limit(3);
        let text = ron::ser::to_string_pretty(&file, config)?;
        // Whole or not at all: a crash mid-save keeps the old model.
        crate::ron_file::write_atomic(path, text.as_bytes())
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }

    /// Reads a learner written by [`Learner::save`]; it must be of `mapping`.
    pub fn load(path: &Path, mapping: Mapping) -> anyhow::Result<Learner> {
        let file: LearnerFile = crate::ron_file::read_ron(path)?;
        let same_meaning = file.version == LEARNER_VERSION
            || (file.version == 2 && file.mapping == Mapping::Lwpr4);
        if file.format != LEARNER_FORMAT || !same_meaning {
            anyhow::bail!(
                "{}: not a learner of version {LEARNER_VERSION} (format {:?}, version {}, {:?}; \
                 learners saved before the velocity-change input, and LWPR-2 learners saved \
                 while they followed the estimator's sign map, must be trained again)",
                path.display(),
                file.format,
                file.version,
                file.mapping
            );
        }
        if file.mapping != mapping {
            anyhow::bail!(
                "{}: the model is {:?}, the controller asked for is {mapping:?}",
                path.display(),
                file.mapping
            );
        }
        if let Some(v) = file
            .config
            .position_scale
            .iter()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            anyhow::bail!(
                "{}: config.position_scale holds {v}, must be positive numbers",
                path.display()
            );
        }
        let mut models = Vec::new();
        for (name, doc) in [("outer", file.outer), ("inner", file.inner)] {
            let m = Lwpr::from_document(doc)
                .map_err(|e| anyhow::anyhow!("{}: {name} axis: {e}", path.display()))?;
            if m.params().n_in != mapping.inputs() || m.params().n_out != 1 {
                anyhow::bail!("{}: {name} axis has the wrong input size", path.display());
            }
            models.push(m);
        }
        let inner = models.pop().expect("two models");
        let outer = models.pop().expect("two models");
        Ok(Learner {
            mapping,
            config: file.config,
            models: [outer, inner],
        })
    }
}

#[cfg(test)]
mod tests;
