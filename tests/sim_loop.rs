//! The simulated board inside the loop: Sense measures it, Actuate drives it, runs end with a
//! message, and `labyrinth sim bench` reports its speed.

mod common;

use bevy::prelude::*;
use labyrinth::level::{Hole, find_level};
use labyrinth::signals::{BallMeasurement, ControlSignal};
use labyrinth::sim::{
    BallLost, BoardSim, ResetRun, SensingConfig, SimBoard, SimConfig, SimPlugin, SimSensor,
};
use labyrinth::{LoopConfig, LoopSystems, StepTicks, headless_app};

#[derive(Resource, Default)]
struct Seen {
    measurements: Vec<Option<[f64; 2]>>,
    lost: usize,
}

fn record(m: Res<BallMeasurement>, mut lost: MessageReader<BallLost>, mut seen: ResMut<Seen>) {
    seen.measurements.push(m.position);
    seen.lost += lost.read().count();
}

fn app_with(level: &labyrinth::level::Level, sensing: SensingConfig) -> App {
    let board = BoardSim::new(level, SimConfig::default()).unwrap();
    let mut app = headless_app(LoopConfig::default());
    app.add_plugins(SimPlugin::new(board, Some(SimSensor::new(sensing))))
        .init_resource::<Seen>()
        .add_systems(FixedUpdate, record.in_set(LoopSystems::Estimate));
    app
}

#[test]
fn sense_measures_the_ball_and_actuate_tilts_the_board() {
    let level = find_level("flat-sine").unwrap();
    let mut app = app_with(
        &level,
        SensingConfig {
            noise_sigma: 0.0,
            delay_ticks: 0,
            dropout: 0.0,
            seed: 1,
            ..SensingConfig::default()
        },
    );
    app.world_mut().resource_mut::<ControlSignal>().u = [0.05, 0.0];
    app.step_ticks(25);
    let seen = app.world().resource::<Seen>();
    assert_eq!(seen.measurements.len(), 25);
    let first = seen.measurements[0].unwrap();
    assert!((first[0] - level.start[0]).abs() < 1e-4 && (first[1] - level.start[1]).abs() < 1e-4);
    let last = seen.measurements[24].unwrap();
    assert!(
        last[0] > first[0] + 0.01,
        "the tilt rolled the ball toward +x: {first:?} → {last:?}"
    );
    let tilt = app.world().resource::<SimBoard>().0.tilt();
    assert!((tilt[0] - 0.05).abs() < 0.002, "{tilt:?}");
}

#[test]
fn a_fall_ends_the_run_with_a_message_and_a_reset_starts_again() {
    let mut level = find_level("flat-sine").unwrap();
    let start = level.start;
    level.holes.push(Hole {
        centre: [start[0] + 0.03, start[1]],
        radius: 0.0075,
    });
    let mut app = app_with(&level, SensingConfig::default());
    app.world_mut().resource_mut::<ControlSignal>().u = [0.06, 0.0];
    app.step_ticks(100);
    assert_eq!(app.world().resource::<Seen>().lost, 1);
    assert!(
        app.world()
            .resource::<Seen>()
            .measurements
            .last()
            .unwrap()
            .is_none(),
        "a fallen ball is not seen"
    );
    app.world_mut().write_message(ResetRun);
    app.world_mut().resource_mut::<ControlSignal>().u = [0.0, 0.0];
    app.step_ticks(5);
    let p = app.world().resource::<SimBoard>().0.ball().position;
    assert!((p[0] - start[0]).abs() < 1e-3, "{p:?}");
}

#[test]
fn sim_bench_runs_the_simulated_time_asked_for_and_reports_its_speed() {
    let text = common::labyrinth_ok(["sim", "bench", "--level", "brio-easy", "--seconds", "2"]);
    // The loop really ran 2 s of simulated time (100 ticks at 50 Hz), and the factor is that
    // time over the wall time it reports (its value is measured by `cargo bench --bench sim`).
    assert!(
        text.contains("simulated: 2.000 s in 100 loop ticks"),
        "{text}"
    );
    let value = |key: &str| -> f64 {
        let line = text.lines().find(|l| l.starts_with(key)).expect(key);
        line[key.len()..].trim_end_matches(" s").parse().unwrap()
    };
    let wall = value("wall time: ");
    let factor = value("realtime factor: ");
    // Both are rounded (the wall time to 1 ms, the factor to 0.1).
    let (low, high) = (
        2.0 / (wall + 0.0005) - 0.05,
        2.0 / (wall - 0.0005).max(1e-6) + 0.05,
    );
    assert!(
        (low..=high).contains(&factor),
        "factor {factor}, 2 s / {wall} s"
    );
    assert!(
        text.lines()
            .last()
            .unwrap()
            .starts_with("realtime factor: ")
    );
}
