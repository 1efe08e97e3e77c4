//! The learner's unit tests.

use super::*;

/// Fine fields acting on LWPR's confidence (a learner saved with that set-up).
fn fine_by_activation() -> LearnerConfig {
    LearnerConfig {
        position_scale: [0.1, 0.03],
        support: Support::Activation,
        ..LearnerConfig::default()
    }
}

/// Teaches `learner` `ticks` examples of a command sent as half the velocity's change, over
/// smooth velocities and a ball within `spread` metres of (0.1, 0.1), the estimator having found
/// the axes `negated`.
fn teach_half_the_change(learner: &mut Learner, ticks: usize, spread: f64, negated: [bool; 2]) {
    for k in 0..ticks {
        let t = k as f64 * 0.01;
        let v = [0.05 * t.sin(), 0.04 * (1.3 * t).cos()];
        let dv = [0.03 * (0.7 * t).sin(), 0.02 * (0.9 * t).cos()];
        let next = [v[0] + dv[0], v[1] + dv[1]];
        let p = [
            0.1 + spread * (0.3 * t).sin(),
            0.1 + spread * (0.2 * t).cos(),
        ];
        let u = [0.5 * dv[0], 0.5 * dv[1]];
        learner.learn(v, p, u, negated, next).unwrap();
    }
}

/// Where no field covers the query, a learner acting on LWPR's confidence holds the axis
/// level (Some(0)), one acting on the data rule leaves it to the PID (None).
#[test]
fn uncovered_queries_are_held_level_or_left_to_the_pid_by_the_support_rule() {
    let query = ([0.02, -0.01], [0.1, 0.1], [0.03, 0.0]);
    let by_activation = Learner::with_config(Mapping::Lwpr4, fine_by_activation());
    assert_eq!(
        by_activation.command(query.0, query.1, query.2, [false; 2]),
        [Some(0.0); 2]
    );
    let fresh = Learner::new(Mapping::Lwpr4);
    assert_eq!(
        fresh.command(query.0, query.1, query.2, [false; 2]),
        [None; 2]
    );
}

/// Beyond the confident fields' reach, a learner acting on LWPR's confidence answers with
/// the weakly activated fields (the learned command, not level) as long as any reaches
/// [`UNCOVERED_CUTOFF`].
#[test]
fn a_learner_on_lwprs_confidence_asks_weak_fields_beyond_the_confident_ones() {
    let mut learner = Learner::with_config(Mapping::Lwpr4, fine_by_activation());
    teach_half_the_change(&mut learner, 4000, 0.002, [false; 2]);
    let (v, wanted) = ([0.01, 0.0], [0.03, 0.01]);
    let weakly_covered = (1..200).map(|k| [0.1, 0.1 + 0.001 * k as f64]).find(|&p| {
        let x = learner.input(0, v, p, wanted);
        let model = &learner.models()[0];
        model.predict_covered(&x, CONFIDENT).unwrap()[0].is_none()
            && model.predict_covered(&x, UNCOVERED_CUTOFF).unwrap()[0].is_some()
    });
    let p = weakly_covered.expect("a query beyond the confident fields but near weak ones");
    let x = learner.input(0, v, p, wanted);
    let weak = learner.models()[0]
        .predict_covered(&x, UNCOVERED_CUTOFF)
        .unwrap()[0];
    let command = learner.command(v, p, wanted, [false; 2])[0];
    assert_eq!(command, weak);
    assert!(command.is_some_and(|u| u != 0.0), "{command:?}");
}

/// On the path the learner is asked for the planner's velocity; off it, for that plus a
/// velocity back toward the path in proportion to the distance.
#[test]
fn the_wanted_velocity_pulls_back_to_the_path() {
    let desired = [0.06, 0.0];
    let config = LearnerConfig::default();
    let wanted = |position| config.wanted_velocity(desired, [0.1, 0.1], position);
    assert_eq!(wanted([0.1, 0.1]), desired);
    let off = wanted([0.1, 0.102]);
    assert!((off[0] - 0.06).abs() < 1e-12);
    assert!((off[1] + PATH_PULL * 0.002).abs() < 1e-12 && off[1] < 0.0);
    // The protocol's pull is the one used.
    let stronger = LearnerConfig {
        path_pull: 2.0 * PATH_PULL,
        ..config
    };
    let pulled = stronger.wanted_velocity(desired, [0.1, 0.1], [0.1, 0.102]);
    assert!((pulled[1] - 2.0 * off[1]).abs() < 1e-12);
}

/// A learner's set-up with a value no learner can use is named by its entry.
#[test]
fn a_bad_learner_setting_is_named() {
    assert!(LearnerConfig::default().check().is_ok());
    let bad = LearnerConfig {
        confident: 1.5,
        ..LearnerConfig::default()
    };
    assert!(bad.check().unwrap_err().starts_with("confident is 1.5"));
    let bad = LearnerConfig {
        horizon_ticks: 0,
        ..LearnerConfig::default()
    };
    assert!(bad.check().unwrap_err().starts_with("horizon_ticks is 0"));
}

