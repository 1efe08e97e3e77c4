//! One receptive field: a local linear model fitted by incremental PLS, and its statistics.
//! Matrices are column-major; per-projection matrices hold one column of n_in values per
//! projection.

use serde::{Deserialize, Serialize};

use super::math::dot;
use super::params::Params;

/// A receptive field of one output's sub-model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReceptiveField {
    /// Number of PLS projections.
    pub n_reg: usize,
    /// Centre, in normalised input space.
    pub c: Vec<f64>,
    /// Distance metric D = MᵀM (n_in × n_in).
    pub d: Vec<f64>,
    /// Upper-triangular factor of D.
    pub m: Vec<f64>,
    /// Learning rates of M, their logs (meta-learning) and the meta-learning memory.
    pub alpha: Vec<f64>,
    pub b: Vec<f64>,
    pub h: Vec<f64>,
    /// Activation-weighted input mean and variance.
    pub mean_x: Vec<f64>,
    pub var_x: Vec<f64>,
    /// Offset of the local model (weighted output mean).
    pub beta0: f64,
    /// Regression coefficient of each projection.
    pub beta: Vec<f64>,
    pub ss_s2: Vec<f64>,
    pub ss_yres: Vec<f64>,
    /// H and r of the distance metric gradient, per projection.
    pub h_proj: Vec<f64>,
    pub r: Vec<f64>,
    pub sum_w: Vec<f64>,
    pub sum_e_cv2: Vec<f64>,
    pub n_data: Vec<f64>,
    pub lambda: Vec<f64>,
    /// Latest projections of the input.
    pub s: Vec<f64>,
    pub sxres_yres: Vec<f64>,
    pub ssxres: Vec<f64>,
    /// Projection directions and input loadings (n_in per projection).
    pub u: Vec<f64>,
    pub p: Vec<f64>,
    pub sum_e2: f64,
    pub ssp: f64,
    /// Activation at the last update that changed this field.
    pub w: f64,
    /// Enough data (n_data > 2·n_in) for its prediction to be used.
    pub trustworthy: bool,
}

/// Scratch memory for one update, allocated once per model.
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    pub xmz: Vec<f64>,
    pub xres: Vec<f64>,
    pub yres: Vec<f64>,
    pub ytarget: Vec<f64>,
    pub e_cv: Vec<f64>,
    pub xu: Vec<f64>,
    pub dx: Vec<f64>,
    pub deriv_ok: Vec<bool>,
    pub ps: Vec<f64>,
    pub pse: Vec<f64>,
    pub dwdm: Vec<f64>,
    pub dj2dm: Vec<f64>,
    pub ddwdmdm: Vec<f64>,
    pub ddj2dmdm: Vec<f64>,
    /// Fields to evaluate in this update: (index, squared distance).
    pub candidates: Vec<(usize, f64)>,
}

impl Workspace {
    pub fn new(n: usize) -> Workspace {
        Workspace {
            xmz: vec![0.0; n],
            xres: vec![0.0; n * n],
            yres: vec![0.0; n],
            ytarget: vec![0.0; n],
            e_cv: vec![0.0; n],
            xu: vec![0.0; n],
            dx: vec![0.0; n],
            deriv_ok: vec![false; n],
            ps: vec![0.0; n],
            pse: vec![0.0; n],
            dwdm: vec![0.0; n * n],
            dj2dm: vec![0.0; n * n],
            ddwdmdm: vec![0.0; n * n],
            ddj2dmdm: vec![0.0; n * n],
            candidates: Vec::new(),
        }
    }
}

