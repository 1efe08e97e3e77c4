//! Files mutated the way a bad disk, a text editor or a half-finished copy mutates them: numbers
//! replaced by NaN, infinities, huge values; spans deleted or duplicated. Every load gives a
//! value or an error — never a panic — and no loaded model holds a number that is not finite.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use labyrinth::StepTicks;
use labyrinth::control::{Learner, Mapping};
use labyrinth::estimation::EstimatorModel;
use labyrinth::level::{find_level, parse_level};
use labyrinth::record::{Header, RecordPlugin, Recorder, RecordingWriter, read_recording};
use labyrinth::rng::SplitMix64;
use labyrinth::runs::{RunSetup, runs_app};

const WEIRD: [&str; 7] = [
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "18446744073709551616",
    "-0",
];

/// Where the numbers of `text` are (byte ranges of maximal runs of number characters).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut k = 0;
    while k < b.len() {
        let starts = b[k].is_ascii_digit()
            && (k == 0 || !(b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_'));
        if starts {
            let s = k;
            while k < b.len() && (b[k].is_ascii_digit() || b".eE+-".contains(&b[k])) {
                k += 1;
            }
            out.push((s, k));
        } else {
            k += 1;
        }
    }
    out
}

/// One mutation of `text`, drawn from `rng`: a number replaced, or a span deleted or doubled.
fn mutate(text: &str, rng: &mut SplitMix64) -> String {
    let nums = numbers(text);
    let pick = |rng: &mut SplitMix64, n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    match pick(rng, 4) {
        0 | 1 if !nums.is_empty() => {
            let (s, e) = nums[pick(rng, nums.len())];
            let weird = WEIRD[pick(rng, WEIRD.len())];
            format!("{}{weird}{}", &text[..s], &text[e..])
        }
        2 => {
            let s = floor_char(text, pick(rng, text.len()));
            let e = floor_char(text, (s + 1 + pick(rng, 200)).min(text.len()));
            format!("{}{}", &text[..s], &text[e..])
        }
        _ => {
            let s = floor_char(text, pick(rng, text.len()));
            let e = floor_char(text, (s + 1 + pick(rng, 200)).min(text.len()));
            format!("{}{}", &text[..e], &text[s..])
        }
    }
}

fn floor_char(text: &str, mut k: usize) -> usize {
    while !text.is_char_boundary(k) {
        k -= 1;
    }
    k
}

/// Runs `load` on `mutations` mutants of `original` written to `path`; a panic fails the test
/// with the mutant. `check` sees every value that loaded.
fn mutants<T>(
    original: &str,
    path: &Path,
    mutations: usize,
    seed: u64,
    load: impl Fn(&Path) -> Result<T, String>,
    check: impl Fn(&T, &str),
) -> (usize, usize) {
    let mut rng = SplitMix64::new(seed);
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..mutations {
        let text = mutate(original, &mut rng);
        std::fs::write(path, &text).unwrap();
        match catch_unwind(AssertUnwindSafe(|| load(path))) {
            Ok(Ok(value)) => {
                check(&value, &text);
                loaded += 1;
            }
            Ok(Err(message)) => {
                assert!(
                    message.contains(&path.display().to_string()),
                    "the error names the file: {message}"
                );
                refused += 1;
            }
            Err(_) => panic!("loading panicked on:\n{text}"),
        }
    }
    (loaded, refused)
}

fn trained_learner() -> Learner {
    let mut learner = Learner::new(Mapping::Lwpr4);
    let mut rng = SplitMix64::new(3);
    for _ in 0..3000 {
        let v = [0.1 * (rng.u01() - 0.5), 0.1 * (rng.u01() - 0.5)];
        let p = [0.276 * rng.u01(), 0.231 * rng.u01()];
        let u = [0.05 * (rng.u01() - 0.5), 0.05 * (rng.u01() - 0.5)];
        let next = [v[0] + 0.14 * u[0], v[1] + 0.14 * u[1]];
        learner.learn(v, p, u, [false; 2], next).unwrap();
    }
    assert!(learner.receptive_fields() > 2);
    learner
}

#[test]
fn mutated_learner_models_load_or_are_refused_never_with_a_non_finite_number() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.ron");
    trained_learner().save(&good).unwrap();
    let original = std::fs::read_to_string(&good).unwrap();
    let path = dir.path().join("mutant.ron");
    let (loaded, refused) = mutants(
        &original,
        &path,
        300,
        11,
        |p| Learner::load(p, Mapping::Lwpr4).map_err(|e| format!("{e:#}")),
        |learner, text| {
            let saved = dir.path().join("resaved.ron");
            learner.save(&saved).unwrap();
            let resaved = std::fs::read_to_string(&saved).unwrap();
            assert!(
                !resaved.contains("NaN") && !resaved.contains("inf"),
                "a loaded model holds a non-finite number; the mutant:\n{text}"
            );
            for v in [0.0, 0.05] {
                let c = learner.command([v, 0.0], [0.1, 0.1], [0.02, 0.0], [false; 2]);
                assert!(c.iter().flatten().all(|u| u.is_finite()));
            }
        },
    );
    eprintln!("learner mutants: {loaded} loaded, {refused} refused");
    assert!(
        refused > 100 && loaded > 10,
        "{loaded} loaded, {refused} refused"
    );
    // Every NaN or infinity in a number the model holds is refused, naming the field.
    let mut rng = SplitMix64::new(5);
    let nums = numbers(&original);
    let mut named = 0;
    for _ in 0..60 {
        let (s, e) = nums[(rng.next_u64() % nums.len() as u64) as usize];
        let text = format!("{}NaN{}", &original[..s], &original[e..]);
        std::fs::write(&path, &text).unwrap();
        let err = Learner::load(&path, Mapping::Lwpr4).expect_err("NaN is refused");
        let message = format!("{err:#}");
        assert!(message.contains("mutant.ron"), "{message}");
        // An integer field refuses NaN as a syntax error (file:line:column); a float field
        // by its name.
        if message.contains("not a finite number") {
            named += 1;
        } else {
            assert!(message.contains("mutant.ron:"), "{message}");
        }
    }
    assert!(named > 30, "{named} of 60 named the field");
}

