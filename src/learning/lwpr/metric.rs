//! Gradient descent on a receptive field's distance metric M (D = MᵀM), with the penalised
//! leave-one-out cost of Vijayakumar et al. and optional meta-learned rates (incremental
//! delta-bar-delta). Follows the reference's order of operations.

use super::params::Params;
use super::rf::{ReceptiveField, Workspace};

/// A field's activation at the input, and its first and second derivatives by q.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Activation {
    pub w: f64,
    pub dwdq: f64,
    pub ddwdqdq: f64,
}

/// Derivatives of the activation w and the penalty J2 with respect to M (upper triangle);
/// `penalty` is the per-input penalty.
fn dist_derivatives(
    params: &Params,
    ws: &mut Workspace,
    act: Activation,
    d: &[f64],
    m: &[f64],
    penalty: f64,
) {
    let (n, diag_only, meta) = (params.n_in, params.diag_only, params.meta);
    let (dwdq, ddwdqdq) = (act.dwdq, act.ddwdqdq);
    // The penalty only occurs with a factor 2.
    let penalty = penalty + penalty;
    let dx = &ws.dx;
    if diag_only {
        for k in 0..n {
            let kk = k + k * n;
            let aux = 2.0 * m[kk];
            if meta {
                let dqdm = dx[k] * dx[k] * aux;
                ws.dwdm[kk] = dqdm * dwdq;
                ws.ddwdmdm[kk] = ddwdqdq * dqdm * dqdm + 2.0 * dwdq * dx[k] * dx[k];
                ws.dj2dm[kk] = penalty * d[kk] * aux;
                ws.ddj2dmdm[kk] = penalty * (2.0 * d[kk] + aux * aux);
            } else {
                ws.dwdm[kk] = dx[k] * dx[k] * aux * dwdq;
                ws.dj2dm[kk] = penalty * d[kk] * aux;
            }
        }
        return;
    }
    for row in 0..n {
        for col in row..n {
            let mut sum_aux = 0.0;
            let mut sum_aux1 = 0.0;
            let mut dqdm = 0.0;
            for i in row..n {
                let m_ri = m[row + i * n];
                dqdm += dx[i] * m_ri;
                sum_aux += d[i + col * n] * m_ri;
                if meta {
                    sum_aux1 += if i == col {
                        2.0 * m_ri * m_ri
                    } else {
                        m_ri * m_ri
                    };
                }
            }
            let at = row + col * n;
            if meta {
                dqdm *= 2.0 * dx[col];
                ws.dwdm[at] = dqdm * dwdq;
                ws.ddwdmdm[at] = ddwdqdq * dqdm * dqdm + 2.0 * dwdq * dx[col] * dx[col];
                ws.dj2dm[at] = 2.0 * penalty * sum_aux;
                ws.ddj2dmdm[at] = 2.0 * penalty * (d[col + col * n] + sum_aux1);
            } else {
                ws.dwdm[at] = 2.0 * dx[col] * dqdm * dwdq;
                ws.dj2dm[at] = 2.0 * penalty * sum_aux;
            }
        }
    }
}

impl ReceptiveField {
    /// One gradient step on M after a regression update with activation `act` at input `xn`;
    /// `e_cv` and `e` are the leave-one-out and residual errors. Returns the transient
    /// multiplier that damps the step while the field's errors are still settling.
    pub(crate) fn update_distance_metric(
        &mut self,
        params: &Params,
        act: Activation,
        (e_cv, e): (f64, f64),
        xn: &[f64],
        ws: &mut Workspace,
    ) -> f64 {
        let n = params.n_in;
        let nr = self.n_reg;
        let w = act.w;
        let penalty = params.penalty / n as f64;
        for i in 0..nr {
            ws.deriv_ok[i] = self.n_data[i] * (1.0 - self.lambda[0]) > 0.1;
        }
        if !ws.deriv_ok[0] {
            return 0.0;
        }
        let e_cv2 = e_cv * e_cv;
        let mut h = 0.0;
        for i in 0..nr {
            if ws.deriv_ok[i] {
                h += self.s[i] * self.s[i] / self.ss_s2[i];
            }
        }
        h *= w;
        let big_w = self.sum_w[0];
        let big_e = self.cross_validation_error(n);
        let mut trans_mul = self.sum_e2 / (big_e + 1e-10);
        trans_mul *= trans_mul;
        trans_mul *= trans_mul;
        if trans_mul > 1.0 {
            trans_mul = 1.0;
        }
        let mut dj1dw = -big_e / big_w + e_cv2;
        for i in 0..nr {
            if ws.deriv_ok[i] {
                ws.ps[i] = self.s[i] / self.ss_s2[i];
                ws.pse[i] = e * ws.ps[i];
                dj1dw -= 2.0 * ws.pse[i] * self.h_proj[i] + 2.0 * ws.ps[i] * ws.ps[i] * self.r[i];
            } else {
                ws.ps[i] = 0.0;
                ws.pse[i] = 0.0;
            }
        }
        dj1dw /= big_w;
        let w_w = w / big_w;
        for i in 0..n {
            ws.dx[i] = xn[i] - self.c[i];
        }
        dist_derivatives(params, ws, act, &self.d, &self.m, penalty);
        let max_m = learned(params).map(|o| self.m[o].abs()).fold(0.0, f64::max);
        // dJ2dM becomes the full gradient dJ/dM.
        for o in learned(params) {
            ws.dj2dm[o] = w_w * ws.dj2dm[o] + dj1dw * ws.dwdm[o];
        }
        if params.meta {
            let step = MetaStep {
                w,
                h,
                big_w,
                big_e,
                dj1dw,
                trans_mul,
            };
            self.meta_learn_rates(params, ws, (e_cv, e), step);
        }
        for o in learned(params) {
            let delta = self.alpha[o] * trans_mul * ws.dj2dm[o];
            // A step larger than a tenth of M is not taken; its rate is halved instead.
            if delta > 0.1 * max_m {
                self.alpha[o] *= 0.5;
            } else {
                self.m[o] -= delta;
            }
        }
        self.update_d_from_m(params);
        for i in 0..nr {
            if ws.deriv_ok[i] {
                self.h_proj[i] = self.lambda[i] * self.h_proj[i]
                    + (w / (1.0 - h)) * self.s[i] * e_cv * trans_mul;
                self.r[i] = self.lambda[i] * self.r[i]
                    + (w * w * e_cv2 / (1.0 - h)) * self.s[i] * self.s[i] * trans_mul;
            }
        }
        trans_mul
    }

