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
            log.latency_ticks,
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

/// On the realistic board (deadband, backlash, pulse frame, tilt offset, dents, dust, a webcam's
/// latency, exposure and error), three boards, each excited for `sysid`'s default 180 s: the
/// servo's K₂, its lag a/bK and its backlash within 10 % on both axes, a and bK alone within
/// 15 %. (They are weakly determined apart, along the valley of equal lag: with the camera's
/// slowly varying error they come out up to 13 % off on these seeds, 15 % on seed 5; see the
/// README.)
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
        let (outer, inner) = identify_both(&log).unwrap();
        let bk = truth.servo.b * truth.servo.k;
        for id in [outer, inner] {
            let m = id.model;
            eprintln!("seed {seed}: {m:?}");
            for (name, found, true_value, tolerance) in [
                ("a", m.a, truth.servo.a, 0.15),
                ("bK", m.bk, bk, 0.15),
                ("K₂", m.k2, truth.servo.k2, 0.1),
                ("lag a/bK", m.a / m.bk, truth.servo.a / bk, 0.1),
                (
                    "backlash",
                    m.backlash_rad,
                    truth.imperfections.backlash_rad,
                    0.1,
                ),
            ] {
                assert!(
                    (found - true_value).abs() < tolerance * true_value,
                    "seed {seed} {name}: identified {found}, true {true_value}"
                );
            }
        }
    }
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
    let sim = SimConfig::realistic(4).for_level(&level);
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
