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

/// One step on the open plate, by exact rolling and by rapier (the ball circling the middle of
/// flat-sine under a held, turning tilt).
fn open_plate_step(c: &mut Criterion) {
    let level = find_level("flat-sine").unwrap();
    for exact_rolling in [true, false] {
        let config = SimConfig {
            exact_rolling,
            ..SimConfig::realistic(3).for_level(&level)
        };
        let mut sim = BoardSim::new(&level, config).unwrap();
        let name = if exact_rolling { "exact" } else { "rapier" };
        let mut k = 0u64;
        c.bench_function(&format!("sim/open_plate_step/{name}"), |b| {
            b.iter(|| {
                if k.is_multiple_of(2000) {
                    sim.place_ball([0.14, 0.115], [0.03, 0.0]);
                }
                k += 1;
                let t = k as f64 * 1e-3;
                sim.hold_tilt(Some([0.01 * (3.0 * t).sin(), 0.01 * (3.0 * t).cos()]));
                sim.step([0.0, 0.0]);
            })
        });
    }
}

criterion_group!(benches, physics_step, open_plate_step);
criterion_main!(benches);
