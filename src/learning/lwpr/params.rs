//! LWPR's parameters, with the reference library's names and defaults.

use serde::{Deserialize, Serialize};

use super::error::LwprError;
use super::math::cholesky_upper;

/// The receptive field's weighting kernel of the squared distance q = (x−c)ᵀD(x−c).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// w = exp(−q/2)
    Gaussian,
    /// w = (1 − q/4)² for q < 4, else 0
    Bisquare,
}

/// Every parameter of the reference library (`lwpr_init_model` defaults). Matrices are stored
/// column-major, n_in × n_in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub n_in: usize,
    pub n_out: usize,
    /// Initial distance metric of new receptive fields (default 25·I).
    pub init_d: Vec<f64>,
    /// Upper-triangular Cholesky factor of `init_d` (kept in step by the setters).
    pub init_m: Vec<f64>,
    /// Initial learning rates of the distance metric (default 50 everywhere).
    pub init_alpha: Vec<f64>,
    /// Learn only the diagonal of D (default true).
    pub diag_only: bool,
    /// Meta-learning of the learning rates (default false).
    pub meta: bool,
    pub meta_rate: f64,
    /// Penalty on large D (default 1e-6; divided by n_in internally, as the reference does).
    pub penalty: f64,
    /// A new receptive field is made when no activation exceeds this (default 0.1).
    pub w_gen: f64,
    /// Of two fields both activated above this, the wider one is pruned (default 1.0).
    pub w_prune: f64,
    pub init_lambda: f64,
    pub final_lambda: f64,
    pub tau_lambda: f64,
    pub init_s2: f64,
    pub add_threshold: f64,
    pub kernel: Kernel,
    pub update_d: bool,
    /// Inputs are divided by these before use (default 1).
    pub norm_in: Vec<f64>,
    /// Outputs are divided by these before use and predictions multiplied back (default 1).
    pub norm_out: Vec<f64>,
    /// Not in the reference: in a prediction, each field's linear model is evaluated at the
    /// query moved to within this many standard deviations of the field's data per input, so
    /// that a field whose metric is wider than its data does not extrapolate its slopes beyond
    /// them (`None`, the default: the reference's unbounded extrapolation). Training is
    /// unaffected.
    #[serde(default)]
    pub extrapolation_sd: Option<f64>,
    /// Not in the reference: the same bound per input, replacing `extrapolation_sd` for the
    /// inputs it lists (empty, the default: `extrapolation_sd` for every input). An inverse
    /// model can then extrapolate its slope along the input it is asked to reach (a larger
    /// change, a larger command) further than along the state it is evaluated at.
    #[serde(default)]
    pub extrapolation_sd_in: Vec<f64>,
    /// Not in the reference: in a prediction, each activated field's weight is its activation
    /// times its precision (the inverse of its mean squared cross-validated error), so that a
    /// field that fits its data badly (a wide one averaging two regimes, say) does not outvote a
    /// good local one that is nearly as activated (`false`, the default: activation alone, the
    /// reference's). Which fields cover a query is unchanged, and training is unaffected.
    #[serde(default)]
    pub weight_by_fit: bool,
}

impl Params {
    /// The reference's defaults for a model with `n_in` inputs and `n_out` outputs.
    pub fn new(n_in: usize, n_out: usize) -> Params {
        let mut init_d = vec![0.0; n_in * n_in];
        let mut init_m = vec![0.0; n_in * n_in];
        for i in 0..n_in {
            init_d[i + i * n_in] = 25.0;
            init_m[i + i * n_in] = 5.0;
        }
        Params {
            n_in,
            n_out,
            init_d,
            init_m,
            init_alpha: vec![50.0; n_in * n_in],
            diag_only: true,
            meta: false,
            meta_rate: 250.0,
            penalty: 1e-6,
            w_gen: 0.1,
            w_prune: 1.0,
            init_lambda: 0.999,
            final_lambda: 0.99999,
            tau_lambda: 0.9999,
            init_s2: 1e-10,
            add_threshold: 0.5,
            kernel: Kernel::Gaussian,
            update_d: true,
            norm_in: vec![1.0; n_in],
            norm_out: vec![1.0; n_out],
            extrapolation_sd: None,
            extrapolation_sd_in: Vec::new(),
            weight_by_fit: false,
        }
    }

