//! Exact pruning of far receptive fields. The activation of a field exceeds a cutoff only
//! inside the ellipsoid (x−c)ᵀD(x−c) ≤ q_cut, whose bounding box has half-widths
//! sqrt(q_cut · (D⁻¹)_ii). A field whose box does not hold x cannot reach the cutoff and is
//! skipped; for the others q is computed exactly as the reference does, from a compact copy of
//! c and D kept beside the boxes so that a scan reads memory in order.

use super::math::{inverse_diagonal, quadratic_form};
use super::params::Kernel;
use super::rf::ReceptiveField;

/// Relative safety margin on the box, far above the rounding error of (D⁻¹)_ii.
const MARGIN: f64 = 1e-6;

/// Per field: its box (centre and half-widths of the unit ellipsoid, stored axis by axis so a
/// scan over many fields runs without branches), its metric D (n² values, flat) and whether it
/// is trustworthy; all in field order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Reach {
    n: usize,
    centre: Vec<Vec<f64>>,
    width: Vec<Vec<f64>>,
    metrics: Vec<f64>,
    trusted: Vec<bool>,
}

impl Reach {
    pub fn new(n: usize) -> Reach {
        Reach {
            n,
            centre: vec![Vec::new(); n],
            width: vec![Vec::new(); n],
            ..Reach::default()
        }
    }

    pub fn len(&self) -> usize {
        self.trusted.len()
    }

    /// Half-widths sqrt((D⁻¹)_ii) of the unit ellipsoid, with the safety margin, into `out`.
    fn widths(n: usize, d: &[f64], out: &mut [f64]) {
        let diagonal = (0..n).all(|j| (0..n).all(|i| i == j || d[i + j * n] == 0.0));
        let ok = if diagonal {
            // The common case (diag_only): (D⁻¹)_ii = 1 / D_ii, no factorisation needed.
            for (i, w) in out.iter_mut().enumerate() {
                *w = 1.0 / d[i + i * n];
            }
            out.iter().all(|w| *w > 0.0 && w.is_finite())
        } else {
            inverse_diagonal(d, n, out).is_some()
        };
        if ok {
            for v in out.iter_mut() {
                *v = v.sqrt() * (1.0 + MARGIN);
            }
        } else {
            // Not positive definite: never skip this field.
            out.fill(f64::INFINITY);
        }
    }

    fn with_widths(n: usize, d: &[f64], f: impl FnOnce(&[f64])) {
        let mut stack = [0.0; 16];
        let mut heap = Vec::new();
        let out: &mut [f64] = if n <= 16 {
            &mut stack[..n]
        } else {
            heap.resize(n, 0.0);
            &mut heap
        };
        Self::widths(n, d, out);
        f(out);
    }

    pub fn push(&mut self, rf: &ReceptiveField) {
        Self::with_widths(self.n, &rf.d, |widths| {
            for (i, w) in widths.iter().enumerate() {
                self.centre[i].push(rf.c[i]);
                self.width[i].push(*w);
            }
        });
        self.metrics.extend_from_slice(&rf.d);
        self.trusted.push(rf.trustworthy);
    }

    /// Refreshes field `k` after it changed.
    pub fn set(&mut self, k: usize, rf: &ReceptiveField) {
        let n = self.n;
        Self::with_widths(n, &rf.d, |widths| {
            for (i, w) in widths.iter().enumerate() {
                self.centre[i][k] = rf.c[i];
                self.width[i][k] = *w;
            }
        });
        self.metrics[n * n * k..n * n * (k + 1)].copy_from_slice(&rf.d);
        self.trusted[k] = rf.trustworthy;
    }

    /// Mirrors `Vec::swap_remove` on the fields.
    pub fn swap_remove(&mut self, k: usize) {
        let m = self.n * self.n;
        let last = self.len() - 1;
        for i in 0..self.n {
            self.centre[i].swap_remove(k);
            self.width[i].swap_remove(k);
        }
        if k != last {
            self.metrics.copy_within(last * m..(last + 1) * m, k * m);
        }
        self.metrics.truncate(last * m);
        self.trusted.swap_remove(k);
    }

    pub fn clear(&mut self) {
        *self = Reach::new(self.n);
    }

    fn block_flags(
        &self,
        x: &[f64],
        start: usize,
        end: usize,
        scale: f64,
        trusted: Option<&[bool]>,
        inside: &mut [u8; 64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU was just checked to support AVX2.
            unsafe { self.block_flags_avx2(x, start, end, scale, trusted, inside) };
            return;
        }
        self.block_flags_generic(x, start, end, scale, trusted, inside);
    }