#[test]
fn mutated_estimators_levels_and_recordings_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mutant");
    // An estimator file.
    let (loaded, refused) = mutants(
        &EstimatorModel::default().to_ron(),
        &path,
        200,
        21,
        |p| EstimatorModel::load(p).map_err(|e| format!("{e:#}")),
        |m, text| {
            for axis in [m.outer, m.inner] {
                assert!(axis.is_valid(), "{text}");
            }
            assert!(m.tuning.measurement_sigma.is_finite(), "{text}");
        },
    );
    eprintln!("estimator mutants: {loaded} loaded, {refused} refused");
    // Every level.
    for name in [
        "flat-sine",
        "flat-maze-path",
        "brio-easy",
        "brio-medium",
        "brio-hard",
    ] {
        let source = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("levels")
                .join(format!("{name}.ron")),
        )
        .unwrap();
        let (loaded, refused) = mutants(
            &source,
            &path,
            60,
            31,
            |p| {
                let text = std::fs::read_to_string(p).unwrap();
                parse_level(&text, &p.display().to_string()).map_err(|e| e.to_string())
            },
            |_, _| {},
        );
        eprintln!("{name} mutants: {loaded} loaded, {refused} refused");
    }
    // A recording of a short session.
    let level = find_level("flat-sine").unwrap();
    let mut app = runs_app(&level, RunSetup::default()).unwrap();
    let rec = dir.path().join("session.csv");
    let header = Header::for_session(&level, "1", "sim", "pid");
    app.add_plugins(RecordPlugin::new(
        RecordingWriter::create(&rec, &header, false).unwrap(),
    ));
    app.step_ticks(400);
    let recorder = app.world_mut().remove_resource::<Recorder>().unwrap();
    recorder.writer.finish().unwrap();
    let original = std::fs::read_to_string(&rec).unwrap();
    let (loaded, refused) = mutants(
        &original,
        &path,
        150,
        41,
        |p| read_recording(p).map_err(|e| format!("{}: {e}", p.display())),
        |r, text| {
            assert!(r.records.iter().all(|row| row.is_finite()), "{text}");
        },
    );
    eprintln!("recording mutants: {loaded} loaded, {refused} refused");
    assert!(loaded > 100, "most mutants lose a row, not the file");
}

