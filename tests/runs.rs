//! Runs along the path with the PID in the loop: Sense → Estimate → Plan → Control → Actuate.

mod common;

use labyrinth::StepTicks;
use labyrinth::level::find_level;
use labyrinth::planning::Direction;
use labyrinth::runs::{Outcome, RunLog, RunSetup, runs_app};

#[test]
fn the_pid_follows_the_sine_path_both_ways() {
    let level = find_level("flat-sine").unwrap();
    let mut app = runs_app(&level, RunSetup::default()).unwrap();
    app.step_ticks(4 * 8 * 50);
    let log = app.world().resource::<RunLog>();
    assert!(log.runs.len() >= 4, "{} runs", log.runs.len());
    for (k, run) in log.runs.iter().take(4).enumerate() {
        let score = &run.score;
        assert_eq!(
            run.direction,
            if k % 2 == 0 {
                Direction::Forward
            } else {
                Direction::Reverse
            }
        );
        assert_eq!(score.outcome, Outcome::Finished, "run {k}: {score:?}");
        // The README: about 1.6 mm.
        assert!(score.rmsoe_mm < 2.0, "run {k}: {score:?}");
        // At the planner's speed: the nominal 7 s, not much faster or slower.
        assert!((6.0..9.0).contains(&score.duration_s), "run {k}: {score:?}");
    }
}

#[test]
fn train_prints_a_line_per_run() {
    let text = common::labyrinth_ok([
        "train",
        "--level",
        "flat-sine",
        "--controller",
        "pid",
        "--runs",
        "3",
    ]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "run,direction,rmsoe_mm,finished,duration_s,learner_share"
    );
    assert_eq!(lines.len(), 4, "{text}");
    assert!(
        lines[1].starts_with("1,Forward,") && lines[2].starts_with("2,Reverse,"),
        "{text}"
    );
}

#[test]
fn a_learner_trains_on_every_tick_and_takes_over_where_it_has_data() {
    use labyrinth::control::Controllers;
    use labyrinth::control::{Learner, Mapping};
    use labyrinth::learning::Learning;
    let level = find_level("flat-sine").unwrap();
    let mut app = runs_app(
        &level,
        RunSetup {
            play: labyrinth::app::PlayConfig {
                policy: labyrinth::control::Policy::Learner(Learner::new(Mapping::Lwpr2)),
                ..Default::default()
            },
            ..RunSetup::default()
        },
    )
    .unwrap();
    // Before any data the PID acts alone.
    app.step_ticks(1);
    assert_eq!(app.world().resource::<Controllers>().learner_share(), 0.0);
    app.step_ticks(3 * 12 * 50);
    let log = app.world().resource::<RunLog>();
    assert!(log.runs.len() >= 3, "{} runs", log.runs.len());
    assert!(log.runs.iter().all(|r| r.score.rmsoe_mm.is_finite()));
    assert!(
        log.runs[2].learner_share > 0.5,
        "the learner acts in most of run 3: {:?}",
        log.runs[2].learner_share
    );
    let learner = app.world().resource::<Learning>().learner.as_ref().unwrap();
    assert!(learner.receptive_fields() > 2);
    let trained: u64 = learner.models().iter().map(|m| m.n_data()).sum();
    assert!(
        trained > 2 * 3 * 300,
        "trained on every tick of both axes: {trained}"
    );
}

