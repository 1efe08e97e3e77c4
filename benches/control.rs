//! The control and estimation cores alone: the LQR's design (a Riccati iteration) and its
//! command, the PID's update, and one Kalman predict + update of one axis.

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::control::{LqrAxis, LqrWeights, Pid, PidGains};
use labyrinth::estimation::{AxisFilter, AxisModel, Discretisation, FilterTuning};
use std::hint::black_box;

fn control(c: &mut Criterion) {
    let model = AxisModel {
        backlash_rad: 0.0087,
        input_delay_s: 0.015,
        ..AxisModel::default()
    };
    let weights = LqrWeights::default();
    c.bench_function("lqr design (one axis)", |b| {
        b.iter(|| LqrAxis::design(black_box(&model), 0.02, &weights).unwrap())
    });
    let lqr = LqrAxis::design(&model, 0.02, &weights).unwrap();
    c.bench_function("lqr command", |b| {
        b.iter(|| lqr.command(black_box(0.01), 0.02, 0.01, 0.1, 0.003))
    });
    let gains = PidGains::default();
    let mut pid = Pid::default();
    c.bench_function("pid update", |b| {
        b.iter(|| pid.update(&gains, black_box(0.01), 0.02, 0.02))
    });
    let discrete = model.discretise(0.02, Discretisation::ZeroOrderHold);
    let mut filter = AxisFilter::new(discrete, FilterTuning::default(), 0.1, 2);
    c.bench_function("kalman predict + update (one axis, 2 ticks late)", |b| {
        b.iter(|| {
            filter.predict(black_box(0.01));
            filter.update(0.1, filter.tick().saturating_sub(2))
        })
    });
}

criterion_group!(benches, control);
criterion_main!(benches);
