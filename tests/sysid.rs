//! System identification on simulated data with known parameters, and the Estimate stage.

use labyrinth::estimation::excitation::excitation_run;
use labyrinth::estimation::{
    AxisModel, EstimatePlugin, EstimatorModel, FilterTuning, identify_axis,
};
use labyrinth::level::find_level;
use labyrinth::signals::BallState;
use labyrinth::sim::{BoardSim, SensingConfig, SimConfig, SimPlugin, SimSensor};
use labyrinth::{LoopConfig, StepTicks, headless_app};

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
        assert!(
            (m.k2 - truth.servo.k2).abs() < 0.05 * truth.servo.k2,
            "K₂ {}",
            m.k2
        );
        assert!(
            (m.a / m.bk - tau).abs() < 0.12 * tau,
            "lag {} vs {tau}",
            m.a / m.bk
        );
        assert!(
            id.rms_prediction_error < 0.0007,
            "predicts to the noise level"
        );
    }
}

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
    });
    app.world_mut()
        .resource_mut::<labyrinth::signals::ControlSignal>()
        .u = [0.03, 0.0];
    app.step_ticks(40);
    let state = *app.world().resource::<BallState>();
    let truth = app.world().resource::<labyrinth::sim::SimBoard>().0.ball();
    assert!(!state.stale);
    assert!(
        (state.position[0] - truth.position[0]).abs() < 0.003,
        "{state:?} vs {truth:?}"
    );
    assert!(
        (state.velocity[0] - truth.velocity[0]).abs() < 0.03,
        "{state:?} vs {truth:?}"
    );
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
