//! The LWPR model: one sub-model of receptive fields per output, updated one sample at a time.

use serde::{Deserialize, Serialize};

use super::error::LwprError;
use super::math::quadratic_form;
use super::metric::Activation;
use super::params::{Kernel, Params};
use super::reach::{Reach, Screen};
use super::rf::{ReceptiveField, Workspace};

/// The receptive fields of one output.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SubModel {
    pub rfs: Vec<ReceptiveField>,
    /// How many fields have been pruned so far.
    pub n_pruned: usize,
}

/// Locally Weighted Projection Regression (Vijayakumar, D'Souza & Schaal 2005), a port of the
/// reference C library (Klanke & Vijayakumar, v1.2) that reproduces its numbers, plus an exact
/// pruning of far fields that makes large models fast.
#[derive(Debug, Clone)]
pub struct Lwpr {
    pub(crate) params: Params,
    pub(crate) n_data: u64,
    pub(crate) mean_x: Vec<f64>,
    pub(crate) var_x: Vec<f64>,
    pub(crate) subs: Vec<SubModel>,
    pub(crate) reach: Vec<Reach>,
    pub(crate) use_reach: bool,
    ws: Workspace,
    xn: Vec<f64>,
}

impl Lwpr {
    /// A model with `n_in` inputs and `n_out` outputs and the reference's default parameters.
    pub fn new(n_in: usize, n_out: usize) -> Result<Lwpr, LwprError> {
        Self::with_params(Params::new(n_in, n_out))
    }

    /// A model with the given parameters.
    pub fn with_params(params: Params) -> Result<Lwpr, LwprError> {
        if params.n_in == 0 || params.n_out == 0 {
            return Err(LwprError::InvalidParameter {
                name: "n_in/n_out".into(),
                reason: "a model needs at least one input and one output".into(),
            });
        }
        let (n, m) = (params.n_in, params.n_out);
        Ok(Lwpr {
            n_data: 0,
            mean_x: vec![0.0; n],
            var_x: vec![0.0; n],
            subs: vec![SubModel::default(); m],
            reach: vec![Reach::new(n); m],
            use_reach: true,
            ws: Workspace::new(n),
            xn: vec![0.0; n],
            params,
        })
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Parameters may change at any time; new values apply from the next update on, as in the
    /// reference (init_D and friends only to fields created afterwards).
    pub fn params_mut(&mut self) -> &mut Params {
        &mut self.params
    }

    pub fn n_in(&self) -> usize {
        self.params.n_in
    }

    pub fn n_out(&self) -> usize {
        self.params.n_out
    }

    /// Training samples seen.
    pub fn n_data(&self) -> u64 {
        self.n_data
    }

    /// Receptive fields of each output.
    pub fn num_rfs(&self) -> Vec<usize> {
        self.subs.iter().map(|s| s.rfs.len()).collect()
    }

    /// The fields of output `dim`, to inspect.
    pub fn receptive_fields(&self, dim: usize) -> &[ReceptiveField] {
        &self.subs[dim].rfs
    }

    pub fn sub_models(&self) -> &[SubModel] {
        &self.subs
    }

    /// Whether far fields are skipped by their bounding boxes (default on). Off evaluates every
    /// field like the reference; results are identical either way.
    pub fn set_pruning_far_fields(&mut self, on: bool) {
        self.use_reach = on;
    }

    pub(super) fn check(
        &self,
        what: &'static str,
        v: &[f64],
        expected: usize,
    ) -> Result<(), LwprError> {
        if v.len() != expected {
            return Err(LwprError::WrongLength {
                what,
                expected,
                got: v.len(),
            });
        }
        if let Some((index, &value)) = v.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(LwprError::NonFinite { what, index, value });
        }
        Ok(())
    }

    /// Trains on one sample and returns the prediction the reference's `lwpr_update` returns:
    /// made after the active fields have taken in the sample, from the trustworthy ones.
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<Vec<f64>, LwprError> {
        self.check("x", x, self.params.n_in)?;
        self.check("y", y, self.params.n_out)?;
        self.update_model_stats(x);
        for i in 0..self.params.n_in {
            self.xn[i] = x[i] / self.params.norm_in[i];
        }
        let mut out = Vec::with_capacity(self.params.n_out);
        for dim in 0..self.params.n_out {
            let yn = y[dim] / self.params.norm_out[dim];
            out.push(self.update_one(dim, yn) * self.params.norm_out[dim]);
        }
        Ok(out)
    }

    fn update_model_stats(&mut self, x: &[f64]) {
        let n = self.n_data as f64;
        self.n_data += 1;
        let inv = 1.0 / self.n_data as f64;
        for i in 0..x.len() {
            self.mean_x[i] = (self.mean_x[i] * n + x[i]) * inv;
            let d = x[i] - self.mean_x[i];
            self.var_x[i] = (self.var_x[i] * n + d * d) * inv;
        }
    }