#[test]
fn lwpr4_takes_over_at_the_pids_level_on_a_shortened_protocol() {
    use labyrinth::control::{Learner, Mapping};
    let level = find_level("flat-sine").unwrap();
    let late_mean = |learner: Option<Mapping>| {
        let mut app = runs_app(
            &level,
            RunSetup {
                play: labyrinth::app::PlayConfig {
                    policy: learner.map_or_else(Default::default, |m| {
                        labyrinth::control::Policy::Learner(Learner::new(m))
                    }),
                    ..Default::default()
                },
                ..RunSetup::default()
            },
        )
        .unwrap();
        while app.world().resource::<RunLog>().runs.len() < 40 {
            app.step_ticks(250);
        }
        let runs = app.world().resource::<RunLog>().runs.clone();
        assert!(
            runs[30..40]
                .iter()
                .all(|r| r.score.outcome == Outcome::Finished)
        );
        let late: f64 = runs[30..40].iter().map(|r| r.score.rmsoe_mm).sum::<f64>() / 10.0;
        (late, runs)
    };
    let (pid, _) = late_mean(None);
    let (lwpr4, runs) = late_mean(Some(Mapping::Lwpr4));
    eprintln!("RMSOE of runs 31–40: PID {pid:.3} mm, LWPR-4 {lwpr4:.3} mm");
    // It was below the PID here until the PID got its lag integral; now they tie (1.569 mm
    // both): the learner, playing nearly all of the late runs, must be at the PID's level.
    assert!(lwpr4 < pid * 1.03, "LWPR-4 {lwpr4} vs PID {pid}");
    // The learner's share grows from nothing at the start to (nearly) all of the late runs.
    assert!(
        runs[0].learner_share < 0.9 && runs[35].learner_share > 0.95,
        "share {} → {}",
        runs[0].learner_share,
        runs[35].learner_share
    );
}

#[test]
fn in_2b_lwpr4_following_the_sign_map_and_taught_by_the_reversal_aware_teacher_finishes_where_the_pid_cannot()
 {
    use labyrinth::eval::{EvalOptions, Scenario, evaluate};
    let options = EvalOptions {
        runs: 60,
        ..EvalOptions::for_scenario(Scenario::S2b, 60, 1)
    };
    assert_eq!(options.teacher.map(|t| t.runs), Some(40));
    let finished = |runs: &[labyrinth::runs::RunRecord]| {
        runs.iter()
            .filter(|r| r.score.outcome == Outcome::Finished)
            .count()
    };
    let pid = evaluate(Scenario::S2b, Default::default(), &options, None, &|_| {}).unwrap();
    // Every controller given the estimator's sign map, LWPR-4 and the PID beside it.
    let learner = labyrinth::control::Learner::new(labyrinth::control::Mapping::Lwpr4)
        .with_signs(labyrinth::control::Signs::SignMap);
    let policy = labyrinth::control::Policy::Learner(learner);
    let lwpr4 = evaluate(Scenario::S2b, policy, &options, None, &|_| {}).unwrap();
    // The teacher finishes (nearly all) its runs; then only the learner goes on finishing.
    let taught = pid.runs[..40]
        .iter()
        .filter(|r| r.score.outcome == Outcome::Finished)
        .count();
    assert!(taught >= 35, "the teacher finished {taught} of 40");
    assert!(finished(&pid.runs[40..]) == 0, "{:?}", pid.summary());
    // With one learner set-up (wide fields; the reversal taken out by the estimator's sign
    // map) the learner finishes few of its first runs after the teacher and most from about
    // the sixth on (`eval --scenario 2b --controller lwpr4 --runs 70 --seed 1 --board ideal`,
    // 2026-12-21: 2 of runs 41-46, then 24 of 24). The taught fine fields finished 6 of the
    // first six. That it finishes where the PID finishes none is what is asserted here.
    let late = &lwpr4.runs[50..];
    assert!(
        finished(late) >= 5,
        "{:?}",
        late.iter().map(|r| r.score).collect::<Vec<_>>()
    );
    assert!(lwpr4.runs[..40].iter().all(|r| r.learner_share == 0.0));
    // The learner plays most of each late run, the PID where its fields lack data (2026-12-21:
    // 0.73–0.99, mean 0.94).
    let shares: Vec<f64> = late.iter().map(|r| r.learner_share).collect();
    let mean = shares.iter().sum::<f64>() / shares.len() as f64;
    assert!(mean > 0.85 && shares.iter().all(|&s| s > 0.5), "{shares:?}");
}

