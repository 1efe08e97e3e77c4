//! One physics step of the simulated board (ball rolling on brio-hard, servos moving).

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::level::find_level;
use labyrinth::sim::{BoardSim, RunStatus, SimConfig};

fn physics_step(c: &mut Criterion) {
    for name in ["flat-sine", "brio-hard"] {
        let level = find_level(name).unwrap();
        let mut sim = BoardSim::new(&level, SimConfig::default()).unwrap();
        let mut k = 0u64;
        c.bench_function(&format!("sim/physics_step/{name}"), |b| {
            b.iter(|| {
                k += 1;
                let t = k as f64 * 1e-3;
                sim.step([0.05 * (2.5 * t).sin(), 0.05 * (1.7 * t).cos()]);
                if sim.status() != RunStatus::Rolling {
                    sim.reset();
                }
            })
        });
    }
}

criterion_group!(benches, physics_step);
criterion_main!(benches);
