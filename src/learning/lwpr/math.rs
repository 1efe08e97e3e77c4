//! Small dense kernels. `dot` adds in the reference library's order (blocks of four forward,
//! the rest backward) so that results agree with it to the last bits, not just to 1e-12.

/// Σ x[k]·y[k] in the reference's summation order.
#[inline]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let mut dp = 0.0;
    let mut k = 0;
    while n - k >= 4 {
        dp += y[k] * x[k];
        dp += y[k + 1] * x[k + 1];
        dp += y[k + 2] * x[k + 2];
        dp += y[k + 3] * x[k + 3];
        k += 4;
    }
    for i in (k..n).rev() {
        dp += y[i] * x[i];
    }
    dp
}

/// The quadratic form dxᵀ D dx for column-major D (n × n), as the reference computes it.
#[inline]
pub fn quadratic_form(d: &[f64], dx: &[f64]) -> f64 {
    let n = dx.len();
    let mut q = 0.0;
    for j in 0..n {
        q += dx[j] * dot(&d[j * n..j * n + n], dx);
    }
    q
}

/// Upper-triangular M with MᵀM = A (column-major n × n), or `None` when A is not positive definite.
pub fn cholesky_upper(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut m = vec![0.0; n * n];
    for j in 0..n {
        for i in 0..=j {
            // m[k,i] for k ≤ i: row k, column i.
            let mut sum = a[i + j * n];
            for k in 0..i {
                sum -= m[k + i * n] * m[k + j * n];
            }
            if i == j {
                if sum <= 0.0 || !sum.is_finite() {
                    return None;
                }
                m[i + j * n] = sum.sqrt();
            } else {
                m[i + j * n] = sum / m[i + i * n];
            }
        }
    }
    Some(m)
}

/// The diagonal of A⁻¹ for a symmetric positive definite A, or `None` when A is not.
pub fn inverse_diagonal(a: &[f64], n: usize, out: &mut [f64]) -> Option<()> {
    // Allocates; only used for full (non-diagonal) metrics.
    // A = MᵀM with M upper triangular, so A⁻¹ = M⁻¹M⁻ᵀ and (A⁻¹)_ii = Σ_k (M⁻¹)_ik².
    let m = cholesky_upper(a, n)?;
    let mut inv = vec![0.0; n * n];
    for j in 0..n {
        inv[j + j * n] = 1.0 / m[j + j * n];
        for i in (0..j).rev() {
            let mut sum = 0.0;
            for k in i + 1..=j {
                sum += m[i + k * n] * inv[k + j * n];
            }
            inv[i + j * n] = -sum / m[i + i * n];
        }
    }
    for (i, o) in out.iter_mut().enumerate().take(n) {
        *o = (i..n).map(|k| inv[i + k * n] * inv[i + k * n]).sum();
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_inverse_diagonal() {
        let a = [4.0, 2.0, 2.0, 3.0];
        let m = cholesky_upper(&a, 2).unwrap();
        let mtm = [
            m[0] * m[0],
            m[0] * m[2],
            m[2] * m[0],
            m[2] * m[2] + m[3] * m[3],
        ];
        for (x, y) in mtm.iter().zip(a) {
            assert!((x - y).abs() < 1e-12);
        }
        let mut d = [0.0; 2];
        inverse_diagonal(&a, 2, &mut d).unwrap();
        // inverse of [[4,2],[2,3]] is [[3,-2],[-2,4]]/8
        assert!((d[0] - 3.0 / 8.0).abs() < 1e-12 && (d[1] - 0.5).abs() < 1e-12);
        assert!(cholesky_upper(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }

    #[test]
    fn dot_sums_in_reference_order() {
        let x = [1.0, 1e16, -1e16];
        // Backward, (-1e16 + 1e16) + 1 = 1; forward would lose the 1.
        assert_eq!(dot(&x, &[1.0, 1.0, 1.0]), 1.0);
    }
}
