//! Nelder–Mead minimisation, for prediction-error identification (few parameters, a cost that
//! is cheap but not differentiable in closed form).

/// Minimises `f` from `start` with initial step sizes `steps`; returns the best point and value.
pub fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    start: &[f64],
    steps: &[f64],
    iterations: usize,
) -> (Vec<f64>, f64) {
    let n = start.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((start.to_vec(), f(start)));
    for i in 0..n {
        let mut p = start.to_vec();
        p[i] += steps[i];
        let v = f(&p);
        simplex.push((p, v));
    }
    let cost = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
    for _ in 0..iterations {
        simplex.sort_by(|a, b| cost(a.1).total_cmp(&cost(b.1)));
        let spread = (cost(simplex[n].1) - cost(simplex[0].1)).abs();
        if spread <= 1e-12 * cost(simplex[0].1).abs().max(1e-300) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|p| p.0[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (simplex[n].0[j] - centroid[j]))
                .collect()
        };
        let reflected = along(-1.0);
        let fr = cost(f(&reflected));
        if fr < cost(simplex[0].1) {
            let expanded = along(-2.0);
            let fe = cost(f(&expanded));
            simplex[n] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < cost(simplex[n - 1].1) {
            simplex[n] = (reflected, fr);
        } else {
            let contracted = if fr < cost(simplex[n].1) {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = cost(f(&contracted));
            if fc < cost(simplex[n].1).min(fr) {
                simplex[n] = (contracted, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    p.0 = (0..n).map(|j| best[j] + 0.5 * (p.0[j] - best[j])).collect();
                    p.1 = cost(f(&p.0));
                }
            }
        }
    }
    simplex.sort_by(|a, b| cost(a.1).total_cmp(&cost(b.1)));
    simplex.swap_remove(0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_the_rosenbrock_minimum() {
        let mut f = |p: &[f64]| (1.0 - p[0]).powi(2) + 100.0 * (p[1] - p[0] * p[0]).powi(2);
        let (best, value) = super::nelder_mead(&mut f, &[-1.2, 1.0], &[0.5, 0.5], 2000);
        assert!(
            (best[0] - 1.0).abs() < 1e-4 && (best[1] - 1.0).abs() < 1e-4 && value < 1e-8,
            "{best:?}"
        );
    }
}
