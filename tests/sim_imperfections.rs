//! The realistic board's imperfections, each measured alone against its definition: backlash by
//! reversing, the pulse frame by when a command first acts, the tilt offset at rest, the
//! camera's latency and its exposure as a mean, the identified latency in the estimator; and one seed is
//! one board.

use labyrinth::level::find_level;
use labyrinth::sim::{BoardSim, Imperfections, SensingConfig, SimConfig, SimSensor};

/// The ideal board with only the imperfection `set` changes.
fn only(set: impl Fn(&mut Imperfections)) -> SimConfig {
    let mut imperfections = Imperfections::none();
    set(&mut imperfections);
    SimConfig {
        imperfections,
        board_seed: 5,
        ..SimConfig::ideal()
    }
}

fn board(config: SimConfig) -> BoardSim {
    BoardSim::new(&find_level("flat-sine").unwrap(), config).unwrap()
}

#[test]
fn the_plate_lags_the_horn_by_the_play_and_waits_it_out_when_reversing() {
    let play = 0.5f64.to_radians();
    let mut sim = board(only(|i| i.backlash_rad = [play; 2]));
    sim.place_ball([0.138, 0.1155], [0.0, 0.0]);
    // A slow ramp up: the horn pushes the plate, the play behind it.
    for k in 0..500 {
        sim.step([0.0001 * k as f64, 0.0]);
    }
    let (horn, plate) = (sim.servos()[0].angle, sim.tilt()[0]);
    assert!(
        (horn - plate - play).abs() < 1e-9,
        "horn {horn}, plate {plate}"
    );
    // Down again: the plate stays until the horn has crossed the whole gap from its highest.
    let (mut top_horn, mut top_plate) = (horn, plate);
    let mut gap = None;
    for k in 0..1000 {
        sim.step([0.05 - 0.0001 * k as f64, 0.0]);
        let (h, p) = (sim.servos()[0].angle, sim.tilt()[0]);
        if gap.is_none() && p < top_plate - 1e-12 {
            gap = Some(top_horn - h);
        }
        // The horn still rising (it lags the ramp) pushes the plate up with it.
        top_horn = top_horn.max(h);
        top_plate = top_plate.max(p);
    }
    let gap = gap.expect("the plate moved back");
    assert!((gap - 2.0 * play).abs() < 1e-4, "moved after {gap} rad");
    assert!(
        (sim.servos()[0].angle - sim.tilt()[0] + play).abs() < 1e-9,
        "now dragged from the other side"
    );
}

#[test]
fn a_command_acts_at_the_next_servo_pulse() {
    let mut sim = board(only(|i| i.pulse_period_s = 0.02));
    let phase = sim.drawn().pulse_phase_s;
    assert!((0.0..0.02).contains(&phase), "{phase}");
    sim.reset();
    // Level, then a step command from t = 0: nothing moves before the first pulse at `phase`.
    let dt = sim.physics_dt();
    let mut first_motion = None;
    for k in 0..40 {
        sim.step([0.05, 0.0]);
        if first_motion.is_none() && sim.servos()[0].angle != 0.0 {
            first_motion = Some(k as f64 * dt);
        }
    }
    let t = first_motion.expect("the servo moved within two frames");
    assert!(
        (t - phase).abs() <= dt + 1e-12,
        "moved at {t} s, the pulse is at {phase} s"
    );
    // A command changed between pulses waits for the next one.
    let before = sim.time();
    let next = phase + 0.02 * ((before - phase) / 0.02).floor() + 0.02;
    let steady: Vec<f64> = (0..25)
        .map(|_| {
            sim.step([-0.05, 0.0]);
            sim.servos()[0].rate
        })
        .collect();
    let turned = steady.iter().position(|r| *r < 0.0).expect("it turns") as f64 * dt + before;
    assert!(
        turned >= next - dt - 1e-9,
        "turned at {turned}, pulse at {next}"
    );
}

