//! The control, estimation and planning cores alone: the LQR's design (a Riccati iteration) and
//! its command, the PID's update, one Kalman predict + update of one axis, the walls' constraint
//! on an estimate, and the planner on brio-hard (building its speed profile, one plan).

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::control::{LqrAxis, LqrWeights, Pid, PidGains};
use labyrinth::estimation::{AxisFilter, AxisModel, Discretisation, FilterTuning};
use labyrinth::level::{BALL_RADIUS_M, WallMap, find_level};
use labyrinth::planning::{Direction, PathFollower, PathTracker, PlannerConfig};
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

fn planning(c: &mut Criterion) {
    let level = find_level("brio-hard").expect("the project's levels");
    let walls = WallMap::for_level(&level, BALL_RADIUS_M);
    c.bench_function("walls constrain (brio-hard, ball in a corridor)", |b| {
        b.iter(|| walls.constrain(black_box([0.1, 0.1]), [0.05, -0.02]))
    });
    c.bench_function("planner build (brio-hard: path, speed profile)", |b| {
        b.iter(|| PathFollower::for_level(black_box(&level), PlannerConfig::default()))
    });
    let follower = PathFollower::for_level(&level, PlannerConfig::default());
    let ball = level.path[10];
    c.bench_function("planner locate + plan (brio-hard)", |b| {
        b.iter(|| {
            let mut tracker = PathTracker::default();
            tracker.advance(0.02);
            let at = tracker.locate(&follower, black_box(ball), Direction::Forward);
            follower.plan_at(ball, Direction::Forward, at)
        })
    });
}

criterion_group!(benches, control, planning);
criterion_main!(benches);
