//! System identification on simulated data with known parameters, and the Estimate stage.

use bevy::prelude::*;
use labyrinth::estimation::{
    AxisModel, EstimatePlugin, EstimatorModel, FilterTuning, identify_axis, identify_both,
};
use labyrinth::level::find_level;
use labyrinth::signals::BallState;
use labyrinth::sim::excitation::excitation_run;
use labyrinth::sim::{BoardSim, SensingConfig, SimConfig, SimPlugin, SimSensor};
use labyrinth::{LoopConfig, LoopSystems, StepTicks, headless_app};

#[test]
fn identification_recovers_the_servo_parameters_within_ten_percent() {
    let level = find_level("flat-sine").unwrap();
    let truth = SimConfig::default();
    let log = excitation_run(
        &level,
        truth.clone(),
        SensingConfig::default(),
        50.0,
        90.0,
        2,
    )
    .unwrap();
    let initial = AxisModel {
        a: 30.0,
        bk: 600.0,
        k2: 0.7,
        ..AxisModel::default()
    };
    let tau = truth.servo.a / (truth.servo.b * truth.servo.k);
    for axis in [&log.outer, &log.inner] {
        let id = identify_axis(
            axis,
            log.period_s,
            log.stamped_lag_ticks,
            &FilterTuning::default(),
            &initial,
        )
        .unwrap();
        let m = id.model;
        eprintln!(
            "identified {m:?}, RMS prediction error {:.3} mm",
            id.rms_prediction_error * 1e3
        );
        let bk = truth.servo.b * truth.servo.k;
        for (name, found, true_value) in [
            ("a", m.a, truth.servo.a),
            ("bK", m.bk, bk),
            ("K₂", m.k2, truth.servo.k2),
            ("lag a/bK", m.a / m.bk, tau),
        ] {
            assert!(
                (found - true_value).abs() < 0.1 * true_value,
                "{name}: identified {found}, true {true_value}"
            );
        }
        assert!(
            id.rms_prediction_error < 0.0007,
            "predicts to the noise level"
        );
    }
}

/// On the realistic board (each axis its own servo, linkage, deadband and play; pulse frame,
/// tilt offset, plywood, dents, dust; a 30 fps webcam with the pipeline's error), three boards,
/// each excited for `sysid`'s default 180 s, the latency not told: the latency within a tick,
/// each axis's K₂ within 10 %, its servo lag a/bK within 25 % and its play within 40 %. (a and bK
/// apart are weakly determined, along the valley of equal lag, and are not asserted; the
/// measured spread is in docs/results.md#identification.)
#[test]
fn identification_on_the_realistic_board_recovers_servo_and_play() {
    let level = find_level("flat-sine").unwrap();
    for seed in 1..=3 {
        let truth = SimConfig::realistic(seed).for_level(&level);
        let log = excitation_run(
            &level,
            truth.clone(),
            SensingConfig::realistic(seed),
            50.0,
            180.0,
            seed,
        )
        .unwrap();
        let board = identify_both(&log).unwrap();
        let (outer, inner) = (board.outer, board.inner);
        // Nobody told it the webcam's delay (3.75 ticks on average): the simulated sensor
        // stamps nothing.
        assert_eq!(log.stamped_lag_ticks, 0);
        let camera = SensingConfig::realistic(seed).mean_delay_s(0.02) / 0.02;
        assert!(
            (board.latency_ticks as f64 - camera).abs() <= 1.0,
            "seed {seed}: latency {} ticks identified, {camera} true",
            board.latency_ticks
        );
        let drawn = truth.drawn(&level);
        assert_ne!(drawn.servos[0], drawn.servos[1], "one servo on both axes");
        for (axis, id) in [outer, inner].into_iter().enumerate() {
            let m = id.model;
            let servo = drawn.servos[axis];
            let bk = servo.b * servo.k;
            eprintln!("seed {seed} axis {axis}: {m:?} against {servo:?}");
            for (name, found, true_value, tolerance) in [
                ("K₂", m.k2, servo.k2, 0.1),
                ("lag a/bK", m.a / m.bk, servo.a / bk, 0.25),
                ("backlash", m.backlash_rad, drawn.backlash_rad[axis], 0.4),
            ] {
                assert!(
                    (found - true_value).abs() < tolerance * true_value,
                    "seed {seed} {name}: identified {found}, true {true_value}"
                );
            }
        }
    }
}

/// A camera four ticks late, the estimator not told: the identification finds the latency
/// within a tick from the commands and positions alone, and the estimator takes it.
#[test]
fn a_latency_nobody_stamped_is_identified_within_a_tick() {
    let level = find_level("flat-sine").unwrap();
    let seed = 104;
    let sensing = SensingConfig {
        delay_ticks: 4,
        ..SensingConfig::realistic(seed)
    };
    let log = excitation_run(
        &level,
        SimConfig::realistic(seed).for_level(&level),
        sensing,
        50.0,
        120.0,
        seed,
    )
    .unwrap();
    assert_eq!(
        log.stamped_lag_ticks, 0,
        "the simulated sensor stamps nothing"
    );
    let board = identify_both(&log).unwrap();
    assert!(
        board.latency_ticks.abs_diff(4) <= 1,
        "identified {} ticks, 4 true",
        board.latency_ticks
    );
    let model = labyrinth::estimation::estimator_from(&board);
    assert_eq!(model.latency_ticks, board.latency_ticks);
}

#[derive(Resource, Default)]
struct TruthAtEstimate(Option<labyrinth::sim::BallTruth>);