    fn update_one(&mut self, dim: usize, yn: f64) -> f64 {
        let Lwpr {
            params,
            subs,
            reach,
            ws,
            xn,
            use_reach,
            ..
        } = self;
        let n = params.n_in;
        let sub = &mut subs[dim];
        let reach = &mut reach[dim];
        // Fields below min(0.001, w_gen/10, w_prune) can change nothing in an update.
        let screen = if *use_reach {
            Screen::new(
                params.kernel,
                0.001f64.min(0.1 * params.w_gen).min(params.w_prune),
            )
        } else {
            None
        };
        let (mut w_max, mut w_sec) = (0.0, 0.0);
        let (mut ind_max, mut ind_sec): (Option<usize>, Option<usize>) = (None, None);
        let (mut yp, mut sum_w) = (0.0, 0.0);
        // The fields to evaluate, in field order, with their squared distance q.
        let mut candidates = std::mem::take(&mut ws.candidates);
        candidates.clear();
        match screen {
            Some(screen) => reach.candidates(xn, &screen, false, &mut ws.dx, |k, q| {
                candidates.push((k, q))
            }),
            None => {
                for (k, rf) in sub.rfs.iter().enumerate() {
                    for i in 0..n {
                        ws.dx[i] = xn[i] - rf.c[i];
                    }
                    candidates.push((k, quadratic_form(&rf.d, &ws.dx)));
                }
            }
        }
        for &(k, q) in &candidates {
            let rf = &mut sub.rfs[k];
            let (w, dwdq, ddwdqdq) = kernel(params.kernel, q);
            if w > w_sec {
                if w > w_max {
                    ind_sec = ind_max;
                    w_sec = w_max;
                    ind_max = Some(k);
                    w_max = w;
                } else {
                    ind_sec = Some(k);
                    w_sec = w;
                }
            }
            if w > 0.001 {
                rf.w = w;
                let mut xmz = std::mem::take(&mut ws.xmz);
                let ymz = rf.update_means(xn, yn, w, &mut xmz);
                let (yp_n, e_cv, e) = rf.update_regression(params, &xmz, ymz, w, ws);
                ws.xmz = xmz;
                if rf.trustworthy {
                    yp += w * yp_n;
                    sum_w += w;
                }
                if params.update_d {
                    let act = Activation { w, dwdq, ddwdqdq };
                    rf.update_distance_metric(params, act, (e_cv, e), xn, ws);
                }
                reach.set(k, rf);
                rf.check_add_projection(params);
                for i in 0..rf.n_reg {
                    rf.n_data[i] = rf.n_data[i] * rf.lambda[i] + 1.0;
                    rf.lambda[i] = params.tau_lambda * rf.lambda[i]
                        + params.final_lambda * (1.0 - params.tau_lambda);
                }
            }
        }
        ws.candidates = candidates;
        let prediction = if sum_w > 0.0 { yp / sum_w } else { 0.0 };
        grow_or_prune(
            params,
            sub,
            reach,
            xn,
            yn,
            [(w_max, ind_max), (w_sec, ind_sec)],
        );
        prediction
    }

    /// Rebuilds the far-field boxes (after loading).
    pub(crate) fn rebuild_reach(&mut self) {
        for (sub, reach) in self.subs.iter().zip(self.reach.iter_mut()) {
            reach.clear();
            for rf in &sub.rfs {
                reach.push(rf);
            }
        }
    }

    pub(crate) fn from_parts(
        params: Params,
        n_data: u64,
        mean_x: Vec<f64>,
        var_x: Vec<f64>,
        subs: Vec<SubModel>,
    ) -> Result<Lwpr, LwprError> {
        let mut model = Lwpr::with_params(params)?;
        model.n_data = n_data;
        model.mean_x = mean_x;
        model.var_x = var_x;
        model.subs = subs;
        model.rebuild_reach();
        Ok(model)
    }
}

/// Activation and its first two derivatives with respect to q.
#[inline]
pub(super) fn kernel(kind: Kernel, q: f64) -> (f64, f64, f64) {
    match kind {
        Kernel::Gaussian => {
            let w = (-0.5 * q).exp();
            (w, -0.5 * w, 0.25 * w)
        }
        Kernel::Bisquare => {
            let a = 1.0 - 0.25 * q;
            if a < 0.0 {
                (0.0, 0.0, 0.0)
            } else {
                (a * a, -0.5 * a, 0.125)
            }
        }
    }
}

/// After an update: a new field at `xn` where no field was activated above `w_gen` (copying the
/// nearest one's metric where it is trustworthy), or, where two fields are both activated
/// above `w_prune`, the wider one pruned. `best` holds the largest and the second activation.
fn grow_or_prune(
    params: &Params,
    sub: &mut SubModel,
    reach: &mut Reach,
    xn: &[f64],
    yn: f64,
    best: [(f64, Option<usize>); 2],
) {
    let n = params.n_in;
    let [(w_max, ind_max), (w_sec, ind_sec)] = best;
    if w_max <= params.w_gen {
        let template = ind_max
            .filter(|&k| w_max > 0.1 * params.w_gen && sub.rfs[k].trustworthy)
            .map(|k| &sub.rfs[k]);
        let rf = ReceptiveField::new(params, template, xn, yn);
        reach.push(&rf);
        sub.rfs.push(rf);
    } else if w_sec > params.w_prune
        && let (Some(a), Some(b)) = (ind_max, ind_sec)
    {
        let trace = |rf: &ReceptiveField| (0..n).map(|i| rf.d[i + i * n]).sum::<f64>();
        let prune = if trace(&sub.rfs[a]) < trace(&sub.rfs[b]) {
            a
        } else {
            b
        };
        sub.rfs.swap_remove(prune);
        reach.swap_remove(prune);
        sub.n_pruned += 1;
    }
}