#[test]
fn the_command_line_refuses_a_learner_with_a_nan_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.ron");
    trained_learner().save(&good).unwrap();
    let original = std::fs::read_to_string(&good).unwrap();
    // A NaN in a receptive field's SXresYres, as a bad disk might leave it.
    let at = original
        .find("sxres_yres: [")
        .expect("a field with SXresYres");
    let start = at + "sxres_yres: [".len();
    let end = start + original[start..].find([',', ']']).unwrap();
    let bad = dir.path().join("bad.ron");
    std::fs::write(
        &bad,
        format!("{}-inf{}", &original[..start], &original[end..]),
    )
    .unwrap();
    let estimator = dir.path().join("est.ron");
    std::fs::write(&estimator, EstimatorModel::default().to_ron()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args([
            "train",
            "--controller",
            "lwpr4",
            "--runs",
            "1",
            "--board",
            "ideal",
        ])
        .arg("--model")
        .arg(&estimator)
        .arg("--load-model")
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("bad.ron") && stderr.contains("SXresYres") && stderr.contains("-inf"),
        "{stderr}"
    );
}

#[test]
fn a_save_that_fails_halfway_leaves_the_previous_model_loadable() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("learner.ron");
    let old = trained_learner();
    old.save(&path).unwrap();
    // The next save dies halfway (a full disk, a crash): half the new text, then an error.
    let newer = Learner::new(Mapping::Lwpr4);
    let staged = dir.path().join("staged.ron");
    newer.save(&staged).unwrap();
    let text = std::fs::read_to_string(&staged).unwrap();
    let failed = labyrinth::ron_file::write_atomic_with(&path, |f| {
        f.write_all(&text.as_bytes()[..text.len() / 2])?;
        Err(std::io::Error::other("no space left on device"))
    });
    assert!(failed.is_err());
    let back = Learner::load(&path, Mapping::Lwpr4).expect("the previous model still loads");
    assert_eq!(back.receptive_fields(), old.receptive_fields());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]

    #[test]
    fn the_parsers_never_panic_on_arbitrary_text(text in "\\PC{0,400}") {
        let _ = parse_level(&text, "any.ron");
        let _ = labyrinth::table::parse_table(&text, "any.csv");
        let _ = labyrinth::record::parse_recording("any.csv", text.as_bytes());
        let _ = labyrinth::learning::lwpr::Lwpr::from_ron(&text);
    }
}

#[test]
fn the_program_never_panics_on_mutated_files() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.ron");
    trained_learner().save(&good).unwrap();
    let learner = std::fs::read_to_string(&good).unwrap();
    let level =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("levels/brio-easy.ron"))
            .unwrap();
    let estimator = dir.path().join("est.ron");
    std::fs::write(&estimator, EstimatorModel::default().to_ron()).unwrap();
    let mut rng = SplitMix64::new(77);
    let run = |args: &[&std::ffi::OsStr]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_labyrinth"))
            .args(args)
            .output()
            .unwrap();
        // 101 is Rust's exit code for a panic.
        assert_ne!(
            out.status.code(),
            Some(101),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.status.code()
    };
    let mutant = dir.path().join("mutant.ron");
    for _ in 0..8 {
        std::fs::write(&mutant, mutate(&learner, &mut rng)).unwrap();
        run(&[
            "train".as_ref(),
            "--controller".as_ref(),
            "lwpr4".as_ref(),
            "--runs".as_ref(),
            "1".as_ref(),
            "--model".as_ref(),
            estimator.as_os_str(),
            "--load-model".as_ref(),
            mutant.as_os_str(),
        ]);
    }
    for _ in 0..20 {
        std::fs::write(&mutant, mutate(&level, &mut rng)).unwrap();
        let code = run(&["levels".as_ref(), "check".as_ref(), mutant.as_os_str()]);
        assert!(matches!(code, Some(0 | 1)), "levels check exits 0 or 1");
    }
}