#[test]
fn the_estimate_stage_publishes_the_ball_state_and_goes_stale_without_measurements() {
    let level = find_level("flat-sine").unwrap();
    let board = BoardSim::new(&level, SimConfig::default()).unwrap();
    let mut app = headless_app(LoopConfig::default());
    app.add_plugins(SimPlugin::new(
        board,
        Some(SimSensor::new(SensingConfig::default())),
    ))
    .add_plugins(EstimatePlugin {
        model: EstimatorModel::default(),
    })
    // The true ball at the instant the estimate is of: after Estimate, before Actuate moves
    // the board on by a tick (3 mm at this speed).
    .init_resource::<TruthAtEstimate>()
    .add_systems(
        FixedUpdate,
        (|board: Res<labyrinth::sim::SimBoard>, mut t: ResMut<TruthAtEstimate>| {
            t.0 = Some(board.0.ball());
        })
        .in_set(LoopSystems::Plan),
    );
    app.world_mut()
        .resource_mut::<labyrinth::signals::ControlSignal>()
        .u = [0.03, 0.0];
    app.step_ticks(40);
    let state = *app.world().resource::<BallState>();
    let truth = app.world().resource::<TruthAtEstimate>().0.unwrap();
    assert!(!state.stale);
    let errors = (
        (state.position[0] - truth.position[0]).abs(),
        (state.velocity[0] - truth.velocity[0]).abs(),
    );
    eprintln!(
        "after 0.8 s: position off by {:.3} mm, velocity by {:.2} mm/s",
        errors.0 * 1e3,
        errors.1 * 1e3
    );
    // Measurements have σ = 0.5 mm: the filter is within two of them, and its velocity
    // within the 2 mm/s RMS the README reports, with room for one unlucky moment.
    assert!(errors.0 < 0.001, "{state:?} vs {truth:?}");
    assert!(errors.1 < 0.008, "{state:?} vs {truth:?}");
    assert!(state.velocity[0] > 0.05, "the ball rolls toward +x");
    // Without sensing the filter keeps predicting and reports the estimate as stale.
    app.world_mut()
        .remove_resource::<labyrinth::sim::SimSensing>();
    app.world_mut()
        .resource_mut::<labyrinth::signals::BallMeasurement>()
        .position = None;
    app.step_ticks(20);
    let state = *app.world().resource::<BallState>();
    assert!(state.stale && state.position[0].is_finite());
}

#[test]
fn an_identified_model_file_loads() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("est.ron");
    std::fs::write(&path, EstimatorModel::default().to_ron()).unwrap();
    assert_eq!(
        EstimatorModel::load(&path).unwrap(),
        EstimatorModel::default()
    );
    std::fs::write(&path, "(format: \"labyrinth-estimator\", version: 2)").unwrap();
    assert!(EstimatorModel::load(&path).is_err());
}

/// Identified through the camera and the vision pipeline, the model's measurement noise is the
/// pipeline's: far below that of a sensor with half a millimetre of white noise, and close to
/// the realistic simulated sensor's, whose error is set to the pipeline's measured one; its servo
/// parameters agree with those identified through the simulated sensor: the same board seen two
/// ways.
#[test]
fn identification_through_the_camera_takes_the_pipelines_noise() {
    use labyrinth::estimation::excitation::{Excitation, plate_of};
    use labyrinth::sim::CameraSensor;
    use labyrinth::sim::excitation::{identify_board, identify_board_through};
    let level = find_level("flat-sine").unwrap();
    // Without the plywood, whose pull the model cannot predict and which would hide the noise.
    let mut sim = SimConfig::realistic(4).for_level(&level);
    sim.imperfections.plywood_pp_m = [0.0; 2];
    let sensing = SensingConfig::realistic(7);
    let seconds = 30.0;
    let through_sensor = identify_board(&level, sim.clone(), sensing, seconds, 7).unwrap();
    let half_millimetre = SensingConfig {
        noise_sigma: 0.0005,
        correlated_sigma: 0.0,
        ..sensing
    };
    let through_noisy_sensor =
        identify_board(&level, sim.clone(), half_millimetre, seconds, 7).unwrap();
    let mut camera = CameraSensor::calibrated(&plate_of(&level), &sensing).unwrap();
    let excitation = Excitation {
        loop_hz: 50.0,
        seconds,
        seed: 7,
    };
    let through_camera = identify_board_through(&level, sim, &mut camera, excitation).unwrap();
    let sigma = |m: &EstimatorModel| m.tuning.measurement_sigma;
    let (camera_sigma, sensor_sigma) = (sigma(&through_camera), sigma(&through_sensor));
    assert!(
        sigma(&through_noisy_sensor) > 0.0004 && camera_sigma < 0.5 * sigma(&through_noisy_sensor),
        "camera σ {camera_sigma} against a half-millimetre sensor's {}",
        sigma(&through_noisy_sensor)
    );
    assert!(
        (0.7..1.43).contains(&(camera_sigma / sensor_sigma)),
        "camera σ {camera_sigma} against the realistic sensor's {sensor_sigma}"
    );
    for (camera, sensor) in [
        (&through_camera.outer, &through_sensor.outer),
        (&through_camera.inner, &through_sensor.inner),
    ] {
        let lag = |m: &AxisModel| m.a / m.bk;
        let ratio = lag(camera) / lag(sensor);
        assert!((0.8..1.25).contains(&ratio), "servo lag ratio {ratio}");
    }
}
