//! The identification's cost: one evaluation of the prediction error over a minute's log, and a
//! whole identification of both axes.

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::estimation::{AxisModel, FilterTuning, identify_both, prediction_cost};
use labyrinth::level::find_level;
use labyrinth::sim::excitation::excitation_run;
use labyrinth::sim::{SensingConfig, SimConfig};

fn identification(c: &mut Criterion) {
    let level = find_level("flat-sine").unwrap();
    let sim = SimConfig::realistic(101).for_level(&level);
    let sensing = SensingConfig::realistic(101);
    let log = excitation_run(&level, sim, sensing, 50.0, 60.0, 101).unwrap();
    let model = AxisModel::default();
    let tuning = FilterTuning::default();
    c.bench_function("estimation/prediction_cost/60s", |b| {
        b.iter(|| prediction_cost(&model, &log.outer, log.period_s, 1, &tuning))
    });
    let mut group = c.benchmark_group("estimation");
    group.sample_size(10);
    group.bench_function("identify_both/60s", |b| {
        b.iter(|| identify_both(&log).unwrap())
    });
    group.finish();
}

criterion_group!(benches, identification);
criterion_main!(benches);