#[test]
fn a_saved_learner_loads_back_and_commands_the_same() {
    let mut learner = Learner::new(Mapping::Lwpr4);
    for k in 0..3000 {
        let t = k as f64 * 0.01;
        let v = [0.05 * t.sin(), 0.04 * t.cos()];
        let p = [0.1 + 0.05 * (0.3 * t).sin(), 0.1];
        let next = [v[0] * 1.1 + 0.001, v[1] * 0.9];
        learner
            .learn(v, p, [next[0] - v[0], next[1] - v[1]], [false; 2], next)
            .unwrap();
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.ron");
    learner.save(&path).unwrap();
    let back = Learner::load(&path, Mapping::Lwpr4).unwrap();
    let query = ([0.02, 0.01], [0.12, 0.1], [0.03, 0.0]);
    assert_eq!(
        learner.command(query.0, query.1, query.2, [false; 2]),
        back.command(query.0, query.1, query.2, [false; 2])
    );
    assert_eq!(learner.receptive_fields(), back.receptive_fields());
    let err = Learner::load(&path, Mapping::Lwpr2)
        .unwrap_err()
        .to_string();
    assert!(err.contains("Lwpr4"), "{err}");
}

/// A version 2 LWPR-2 file learned commands signed by the sign map, so it is refused; a
/// version 2 LWPR-4 file means what a version 3 one does and loads.
#[test]
fn version_2_files_load_for_lwpr4_only() {
    let dir = tempfile::tempdir().unwrap();
    for mapping in [Mapping::Lwpr2, Mapping::Lwpr4] {
        let mut learner = Learner::new(mapping);
        teach_half_the_change(&mut learner, 500, 0.02, [false; 2]);
        let path = dir.path().join(format!("{mapping:?}.ron"));
        learner.save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let old = text.replacen("version: 3", "version: 2", 1);
        assert_ne!(old, text, "the file names its version");
        std::fs::write(&path, old).unwrap();
        match (mapping, Learner::load(&path, mapping)) {
            (Mapping::Lwpr2, Err(e)) => assert!(e.to_string().contains("sign map"), "{e}"),
            (Mapping::Lwpr2, Ok(_)) => panic!("an old LWPR-2 file loaded"),
            (Mapping::Lwpr4, loaded) => assert!(loaded.is_ok(), "{:?}", loaded.err()),
        }
    }
}

/// A learner following the sign map learns and gives each command with the sign the estimator
/// found where the ball is; one that does not learns and gives commands as sent whatever the
/// estimator found. Either mapping may do either.
#[test]
fn a_learner_follows_the_estimators_sign_when_its_signs_say_so() {
    for mapping in [Mapping::Lwpr2, Mapping::Lwpr4] {
        for signs in [Signs::Paper, Signs::SignMap] {
            let mut learner = Learner::new(mapping).with_signs(signs);
            // Sent as half the change on a board found reversed on the outer axis.
            teach_half_the_change(&mut learner, 3000, 0.01, [true, false]);
            let (v, p, wanted) = ([0.01, 0.0], [0.1, 0.1], [0.03, 0.01]);
            let there = learner.command(v, p, wanted, [true, false]);
            let elsewhere = learner.command(v, p, wanted, [false; 2]);
            let (there, elsewhere) = (there[0].unwrap(), elsewhere[0].unwrap());
            // Where found reversed, both give what was sent there: about 0.5 × 0.02.
            assert!((there - 0.01).abs() < 0.003, "{mapping:?}: {there}");
            match signs {
                Signs::Paper => assert_eq!(elsewhere, there),
                Signs::SignMap => assert_eq!(elsewhere, -there),
            }
        }
    }
}

/// A learner keeps in its file whether it learned following the sign map; a file from before
/// every controller could choose says what the mapping did then (LWPR-4 followed the map).
#[test]
fn a_learners_file_keeps_its_signs_and_an_older_one_says_what_its_mapping_did() {
    let dir = tempfile::tempdir().unwrap();
    for mapping in [Mapping::Lwpr2, Mapping::Lwpr4] {
        let path = dir.path().join(format!("{mapping:?}.ron"));
        for signs in [Signs::Paper, Signs::SignMap] {
            let mut learner = Learner::new(mapping).with_signs(signs);
            teach_half_the_change(&mut learner, 200, 0.02, [false; 2]);
            learner.save(&path).unwrap();
            assert_eq!(Learner::load(&path, mapping).unwrap().signs, signs);
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let older: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("signs:"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_ne!(older, text, "the file names its signs");
        std::fs::write(&path, older).unwrap();
        let then = match mapping {
            Mapping::Lwpr2 => Signs::Paper,
            Mapping::Lwpr4 => Signs::SignMap,
        };
        assert_eq!(Learner::load(&path, mapping).unwrap().signs, then);
    }
}