    /// The leave-one-out error sum of the projection the step is judged by.
    fn cross_validation_error(&self, n: usize) -> f64 {
        let nr = self.n_reg;
        if nr == 1 {
            self.sum_e_cv2[0]
        } else if self.n_data[nr - 1] > 2.0 * n as f64 {
            self.sum_e_cv2[nr - 1]
        } else {
            self.sum_e_cv2[nr - 2]
        }
    }

    /// Incremental delta-bar-delta (Sutton 1992) on each learned entry's rate, with the
    /// reference's safety clips.
    fn meta_learn_rates(
        &mut self,
        params: &Params,
        ws: &mut Workspace,
        (e_cv, e): (f64, f64),
        step: MetaStep,
    ) {
        let MetaStep {
            w,
            h,
            big_w,
            big_e,
            dj1dw,
            trans_mul,
        } = step;
        let nr = self.n_reg;
        let (e2, e_cv2) = (e * e, e_cv * e_cv);
        let w_w = w / big_w;
        let mut s_pse = 0.0;
        for i in 0..nr {
            s_pse += self.s[i] * ws.pse[i];
        }
        let mut ddj1dwdw = 2.0 * (e2 * h / w - e_cv2 / big_w) + big_e / (big_w * big_w);
        for i in 0..nr {
            ddj1dwdw += 4.0 * (ws.pse[i] / big_w + ws.ps[i] * s_pse) * self.h_proj[i];
        }
        ddj1dwdw /= big_w;
        for o in learned(params) {
            let dwdm = ws.dwdm[o];
            let ddjdmdm = w_w * ws.ddj2dmdm[o] + ws.ddwdmdm[o] * dj1dw + dwdm * dwdm * ddj1dwdw;
            let aux = (params.meta_rate * trans_mul * ws.dj2dm[o] * self.h[o]).clamp(-0.1, 0.1);
            let b = (self.b[o] - aux).clamp(-10.0, 10.0);
            self.b[o] = b;
            let alpha = b.exp();
            self.alpha[o] = alpha;
            let decay = (1.0 - alpha * ddjdmdm * trans_mul).max(0.0);
            self.h[o] = self.h[o] * decay - alpha * trans_mul * ws.dj2dm[o];
        }
    }

    /// D = MᵀM after a step on M.
    fn update_d_from_m(&mut self, params: &Params) {
        let n = params.n_in;
        if params.diag_only {
            for j in 0..n {
                self.d[j + j * n] = self.m[j + j * n] * self.m[j + j * n];
            }
        } else {
            for j in 0..n {
                for i in 0..j {
                    self.d[i + j * n] = self.d[j + i * n];
                }
                for i in j..n {
                    self.d[i + j * n] = super::math::dot(
                        &self.m[i * n..i * n + j + 1],
                        &self.m[j * n..j * n + j + 1],
                    );
                }
            }
        }
    }
}

/// What the rates' meta-learning needs of this step.
#[derive(Debug, Clone, Copy)]
struct MetaStep {
    w: f64,
    h: f64,
    big_w: f64,
    big_e: f64,
    dj1dw: f64,
    trans_mul: f64,
}

/// Entries of M that are learned: the diagonal, or the upper triangle.
fn learned(params: &Params) -> impl Iterator<Item = usize> + use<> {
    let (n, diag_only) = (params.n_in, params.diag_only);
    (0..n).flat_map(move |j| {
        let first = if diag_only { j } else { 0 };
        (first..=j).map(move |i| i + j * n)
    })
}
