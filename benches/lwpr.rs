//! LWPR speed: update and predict on the reference's `cross` task (about 40 fields) and on a
//! 4-input model with 500+ fields, each with and without the exact pruning of far fields.

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::learning::lwpr::Lwpr;
use labyrinth::learning::lwpr::tasks::{self, SplitMix64};
use std::hint::black_box;

fn trained_cross() -> Lwpr {
    let mut rng = SplitMix64::new(1);
    let train: Vec<_> = (0..500).map(|_| tasks::cross_sample(&mut rng)).collect();
    let mut model = tasks::cross_model();
    for _ in 0..20 {
        for i in rng.permutation(500) {
            model.update(&train[i].0, &[train[i].1]).unwrap();
        }
    }
    model
}

/// A smooth 4-input function, learned with narrow fields so that the model grows large.
fn wave4(x: &[f64; 4]) -> f64 {
    (2.0 * x[0]).sin() * (1.5 * x[1]).cos() + 0.5 * (x[2] * x[3] * 3.0).sin()
}

fn sample4(rng: &mut SplitMix64) -> ([f64; 4], f64) {
    let x = [0; 4].map(|_| 2.0 * rng.u01() - 1.0);
    let y = wave4(&x) + 0.05 * rng.gauss();
    (x, y)
}

pub fn big_model() -> Lwpr {
    let mut model = Lwpr::new(4, 1).unwrap();
    let p = model.params_mut();
    p.set_init_d_spherical(14.0).unwrap();
    p.set_init_alpha(100.0).unwrap();
    p.w_gen = 0.2;
    let mut rng = SplitMix64::new(3);
    for _ in 0..60_000 {
        let (x, y) = sample4(&mut rng);
        model.update(&x, &[y]).unwrap();
    }
    model
}

fn bench_model(
    c: &mut Criterion,
    name: &str,
    model: &Lwpr,
    sample: &dyn Fn(&mut SplitMix64) -> (Vec<f64>, f64),
) {
    let mut rng = SplitMix64::new(99);
    let points: Vec<(Vec<f64>, f64)> = (0..1024).map(|_| sample(&mut rng)).collect();
    eprintln!("{name}: {} receptive fields", model.num_rfs()[0]);
    for (label, prune) in [("index", true), ("full-scan", false)] {
        let mut m = model.clone();
        m.set_pruning_far_fields(prune);
        let mut k = 0;
        c.bench_function(&format!("{name}/predict/{label}"), |b| {
            b.iter(|| {
                k = (k + 1) % points.len();
                black_box(m.predict(black_box(&points[k].0), 0.001).unwrap())
            })
        });
        let mut k = 0;
        c.bench_function(&format!("{name}/update/{label}"), |b| {
            b.iter(|| {
                k = (k + 1) % points.len();
                black_box(m.update(black_box(&points[k].0), &[points[k].1]).unwrap())
            })
        });
    }
}

fn lwpr(c: &mut Criterion) {
    let cross = trained_cross();
    bench_model(c, "cross", &cross, &|rng| {
        let (x, y) = tasks::cross_sample(rng);
        (x.to_vec(), y)
    });
    let big = big_model();
    bench_model(c, "wave4", &big, &|rng| {
        let (x, y) = sample4(rng);
        (x.to_vec(), y)
    });
}

criterion_group!(benches, lwpr);
criterion_main!(benches);