    /// init_D = d·I (`lwpr_set_init_D_spherical`).
    pub fn set_init_d_spherical(&mut self, d: f64) -> Result<(), LwprError> {
        self.set_init_d_diagonal(&vec![d; self.n_in])
    }

    /// init_D = diag(d) (`lwpr_set_init_D_diagonal`).
    pub fn set_init_d_diagonal(&mut self, d: &[f64]) -> Result<(), LwprError> {
        let n = self.n_in;
        check_len("init_D", d.len(), n)?;
        if let Some(bad) = d.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(invalid(
                "init_D",
                format!("diagonal entries must be positive, got {bad}"),
            ));
        }
        let mut full = vec![0.0; n * n];
        for (i, v) in d.iter().enumerate() {
            full[i + i * n] = *v;
        }
        self.set_init_d(&full)
    }

    /// A full symmetric positive definite init_D, column-major (`lwpr_set_init_D`).
    pub fn set_init_d(&mut self, d: &[f64]) -> Result<(), LwprError> {
        let n = self.n_in;
        check_len("init_D", d.len(), n * n)?;
        let m = cholesky_upper(d, n)
            .ok_or_else(|| invalid("init_D", "must be symmetric positive definite".into()))?;
        self.init_d = d.to_vec();
        self.init_m = m;
        Ok(())
    }

    /// All initial learning rates set to `alpha` (`lwpr_set_init_alpha`).
    pub fn set_init_alpha(&mut self, alpha: f64) -> Result<(), LwprError> {
        if !(alpha.is_finite() && alpha > 0.0) {
            return Err(invalid(
                "init_alpha",
                format!("must be positive, got {alpha}"),
            ));
        }
        self.init_alpha = vec![alpha; self.n_in * self.n_in];
        Ok(())
    }

    /// Sets a parameter by its reference name from text, as `--set KEY=VALUE` gives it.
    /// Vectors are comma-separated; `init_D` takes one value (spherical), n (diagonal) or n²
    /// (full, column-major); `init_alpha` one or n².
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), LwprError> {
        let nums = || parse_list(key, value);
        let one = || -> Result<f64, LwprError> {
            let v = nums()?;
            if v.len() == 1 {
                Ok(v[0])
            } else {
                Err(invalid(key, format!("takes one number, got {value:?}")))
            }
        };
        let flag = || match value.trim() {
            "1" | "true" | "yes" | "on" => Ok(true),
            "0" | "false" | "no" | "off" => Ok(false),
            other => Err(invalid(
                key,
                format!("takes true/false or 1/0, got {other:?}"),
            )),
        };
        match key {
            "init_D" | "init_alpha" | "norm_in" | "norm_out" | "extrapolation_sd_in" => {
                self.set_list(key, nums()?)?
            }
            "diag_only" => self.diag_only = flag()?,
            "meta" => self.meta = flag()?,
            "update_D" => self.update_d = flag()?,
            "kernel" => {
                self.kernel = match value.trim().to_ascii_lowercase().as_str() {
                    "gaussian" | "0" => Kernel::Gaussian,
                    "bisquare" | "1" => Kernel::Bisquare,
                    other => {
                        return Err(invalid(
                            key,
                            format!("is gaussian or bisquare, got {other:?}"),
                        ));
                    }
                }
            }
            "extrapolation_sd" => {
                self.extrapolation_sd = match value.trim() {
                    "none" | "off" => None,
                    _ => Some(positive(key, one()?)?),
                }
            }
            "weight_by_fit" => self.weight_by_fit = flag()?,
            "meta_rate" => self.meta_rate = positive(key, one()?)?,
            "penalty" => self.penalty = non_negative(key, one()?)?,
            "w_gen" => self.w_gen = unit(key, one()?)?,
            "w_prune" => self.w_prune = positive(key, one()?)?,
            "init_lambda" => self.init_lambda = unit(key, one()?)?,
            "final_lambda" => self.final_lambda = unit(key, one()?)?,
            "tau_lambda" => self.tau_lambda = unit(key, one()?)?,
            "init_S2" => self.init_s2 = positive(key, one()?)?,
            "add_threshold" => self.add_threshold = positive(key, one()?)?,
            _ => {
                return Err(invalid(
                    key,
                    format!("unknown; known are {}", Self::NAMES.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// Sets a vector parameter of [`Params::set`] from its numbers.
    fn set_list(&mut self, key: &str, mut v: Vec<f64>) -> Result<(), LwprError> {
        let n = self.n_in;
        match key {
            "init_D" => match v.len() {
                1 => self.set_init_d_spherical(v[0])?,
                l if l == n => self.set_init_d_diagonal(&v)?,
                l if l == n * n => self.set_init_d(&v)?,
                l => {
                    return Err(invalid(
                        key,
                        format!("takes 1, {n} or {} numbers, got {l}", n * n),
                    ));
                }
            },
            "init_alpha" => match v.len() {
                1 => self.set_init_alpha(v[0])?,
                l if l == n * n && v.iter().all(|a| a.is_finite() && *a > 0.0) => {
                    self.init_alpha = v
                }
                _ => {
                    return Err(invalid(
                        key,
                        format!("takes 1 or {} positive numbers", n * n),
                    ));
                }
            },
            "norm_in" | "norm_out" => {
                let len = if key == "norm_in" { n } else { self.n_out };
                if v.len() == 1 {
                    v = vec![v[0]; len];
                }
                check_len(
                    if key == "norm_in" {
                        "norm_in"
                    } else {
                        "norm_out"
                    },
                    v.len(),
                    len,
                )?;
                if v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(invalid(key, "entries must be positive".into()));
                }
                if key == "norm_in" {
                    self.norm_in = v
                } else {
                    self.norm_out = v
                }
            }
            "extrapolation_sd_in" => {
                check_len("extrapolation_sd_in", v.len(), n)?;
                if v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(invalid(key, "entries must be positive".into()));
                }
                self.extrapolation_sd_in = v;
            }
            _ => return Err(invalid(key, "is not a list parameter".into())),
        }
        Ok(())
    }

    /// The names [`Params::set`] takes.
    pub const NAMES: [&'static str; 20] = [
        "init_D",
        "init_alpha",
        "w_gen",
        "w_prune",
        "diag_only",
        "meta",
        "meta_rate",
        "penalty",
        "init_lambda",
        "final_lambda",
        "tau_lambda",
        "init_S2",
        "add_threshold",
        "update_D",
        "norm_in",
        "norm_out",
        "kernel",
        "extrapolation_sd",
        "extrapolation_sd_in",
        "weight_by_fit",
    ];
}

fn invalid(name: &str, reason: String) -> LwprError {
    LwprError::InvalidParameter {
        name: name.to_string(),
        reason,
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), LwprError> {
    if got == expected {
        Ok(())
    } else {
        Err(LwprError::WrongLength {
            what,
            expected,
            got,
        })
    }
}

fn parse_list(key: &str, value: &str) -> Result<Vec<f64>, LwprError> {
    value
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| invalid(key, format!("{:?} is not a finite number", s.trim())))
        })
        .collect()
}

fn positive(key: &str, v: f64) -> Result<f64, LwprError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be positive, got {v}")))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, LwprError> {
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must not be negative, got {v}")))
    }
}

fn unit(key: &str, v: f64) -> Result<f64, LwprError> {
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(invalid(key, format!("must lie in [0, 1], got {v}")))
    }
}