    /// The same loops compiled for AVX2 (four lanes instead of SSE2's two).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn block_flags_avx2(
        &self,
        x: &[f64],
        start: usize,
        end: usize,
        scale: f64,
        trusted: Option<&[bool]>,
        inside: &mut [u8; 64],
    ) {
        self.block_flags_generic(x, start, end, scale, trusted, inside);
    }

    #[inline(always)]
    fn block_flags_generic(
        &self,
        x: &[f64],
        start: usize,
        end: usize,
        scale: f64,
        trusted: Option<&[bool]>,
        inside: &mut [u8; 64],
    ) {
        let len = end - start;
        if let Some(trusted) = trusted {
            for (f, t) in inside.iter_mut().zip(trusted) {
                *f = *t as u8;
            }
        }
        for i in 0..self.n {
            let (xi, c, w) = (
                x[i],
                &self.centre[i][start..end],
                &self.width[i][start..end],
            );
            for ((f, c), w) in inside[..len].iter_mut().zip(c).zip(w) {
                *f &= ((xi - c).abs() <= w * scale) as u8;
            }
        }
    }

    /// Calls `visit(k, q)` in field order for every field that may exceed the screen's cutoff
    /// at `x` (only trustworthy ones when `trusted_only`), with q = (x−c)ᵀD(x−c) computed bit
    /// for bit as the reference does. `dx` is scratch of length n.
    #[inline]
    pub fn candidates(
        &self,
        x: &[f64],
        screen: &Screen,
        trusted_only: bool,
        dx: &mut [f64],
        mut visit: impl FnMut(usize, f64),
    ) {
        let n = self.n;
        let total = self.len();
        let mut start = 0;
        while start < total {
            let end = (start + 64).min(total);
            let len = end - start;
            // A flag per field of this block: inside its box on every axis (and trusted).
            let mut inside = [1u8; 64];
            let trusted = trusted_only.then(|| &self.trusted[start..end]);
            self.block_flags(x, start, end, screen.scale, trusted, &mut inside);
            let mut mask = 0u64;
            for (j, f) in inside[..len].iter().enumerate() {
                mask |= (*f as u64) << j;
            }
            while mask != 0 {
                let k = start + mask.trailing_zeros() as usize;
                mask &= mask - 1;
                for (i, d) in dx.iter_mut().enumerate().take(n) {
                    *d = x[i] - self.centre[i][k];
                }
                let metric = &self.metrics[n * n * k..n * n * (k + 1)];
                // A quick q (columns summed independently) rules most out; its rounding is
                // far inside the screen's margin. Survivors get the reference's exact q.
                if screen.clearly_beyond(quick_quadratic_form(metric, &dx[..n])) {
                    continue;
                }
                let q = quadratic_form(metric, &dx[..n]);
                if !screen.beyond(q) {
                    visit(k, q);
                }
            }
            start = end;
        }
    }
}

/// The activation test of one query: beyond the box, or with q beyond `q_cut` (with a margin
/// far above rounding), a field cannot exceed the cutoff, so its kernel is not evaluated.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Screen {
    /// Box scale sqrt(q_cut).
    scale: f64,
    q_limit: f64,
}

impl Screen {
    /// `None` when no field can be ruled out (cutoff ≤ 0).
    pub fn new(kernel: Kernel, cutoff: f64) -> Option<Screen> {
        if cutoff.is_nan() || cutoff <= 0.0 {
            return None;
        }
        let q_cut = match kernel {
            Kernel::Gaussian => 2.0 * (1.0 / cutoff).ln(),
            Kernel::Bisquare => 4.0 * (1.0 - cutoff.sqrt()),
        }
        .max(0.0);
        Some(Screen {
            scale: q_cut.sqrt(),
            q_limit: q_cut + 1e-9 * q_cut.max(1.0),
        })
    }

    #[inline]
    pub fn beyond(&self, q: f64) -> bool {
        q > self.q_limit
    }

    /// Beyond even allowing for a relative error of 1e-9 in `q`.
    #[inline]
    fn clearly_beyond(&self, q: f64) -> bool {
        q > self.q_limit * (1.0 + 1e-9) + 1e-12
    }
}

/// dxᵀ D dx with independent column sums, for screening only (not the reference's rounding).
#[inline]
fn quick_quadratic_form(d: &[f64], dx: &[f64]) -> f64 {
    d.chunks_exact(dx.len())
        .zip(dx)
        .map(|(col, xj)| xj * col.iter().zip(dx).map(|(a, b)| a * b).sum::<f64>())
        .sum()
}
