//! The reference library's test tasks, bit for bit: its random stream (SplitMix64) and the
//! `cross` and `crossc` problems. Used by the conformance tests and the benchmarks.

pub use crate::rng::SplitMix64;

/// The `cross` function: max(e^(−10x₁²), e^(−50x₂²), 1.25·e^(−5(x₁²+x₂²))).
pub fn cross(x1: f64, x2: f64) -> f64 {
    let a = (-10.0 * x1 * x1).exp();
    let b = (-50.0 * x2 * x2).exp();
    let c = 1.25 * (-5.0 * (x1 * x1 + x2 * x2)).exp();
    a.max(b).max(c)
}

/// One training sample ([x1, x2], y) of `cross`: inputs uniform in [−1, 1], Gaussian noise σ = 0.1.
pub fn cross_sample(rng: &mut SplitMix64) -> ([f64; 2], f64) {
    let x1 = 2.0 * rng.u01() - 1.0;
    let x2 = 2.0 * rng.u01() - 1.0;
    let y = cross(x1, x2) + 0.1 * rng.gauss();
    ([x1, x2], y)
}

/// One sample of `crossc` (the reference's C example): uniform noise in [−0.05, 0.05).
pub fn crossc_sample(rng: &mut SplitMix64) -> ([f64; 2], f64) {
    let x1 = 2.0 * rng.u01() - 1.0;
    let x2 = 2.0 * rng.u01() - 1.0;
    let y = cross(x1, x2) + 0.1 * rng.u01() - 0.05;
    ([x1, x2], y)
}

/// The 41 × 41 test grid over [−1, 1]², x1 outer.
pub fn test_grid() -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(41 * 41);
    for i in 0..41 {
        for j in 0..41 {
            out.push([-1.0 + 0.05 * i as f64, -1.0 + 0.05 * j as f64]);
        }
    }
    out
}

/// The parameters of the `cross` task.
pub fn cross_model() -> super::Lwpr {
    let mut model = super::Lwpr::new(2, 1).expect("2 inputs, 1 output");
    let p = model.params_mut();
    p.set_init_d_spherical(25.0).expect("valid");
    p.set_init_alpha(250.0).expect("valid");
    p.w_gen = 0.2;
    p.diag_only = false;
    p.meta = true;
    p.meta_rate = 250.0;
    model
}

/// The parameters of the `crossc` task.
pub fn crossc_model() -> super::Lwpr {
    let mut model = super::Lwpr::new(2, 1).expect("2 inputs, 1 output");
    let p = model.params_mut();
    p.set_init_d_spherical(50.0).expect("valid");
    p.set_init_alpha(250.0).expect("valid");
    p.w_gen = 0.2;
    model
}
