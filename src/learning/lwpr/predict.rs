//! Predictions of the LWPR model: averaging the activated trustworthy fields of each output,
//! with confidence bounds, skipping far fields by their exact bounding boxes.

use super::error::LwprError;
use super::math::quadratic_form;
use super::model::{Lwpr, kernel};
use super::reach::Screen;
use super::rf::ReceptiveField;

/// A prediction with its confidence bound, per output.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub y: Vec<f64>,
    /// One-sigma confidence bound per output (1e20 where no field contributes).
    pub conf: Vec<f64>,
}

impl Lwpr {
    /// Predicts at `x`, averaging the trustworthy fields activated above `cutoff`
    /// (the reference uses 0.001). Returns 0 for an output no field covers.
    pub fn predict(&self, x: &[f64], cutoff: f64) -> Result<Vec<f64>, LwprError> {
        Ok(self
            .predict_covered(x, cutoff)?
            .into_iter()
            .map(|y| y.unwrap_or(0.0))
            .collect())
    }

    /// Like [`Lwpr::predict`], but `None` for an output no trustworthy field activated above
    /// `cutoff` covers, so that a caller can tell "no knowledge" from a prediction of 0.
    pub fn predict_covered(&self, x: &[f64], cutoff: f64) -> Result<Vec<Option<f64>>, LwprError> {
        self.check("x", x, self.params.n_in)?;
        Ok(self.with_normalised(x, |xn| {
            (0..self.params.n_out)
                .map(|dim| {
                    self.predict_one(dim, xn, cutoff, false)
                        .map(|(y, _)| y * self.params.norm_out[dim])
                })
                .collect()
        }))
    }

    /// Like [`Lwpr::predict`], with confidence bounds.
    pub fn predict_conf(&self, x: &[f64], cutoff: f64) -> Result<Prediction, LwprError> {
        self.check("x", x, self.params.n_in)?;
        Ok(self.with_normalised(x, |xn| {
            let (mut y, mut conf) = (Vec::new(), Vec::new());
            for dim in 0..self.params.n_out {
                let (yd, cd) = self
                    .predict_one(dim, xn, cutoff, true)
                    .unwrap_or((0.0, 1e20));
                y.push(yd * self.params.norm_out[dim]);
                conf.push(cd * self.params.norm_out[dim]);
            }
            Prediction { y, conf }
        }))
    }

    /// The largest activation of any field of each output at `x` (a full scan).
    pub fn max_activation(&self, x: &[f64]) -> Result<Vec<f64>, LwprError> {
        self.check("x", x, self.params.n_in)?;
        Ok(self.with_normalised(x, |xn| {
            self.subs
                .iter()
                .map(|sub| {
                    sub.rfs
                        .iter()
                        .map(|rf| self.activation(rf, xn))
                        .fold(0.0, f64::max)
                })
                .collect()
        }))
    }

    fn with_normalised<T>(&self, x: &[f64], f: impl FnOnce(&[f64]) -> T) -> T {
        let n = self.params.n_in;
        let norm = |buf: &mut [f64]| {
            for i in 0..n {
                buf[i] = x[i] / self.params.norm_in[i];
            }
        };
        if n <= STACK {
            let mut buf = [0.0; STACK];
            norm(&mut buf);
            f(&buf[..n])
        } else {
            let mut buf = vec![0.0; n];
            norm(&mut buf);
            f(&buf)
        }
    }

    fn activation(&self, rf: &ReceptiveField, xn: &[f64]) -> f64 {
        let n = xn.len();
        let mut dx = [0.0; STACK];
        let mut heap = Vec::new();
        let dx = scratch_of(n, &mut dx, &mut heap);
        for i in 0..n {
            dx[i] = xn[i] - rf.c[i];
        }
        kernel(self.params.kernel, quadratic_form(&rf.d, dx)).0
    }