#[test]
fn every_board_has_its_own_tilt_offset_and_a_seed_is_one_board() {
    let level = find_level("flat-sine").unwrap();
    let at_rest = |seed| {
        let mut sim = BoardSim::new(&level, SimConfig::realistic(seed)).unwrap();
        sim.reset();
        sim.tilt()
    };
    let (a, b) = (at_rest(1), at_rest(2));
    let limit = 0.5f64.to_radians();
    assert!(a.iter().chain(&b).all(|t| t.abs() <= limit + 1e-12));
    assert_ne!(a, b, "another seed, another board");
    assert!(a.iter().any(|t| t.abs() > 1e-4), "{a:?}");
    // The same seed and commands give the same trajectory, bit for bit.
    let run = |seed| {
        let mut sim = BoardSim::new(&level, SimConfig::realistic(seed)).unwrap();
        sim.place_ball([0.05, 0.1], [0.1, 0.02]);
        (0..300)
            .map(|k| {
                sim.step([0.02 * (k as f64 * 0.01).sin(), -0.01]);
                sim.ball().position
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(4), run(4));
    assert_ne!(run(4), run(5));
}

#[test]
fn the_camera_reports_the_mean_over_its_exposure_two_ticks_late() {
    let mut sim = board(SimConfig::ideal());
    // Rolling at constant speed on the level ideal board (rolling resistance aside).
    sim.place_ball([0.05, 0.1155], [0.2, 0.0]);
    sim.advance([0.0, 0.0], 0.05);
    let dt = sim.physics_dt();
    let v = sim.ball().velocity[0];
    let now = sim.ball().position[0];
    let mean = sim.mean_position(0.01)[0];
    // The mean of the last n steps' positions (10 ms of them): (n − 1)/2 steps behind.
    let n = (0.01 / dt).round();
    assert!(n >= 2.0, "the exposure spans several physics steps");
    assert!(
        (now - mean - v * (n - 1.0) / 2.0 * dt).abs() < 2e-6,
        "now {now}, mean {mean}, v {v}"
    );
    // A camera a frame a tick, two ticks late, exposing 10 ms (the realistic board's webcam
    // runs at its own rate: tests/vision.rs).
    let mut sensor = SimSensor::new(SensingConfig {
        noise_sigma: 0.0,
        delay_ticks: 2,
        exposure_s: 0.01,
        seed: 3,
        ..SensingConfig::default()
    });
    let mut seen = Vec::new();
    let mut exposed = Vec::new();
    for _ in 0..6 {
        exposed.push(sim.mean_position(0.01));
        seen.push(sensor.observe(&sim));
        sim.advance([0.0, 0.0], 0.02);
    }
    assert_eq!(seen[..2], [None, None]);
    for k in 2..6 {
        assert_eq!(seen[k], Some(exposed[k - 2]), "tick {k}");
    }
}

#[test]
fn the_estimator_takes_the_identified_latency() {
    use bevy::prelude::*;
    use labyrinth::estimation::{EstimatePlugin, EstimatorModel};
    use labyrinth::signals::{BallState, ControlSignal};
    use labyrinth::sim::{BallTruth, SimBoard, SimPlugin};
    use labyrinth::{LoopConfig, LoopSystems, StepTicks, headless_app};

    #[derive(Resource, Default)]
    struct Truth(Option<BallTruth>);

    // The sensor is two ticks late and stamps nothing; the model says `latency` ticks.
    let error_with = |latency: usize| {
        let level = find_level("flat-sine").unwrap();
        let mut app = headless_app(LoopConfig::default());
        app.add_plugins(SimPlugin::new(
            BoardSim::new(&level, SimConfig::ideal()).unwrap(),
            Some(SimSensor::new(SensingConfig {
                delay_ticks: 2,
                ..SensingConfig::default()
            })),
        ))
        .add_plugins(EstimatePlugin {
            model: EstimatorModel {
                latency_ticks: latency,
                ..EstimatorModel::default()
            },
        })
        .init_resource::<Truth>()
        .add_systems(
            FixedUpdate,
            (|board: Res<SimBoard>, mut t: ResMut<Truth>| t.0 = Some(board.0.ball()))
                .in_set(LoopSystems::Plan),
        );
        app.world_mut().resource_mut::<ControlSignal>().u = [0.03, 0.0];
        app.step_ticks(40);
        let state = *app.world().resource::<BallState>();
        let truth = app.world().resource::<Truth>().0.unwrap();
        (state.position[0] - truth.position[0]).abs()
    };
    // A tick's error in the measurements' timing puts it about 3 mm off at this speed.
    let (right, wrong) = (error_with(2), error_with(1));
    assert!(
        right < 0.0005,
        "{:.2} mm off with the right latency",
        right * 1e3
    );
    assert!(wrong > 0.0015, "{:.2} mm off a tick wrong", wrong * 1e3);
}