#[test]
fn a_session_moves_to_another_level_and_plays_its_path() {
    use labyrinth::control::{Learner, Mapping};
    use labyrinth::learning::Learning;
    use labyrinth::runs::switch_level;
    use labyrinth::sim::SimBoard;
    let mut app = runs_app(
        &find_level("flat-sine").unwrap(),
        RunSetup {
            play: labyrinth::app::PlayConfig {
                policy: labyrinth::control::Policy::Learner(Learner::new(Mapping::Lwpr4)),
                ..Default::default()
            },
            ..RunSetup::default()
        },
    )
    .unwrap();
    app.step_ticks(2 * 8 * 50);
    assert!(!app.world().resource::<RunLog>().runs.is_empty());
    let maze = find_level("flat-maze-path").unwrap();
    switch_level(app.world_mut(), &maze).unwrap();
    assert_eq!(
        app.world().resource::<SimBoard>().0.level().name,
        "flat-maze-path"
    );
    assert!(app.world().resource::<RunLog>().runs.is_empty());
    let learner = app.world().resource::<Learning>().learner.as_ref().unwrap();
    assert_eq!(learner.models()[0].n_data(), 0, "the learner starts afresh");
    // The next run starts at the maze path's start and finishes along it.
    app.step_ticks(2);
    let ball = app.world().resource::<SimBoard>().0.ball().position;
    let d = (ball[0] - maze.start[0]).hypot(ball[1] - maze.start[1]);
    assert!(d < 0.01, "the ball is {d} m from the maze's start");
    app.step_ticks(30 * 50);
    let runs = &app.world().resource::<RunLog>().runs;
    assert!(!runs.is_empty());
    assert_eq!(
        runs[0].score.outcome,
        Outcome::Finished,
        "{:?}",
        runs[0].score
    );
    // The maze's route takes about 22 s; the sine path's 7 s would mean the old path.
    assert!(runs[0].score.duration_s > 15.0, "{:?}", runs[0].score);
}

