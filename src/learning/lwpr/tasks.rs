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

/// The 500 training points of `cross` (and of `bisquare` and `prune`), drawn in order.
pub fn cross_training_set(rng: &mut SplitMix64) -> Vec<([f64; 2], f64)> {
    (0..500).map(|_| cross_sample(rng)).collect()
}

/// Task `bisquare`: `cross` with the bisquare kernel.
pub fn bisquare_model() -> super::Lwpr {
    let mut model = cross_model();
    model.params_mut().kernel = super::Kernel::Bisquare;
    model
}

/// Task `prune`: `cross` with w_prune = 0.5, so that overlapping fields are pruned often.
pub fn prune_model() -> super::Lwpr {
    let mut model = cross_model();
    model.params_mut().w_prune = 0.5;
    model
}

/// Input scales of task `lwpr4n`, the shape of LWPR-4's inputs (v, p_outer, p_inner, v⁺).
pub const LWPR4N_NORM_IN: [f64; 4] = [0.1, 0.5, 0.3, 0.1];

/// The target of `lwpr4n`: 0.05·(cross(x₁/0.1, x₄/0.1) + 0.5·sin(2π·x₂/0.5)·x₃/0.3).
pub fn lwpr4n_target(x: &[f64; 4]) -> f64 {
    0.05 * (cross(x[0] / 0.1, x[3] / 0.1)
        + 0.5 * (2.0 * std::f64::consts::PI * x[1] / 0.5).sin() * (x[2] / 0.3))
}

/// An input of `lwpr4n`: x₁, x₄ uniform in [−0.1, 0.1), x₂ in [0, 0.5), x₃ in [0, 0.3).
pub fn lwpr4n_input(rng: &mut SplitMix64) -> [f64; 4] {
    let x0 = 0.1 * (2.0 * rng.u01() - 1.0);
    let x1 = 0.5 * rng.u01();
    let x2 = 0.3 * rng.u01();
    let x3 = 0.1 * (2.0 * rng.u01() - 1.0);
    [x0, x1, x2, x3]
}

/// A training sample of `lwpr4n`: Gaussian noise σ = 0.005.
pub fn lwpr4n_sample(rng: &mut SplitMix64) -> ([f64; 4], f64) {
    let x = lwpr4n_input(rng);
    let y = lwpr4n_target(&x) + 0.005 * rng.gauss();
    (x, y)
}

/// The parameters of `lwpr4n`, those of the LWPR-4 learner: norm_in as above, norm_out 0.05,
/// init_D = 4·I, init_alpha = 50, w_gen = 0.2, the rest default.
pub fn lwpr4n_model() -> super::Lwpr {
    let mut model = super::Lwpr::new(4, 1).expect("4 inputs, 1 output");
    let p = model.params_mut();
    p.norm_in = LWPR4N_NORM_IN.to_vec();
    p.norm_out = vec![0.05];
    p.set_init_d_spherical(4.0).expect("valid");
    p.set_init_alpha(50.0).expect("valid");
    p.w_gen = 0.2;
    model
}