impl ReceptiveField {
    /// A new field centred at `xc`, either fresh (from the model's initial metric) or copying
    /// the metric, learning rates, offset and number of projections of `template`.
    pub(crate) fn new(
        params: &Params,
        template: Option<&ReceptiveField>,
        xc: &[f64],
        y: f64,
    ) -> ReceptiveField {
        let n = params.n_in;
        let (n_reg, d, m, alpha, beta0) = match template {
            None => (
                if n > 1 { 2 } else { 1 },
                params.init_d.clone(),
                params.init_m.clone(),
                params.init_alpha.clone(),
                y,
            ),
            Some(t) => (t.n_reg, t.d.clone(), t.m.clone(), t.alpha.clone(), t.beta0),
        };
        let mut b = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..=j {
                b[i + j * n] = (alpha[i + j * n] + 1e-10).ln();
            }
        }
        let mut rf = ReceptiveField {
            n_reg,
            c: xc.to_vec(),
            d,
            m,
            alpha,
            b,
            h: vec![0.0; n * n],
            mean_x: vec![0.0; n],
            var_x: vec![0.0; n],
            beta0,
            beta: vec![0.0; n_reg],
            ss_s2: vec![params.init_s2; n_reg],
            ss_yres: vec![0.0; n_reg],
            h_proj: vec![0.0; n_reg],
            r: vec![0.0; n_reg],
            sum_w: vec![1e-10; n_reg],
            sum_e_cv2: vec![0.0; n_reg],
            n_data: vec![1e-10; n_reg],
            lambda: vec![params.init_lambda; n_reg],
            s: vec![0.0; n_reg],
            sxres_yres: vec![0.0; n * n_reg],
            ssxres: vec![0.0; n * n_reg],
            u: vec![0.0; n * n_reg],
            p: vec![0.0; n * n_reg],
            sum_e2: 0.0,
            ssp: 0.0,
            w: 0.0,
            trustworthy: false,
        };
        for i in 0..n_reg {
            rf.u[i + i * n] = 1.0;
            rf.p[i + i * n] = 1.0;
        }
        rf
    }

    /// Updates the weighted means; writes x − mean into `xmz` and returns y − beta0.
    pub(crate) fn update_means(&mut self, x: &[f64], y: f64, w: f64, xmz: &mut [f64]) -> f64 {
        let swl = self.sum_w[0] * self.lambda[0];
        let inv_fac = 1.0 / (swl + w);
        for i in 0..x.len() {
            let mx = (swl * self.mean_x[i] + w * x[i]) * inv_fac;
            self.mean_x[i] = mx;
            let d = x[i] - mx;
            xmz[i] = d;
            self.var_x[i] = (swl * self.var_x[i] + w * d * d) * inv_fac;
        }
        self.beta0 = (swl * self.beta0 + w * y) * inv_fac;
        y - self.beta0
    }

    /// One step of incremental PLS on the centred sample (`x`, `y`) with weight `w`.
    /// Returns (prediction, leave-one-out error of the used projections, residual error).
    pub(crate) fn update_regression(
        &mut self,
        params: &Params,
        x: &[f64],
        y: f64,
        w: f64,
        ws: &mut Workspace,
    ) -> (f64, f64, f64) {
        let n = params.n_in;
        let nr = self.n_reg;
        // Residual inputs of each projection, and its projection s.
        ws.xres[..n].copy_from_slice(x);
        for j in 0..nr - 1 {
            let sj = dot(&self.u[j * n..j * n + n], &ws.xres[j * n..j * n + n]);
            self.s[j] = sj;
            for i in 0..n {
                ws.xres[i + (j + 1) * n] = ws.xres[i + j * n] - self.p[i + j * n] * sj;
            }
        }
        let last = nr - 1;
        self.s[last] = dot(
            &self.u[last * n..last * n + n],
            &ws.xres[last * n..last * n + n],
        );

        ws.yres[0] = self.beta[0] * self.s[0];
        for i in 1..nr {
            ws.yres[i] = self.beta[i] * self.s[i] + ws.yres[i - 1];
        }
        for i in 0..nr {
            self.sum_w[i] = self.sum_w[i] * self.lambda[i] + w;
            ws.e_cv[i] = y - ws.yres[i];
        }
        ws.ytarget[0] = y;
        for i in 0..nr - 1 {
            ws.ytarget[i + 1] = ws.e_cv[i];
        }

        let mut ws2_ss_s2 = 0.0;
        for j in 0..nr {
            let col = j * n..j * n + n;
            let lambda_slow = 0.9 + 0.1 * self.lambda[j];
            let wytar = w * ws.ytarget[j];
            let wsj = w * self.s[j];
            let mut unorm = 0.0;
            for i in 0..n {
                let help = self.sxres_yres[i + j * n] * lambda_slow + wytar * ws.xres[i + j * n];
                self.sxres_yres[i + j * n] = help;
                unorm += help * help;
            }
            // Numerical safety: keep the old direction while the statistics are still empty.
            if unorm > 1e-24 {
                let inv = 1.0 / unorm.sqrt();
                for i in col.clone() {
                    self.u[i] = inv * self.sxres_yres[i];
                }
            }
            let lj = self.lambda[j];
            self.ss_s2[j] = lj * self.ss_s2[j] + self.s[j] * wsj;
            self.ss_yres[j] = lj * self.ss_yres[j] + ws.ytarget[j] * wsj;
            for i in 0..n {
                self.ssxres[i + j * n] = lj * self.ssxres[i + j * n] + wsj * ws.xres[i + j * n];
            }
            let inv_ss_s2 = 1.0 / self.ss_s2[j];
            self.beta[j] = self.ss_yres[j] * inv_ss_s2;
            for i in col {
                self.p[i] = inv_ss_s2 * self.ssxres[i];
            }
            ws2_ss_s2 += wsj * wsj * inv_ss_s2;
        }
        self.ssp = self.lambda[nr - 1] * self.ssp + ws2_ss_s2;

        project(n, nr, &mut self.s, x, &self.u, &self.p, &mut ws.xu);

        // The last projection is left out until it has seen enough data.
        let mut ypred = 0.0;
        let e_cv_r = if self.n_data[nr - 1] > 2.0 * n as f64 {
            for j in 0..nr {
                ypred += self.beta[j] * self.s[j];
            }
            ws.e_cv[nr - 1]
        } else {
            for j in 0..nr - 1 {
                ypred += self.beta[j] * self.s[j];
            }
            ws.e_cv[nr.saturating_sub(2)]
        };
        let e = y - ypred;
        if self.n_data[0] * (1.0 - self.lambda[0]) > 0.1 {
            self.sum_e2 = self.sum_e2 * self.lambda[nr - 1] + w * e * e;
            for i in 0..nr {
                self.sum_e_cv2[i] =
                    self.sum_e_cv2[i] * self.lambda[i] + w * ws.e_cv[i] * ws.e_cv[i];
            }
        }
        if self.n_data[0] > 2.0 * n as f64 {
            self.trustworthy = true;
        }
        (ypred + self.beta0, e_cv_r, e)
    }

    /// Adds a PLS projection when it pays: its cross-validated error clearly below the previous
    /// one's and it has seen (nearly) all of the field's data.
    pub(crate) fn check_add_projection(&mut self, params: &Params) -> bool {
        let n = params.n_in;
        let nr = self.n_reg;
        if nr >= n {
            return false;
        }
        let mse_r = self.sum_e_cv2[nr - 1] / self.sum_w[nr - 1] + 1e-10;
        let mse_r1 = self.sum_e_cv2[nr - 2] / self.sum_w[nr - 2] + 1e-10;
        if !(mse_r < params.add_threshold * mse_r1
            && self.n_data[nr - 1] > 0.99 * self.n_data[0]
            && self.n_data[nr - 1] * (1.0 - self.lambda[nr - 1]) > 0.5)
        {
            return false;
        }
        for v in [
            &mut self.beta,
            &mut self.ss_yres,
            &mut self.h_proj,
            &mut self.r,
            &mut self.sum_e_cv2,
            &mut self.n_data,
            &mut self.s,
        ] {
            v.push(0.0);
        }
        self.ss_s2.push(params.init_s2);
        self.sum_w.push(1e-10);
        self.lambda.push(params.init_lambda);
        for v in [
            &mut self.sxres_yres,
            &mut self.ssxres,
            &mut self.u,
            &mut self.p,
        ] {
            v.extend(std::iter::repeat_n(0.0, n));
        }
        self.u[nr + nr * n] = 1.0;
        self.p[nr + nr * n] = 1.0;
        self.n_reg = nr + 1;
        self.ssp = 0.0;
        true
    }

    /// The number of projections a prediction uses (the last one only once trustworthy).
    pub fn used_projections(&self, n_in: usize) -> usize {
        if self.n_data[self.n_reg - 1] <= 2.0 * n_in as f64 {
            self.n_reg - 1
        } else {
            self.n_reg
        }
    }

    /// The field's own prediction at (normalised) `x`, using `nr` projections; `xc` and `xu`
    /// are scratch of length n_in, `s` of length ≥ nr.
    pub fn local_prediction(
        &self,
        x: &[f64],
        nr: usize,
        xc: &mut [f64],
        xu: &mut [f64],
        s: &mut [f64],
    ) -> f64 {
        let n = x.len();
        for i in 0..n {
            xc[i] = x[i] - self.mean_x[i];
        }
        project(n, nr, s, xc, &self.u, &self.p, xu);
        let mut y = self.beta0;
        for i in 0..nr {
            y += s[i] * self.beta[i];
        }
        y
    }
}

/// Projections s of `x` onto `nr` PLS directions, deflating by the loadings in between.
pub(crate) fn project(
    n: usize,
    nr: usize,
    s: &mut [f64],
    x: &[f64],
    u: &[f64],
    p: &[f64],
    xu: &mut [f64],
) {
    if nr == 0 {
        return;
    }
    xu[..n].copy_from_slice(&x[..n]);
    for j in 0..nr - 1 {
        let sj = dot(&u[j * n..j * n + n], &xu[..n]);
        s[j] = sj;
        for i in 0..n {
            xu[i] += -sj * p[i + j * n];
        }
    }
    s[nr - 1] = dot(&u[(nr - 1) * n..nr * n], &xu[..n]);
}