#[test]
fn runs_are_scored_on_the_measured_positions() {
    use labyrinth::planning::{PathFollower, PathTracker, PlannerConfig};
    use labyrinth::record::{Header, RecordPlugin, Recorder, RecordingWriter, read_recording};
    use labyrinth::sim::SensingConfig;
    let level = find_level("flat-sine").unwrap();
    // 2 mm of sensing noise: the PID (through the Kalman filter) still follows the path, but
    // the measured positions scatter about the true ones.
    let mut app = runs_app(
        &level,
        RunSetup {
            sensing: SensingConfig {
                noise_sigma: 0.002,
                ..SensingConfig::default()
            },
            // The filter is told the noise, as `sysid` would have found it.
            model: {
                let mut model = labyrinth::estimation::EstimatorModel::default();
                model.tuning.measurement_sigma = 0.002;
                model
            },
            ..RunSetup::default()
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.csv");
    let header = Header::for_session(&level, "1", "sim", "pid");
    app.add_plugins(RecordPlugin::new(
        RecordingWriter::create(&path, &header, false).unwrap(),
    ));
    app.step_ticks(2 * 8 * 50);
    let run = app.world().resource::<RunLog>().runs[0].clone();
    assert_eq!(run.score.outcome, Outcome::Finished, "{:?}", run.score);
    let recorder = app.world_mut().remove_resource::<Recorder>().unwrap();
    recorder.writer.finish().unwrap();
    let rec = read_recording(&path).unwrap();

    let follower = PathFollower::for_level(&level, PlannerConfig::default());
    let dt = 1.0 / rec.header.loop_hz;
    // Ticks with their measurement, if any; each measurement placed on the path as the run
    // follows it.
    let rmsoe_mm = |points: &mut dyn Iterator<Item = Option<[f64; 2]>>| {
        let (mut sq, mut n) = (0.0, 0.0);
        let mut tracker = PathTracker::default();
        for p in points {
            tracker.advance(dt);
            if let Some(p) = p {
                sq += tracker
                    .locate(&follower, p, run.direction)
                    .deviation
                    .powi(2);
                n += 1.0;
            }
        }
        1e3 * (sq / n).sqrt()
    };
    let measured = rmsoe_mm(
        &mut rec
            .records
            .iter()
            .filter(|r| r.run == 0)
            .map(|r| r.measured),
    );
    assert_eq!(
        run.trajectory.len(),
        rec.records
            .iter()
            .filter(|r| r.run == 0 && r.measured.is_some())
            .count(),
        "the trajectory is the measured positions"
    );
    let truth = rmsoe_mm(&mut run.truth.iter().map(|p| Some([p[0] as f64, p[1] as f64])));
    eprintln!(
        "RMSOE scored {:.3} mm; of the recorded measurements {measured:.3} mm; of the true \
         positions {truth:.3} mm",
        run.score.rmsoe_mm
    );
    assert!(
        (run.score.rmsoe_mm - measured).abs() < 1e-9,
        "scored {} vs measured {measured}",
        run.score.rmsoe_mm
    );
    assert!(
        (run.score.rmsoe_mm - truth).abs() > 0.2,
        "the true positions score differently"
    );
}

/// RMSOE of runs `late` for the PID and for LWPR-4 in `scenario` on a shortened protocol, how
/// many of them each finished, and the learner's share of their commands.
fn pid_and_lwpr4(
    scenario: labyrinth::eval::Scenario,
    runs: usize,
    late: std::ops::Range<usize>,
) -> [(f64, usize, f64); 2] {
    use labyrinth::eval::{EvalOptions, evaluate};
    let options = EvalOptions::for_scenario(scenario, runs, 1);
    let score = |policy| {
        let e = evaluate(scenario, policy, &options, None, &|_| {}).unwrap();
        let late = &e.runs[late.clone()];
        let finished = late
            .iter()
            .filter(|r| r.score.outcome == Outcome::Finished)
            .count();
        let mean = late.iter().map(|r| r.score.rmsoe_mm).sum::<f64>() / late.len() as f64;
        let share = late.iter().map(|r| r.learner_share).sum::<f64>() / late.len() as f64;
        (mean, finished, share)
    };
    let pid = score(Default::default());
    let lwpr4 = score(labyrinth::control::Policy::Learner(
        labyrinth::control::Learner::new(labyrinth::control::Mapping::Lwpr4),
    ));
    eprintln!("{scenario:?}: PID {pid:?}, LWPR-4 {lwpr4:?} (RMSOE mm, finished, learner's share)");
    [pid, lwpr4]
}

/// On this short protocol of the ideal board what is asked is that LWPR-4 finishes and stays
/// near the PID (with the exploration of 2026-12-15 it ended above it, 1.94 against 1.84 mm).
#[test]
fn in_2a_lwpr4_finishes_every_late_run_near_the_pid() {
    let [pid, lwpr4] = pid_and_lwpr4(labyrinth::eval::Scenario::S2a, 40, 30..40);
    assert_eq!(lwpr4.1, 10, "LWPR-4 finishes the late runs");
    assert!(lwpr4.2 > 0.5, "the learner plays them: share {}", lwpr4.2);
    assert!(
        lwpr4.0 < 1.25 * pid.0,
        "LWPR-4 {} vs PID {}",
        lwpr4.0,
        pid.0
    );
}

#[test]
fn in_3_lwpr4_follows_the_maze_route_past_the_pid() {
    let [pid, lwpr4] = pid_and_lwpr4(labyrinth::eval::Scenario::S3, 12, 8..12);
    assert_eq!(lwpr4.1, 4, "LWPR-4 finishes the late runs");
    assert!(lwpr4.0 < pid.0, "LWPR-4 {} vs PID {}", lwpr4.0, pid.0);
}

/// The model-based baseline: an LQR per axis designed on the model identified on the realistic
/// board plays in the PID's place, finishes its runs, and is named as the actor.
#[test]
fn the_lqr_on_the_identified_model_follows_the_sine_path() {
    use labyrinth::control::LqrWeights;
    use labyrinth::estimation::plugin::Estimator;
    use labyrinth::signals::{Actor, ControlSignal};
    use labyrinth::sim::excitation::identify_board;
    use labyrinth::sim::{SensingConfig, SimConfig};
    let level = find_level("flat-sine").unwrap();
    let sim = SimConfig::realistic(1).for_level(&level);
    let model = identify_board(&level, sim.clone(), SensingConfig::realistic(9), 60.0, 9).unwrap();
    let mut app = runs_app(
        &level,
        RunSetup {
            sim,
            sensing: SensingConfig::realistic(1),
            model,
            play: labyrinth::app::PlayConfig {
                traditional: labyrinth::control::Traditional::Lqr(LqrWeights::default()),
                ..Default::default()
            },
            ..RunSetup::default()
        },
    )
    .unwrap();
    // The board has no reversal: the estimator's sign-tolerant pair must never lead with the
    // negated command (its false switches lost runs; docs/tuning.md#the-sign-tolerant-pair-everywhere).
    let mut negated_ticks = 0;
    for _ in 0..4 * 8 * 50 {
        app.step_ticks(1);
        let estimator = app.world().resource::<Estimator>();
        if let Some(axes) = &estimator.axes {
            negated_ticks += axes.iter().filter(|a| a.sign() < 0.0).count();
        }
    }
    assert_eq!(negated_ticks, 0, "ticks led by the negated command");
    assert_eq!(app.world().resource::<ControlSignal>().actor, Actor::Lqr);
    let log = app.world().resource::<RunLog>();
    assert!(log.runs.len() >= 4, "{} runs", log.runs.len());
    for (k, run) in log.runs.iter().take(4).enumerate() {
        assert_eq!(
            run.score.outcome,
            Outcome::Finished,
            "run {k}: {:?}",
            run.score
        );
        // Following it: within a ball's diameter of the path on average.
        assert!(run.score.rmsoe_mm < 12.0, "run {k}: {:?}", run.score);
    }
}

/// On a maze with holes every run goes from start to goal (a fall ends it, the next starts at
/// the start); on a flat board they alternate; the rules can say otherwise.
#[test]
fn runs_on_a_maze_go_forward_and_on_a_flat_board_alternate() {
    use labyrinth::runs::{Directions, RunRules};
    let directions_of = |name: &str, rules: RunRules| {
        let level = find_level(name).unwrap();
        let mut app = runs_app(
            &level,
            RunSetup {
                play: labyrinth::app::PlayConfig {
                    rules,
                    ..Default::default()
                },
                ..RunSetup::default()
            },
        )
        .unwrap();
        let mut ticks = 0;
        while app.world().resource::<RunLog>().runs.len() < 4 && ticks < 200 * 50 {
            app.step_ticks(50);
            ticks += 50;
        }
        let runs = &app.world().resource::<RunLog>().runs;
        assert!(runs.len() >= 4, "{name}: {} runs", runs.len());
        runs.iter().map(|r| r.direction).collect::<Vec<_>>()
    };
    let maze = directions_of("brio-easy", RunRules::default());
    assert!(maze.iter().all(|d| *d == Direction::Forward), "{maze:?}");
    let flat = directions_of("flat-sine", RunRules::default());
    assert!(flat.contains(&Direction::Reverse), "{flat:?}");
    let told = directions_of(
        "flat-sine",
        RunRules {
            directions: Some(Directions::Forward),
            ..RunRules::default()
        },
    );
    assert!(told.iter().all(|d| *d == Direction::Forward), "{told:?}");
}