    /// Prediction and confidence bound of output `dim` at normalised `xn`; `None` where no
    /// trustworthy field is activated above `cutoff`.
    fn predict_one(
        &self,
        dim: usize,
        xn: &[f64],
        cutoff: f64,
        with_conf: bool,
    ) -> Option<(f64, f64)> {
        let n = self.params.n_in;
        let sub = &self.subs[dim];
        let reach = &self.reach[dim];
        let screen = if self.use_reach {
            Screen::new(self.params.kernel, cutoff)
        } else {
            None
        };
        let mut scratch = Scratch::new(n);
        let (xc, xu, s) = scratch.split();
        // Sums over the activated fields, each weighed by activation × precision (precision 1
        // unless `weight_by_fit`), and the activations alone: the confidence bound is the
        // reference's with the weights rescaled to the activations' total.
        let (mut yp, mut sum_wp, mut sum_wyy, mut sum_conf, mut sum_w) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut visit =
            |rf: &ReceptiveField, q: f64, xc: &mut [f64], xu: &mut [f64], s: &mut [f64]| {
                let w = kernel(self.params.kernel, q).0;
                if w > cutoff && rf.trustworthy {
                    let nr = rf.used_projections(n);
                    let per_input = &self.params.extrapolation_sd_in;
                    let yp_n = if self.params.extrapolation_sd.is_none() && per_input.is_empty() {
                        rf.local_prediction(xn, nr, xc, xu, s)
                    } else {
                        let mut bounded = [0.0; STACK];
                        let mut heap = Vec::new();
                        let xq = scratch_of(n, &mut bounded, &mut heap);
                        for i in 0..n {
                            xq[i] = match per_input.get(i).copied().or(self.params.extrapolation_sd)
                            {
                                Some(k) => {
                                    let reach = k * rf.var_x[i].max(0.0).sqrt();
                                    xn[i].clamp(rf.mean_x[i] - reach, rf.mean_x[i] + reach)
                                }
                                None => xn[i],
                            };
                        }
                        rf.local_prediction(xq, nr, xc, xu, s)
                    };
                    let last = nr.max(1) - 1;
                    let mse = rf.sum_e_cv2[last] / (rf.sum_w[last] - rf.ssp);
                    let wp = if self.params.weight_by_fit {
                        w * precision(mse)
                    } else {
                        w
                    };
                    if with_conf {
                        let mut sigma2 = 0.0;
                        for i in 0..nr {
                            sigma2 += s[i] * s[i] / rf.ss_s2[i];
                        }
                        sigma2 = mse * (1.0 + w * sigma2);
                        sum_wyy += wp * yp_n * yp_n;
                        sum_conf += wp * sigma2;
                    }
                    yp += wp * yp_n;
                    sum_wp += wp;
                    sum_w += w;
                }
            };
        match &screen {
            Some(screen) => {
                let mut dx = Scratch::new(n);
                let (dx, _, _) = dx.split();
                reach.candidates(xn, screen, true, dx, |k, q| {
                    visit(&sub.rfs[k], q, xc, xu, s)
                });
            }
            None => {
                for rf in &sub.rfs {
                    for i in 0..n {
                        xc[i] = xn[i] - rf.c[i];
                    }
                    let q = quadratic_form(&rf.d, xc);
                    visit(rf, q, xc, xu, s);
                }
            }
        }
        if sum_wp > 0.0 {
            let sum_wy = yp;
            let y = yp / sum_wp;
            let conf = if with_conf {
                // With every weight scaled by sum_w / sum_wp (1 with activation weights).
                let scale = sum_w / sum_wp;
                ((sum_conf + sum_wyy - sum_wy * y) * scale).abs().sqrt() / sum_w
            } else {
                0.0
            };
            Some((y, conf))
        } else {
            None
        }
    }
}

/// A field's weight per unit activation under `weight_by_fit`: the inverse of its mean squared
/// cross-validated error (normalised output units), bounded so that a field with (nearly) no
/// error yet does not take the whole prediction, and 1 where the error is not a number yet.
fn precision(mse: f64) -> f64 {
    if mse.is_finite() && mse >= 0.0 {
        1.0 / mse.max(MIN_MSE)
    } else {
        1.0
    }
}

/// Smallest mean squared error `precision` believes: 1e-4 of the output's scale squared.
const MIN_MSE: f64 = 1e-4;

/// Inputs up to this many use stack scratch in predictions.
const STACK: usize = 16;

/// `n` values of scratch: on the stack when they fit, else in `heap`.
fn scratch_of<'a>(n: usize, stack: &'a mut [f64; STACK], heap: &'a mut Vec<f64>) -> &'a mut [f64] {
    if n <= STACK {
        &mut stack[..n]
    } else {
        heap.resize(n, 0.0);
        heap
    }
}

struct Scratch {
    stack: [f64; 3 * STACK],
    heap: Vec<f64>,
    n: usize,
}

impl Scratch {
    fn new(n: usize) -> Scratch {
        Scratch {
            stack: [0.0; 3 * STACK],
            heap: if n > STACK {
                vec![0.0; 3 * n]
            } else {
                Vec::new()
            },
            n,
        }
    }

    fn split(&mut self) -> (&mut [f64], &mut [f64], &mut [f64]) {
        let n = self.n;
        let buf: &mut [f64] = if n > STACK {
            &mut self.heap
        } else {
            &mut self.stack[..3 * n]
        };
        let (a, rest) = buf.split_at_mut(n);
        let (b, c) = rest.split_at_mut(n);
        (a, b, c)
    }
}
