//! `labyrinth levels` and `labyrinth levels check` as a user runs them.

use std::ffi::OsStr;

mod common;

#[test]
fn lists_every_level_with_a_summary() {
    let out = common::command().arg("levels").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for name in [
        "brio-easy",
        "brio-medium",
        "brio-hard",
        "flat-sine",
        "flat-maze-path",
    ] {
        let line = text
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("{name} missing: {text}"));
        assert!(line.contains("holes") && line.contains("path"), "{line}");
    }
}

#[test]
fn check_accepts_the_shipped_levels() {
    let out = common::command()
        .args(["levels", "check"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn check_rejects_a_broken_copy_and_names_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let source =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/levels/brio-easy.ron"))
            .unwrap();
    let broken = source.replacen("start: (0.1405, 0.222)", "start: (0.0315, 0.1865)", 1);
    assert_ne!(source, broken);
    let path = dir.path().join("broken.ron");
    std::fs::write(&path, broken).unwrap();
    let good = concat!(env!("CARGO_MANIFEST_DIR"), "/levels/flat-sine.ron");
    let out = common::command()
        .args(["levels", "check", good])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("broken.ron:") && text.contains("start: lies inside hole 0"),
        "{text}"
    );
}

/// `--levels-dir` is global: a simulating command finds a level by name in that folder (it used
/// to be read by `levels` alone).
#[test]
fn levels_dir_is_where_every_command_finds_levels_by_name() {
    let dir = std::env::temp_dir().join(format!("labyrinth-levels-dir-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let source = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("levels/flat-sine.ron"),
    )
    .unwrap();
    let renamed = source.replace("name: \"flat-sine\"", "name: \"my-board\"");
    std::fs::write(dir.join("my-board.ron"), renamed).unwrap();
    let run = |args: &[&str]| common::command().args(args).output().unwrap();
    let bench = ["sim", "bench", "--level", "my-board", "--seconds", "0.2"];
    let found = run(&[&["--levels-dir", dir.to_str().unwrap()][..], &bench[..]].concat());
    assert!(
        found.status.success(),
        "{}",
        String::from_utf8_lossy(&found.stderr)
    );
    let without = run(&bench);
    assert!(!without.status.success(), "my-board exists only in {dir:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A level a user writes with a perturbation passes `levels check` and is played by `train`
/// with it: the flat sine board with the outer servo reversed in the bottom half (scenario
/// 2b's rule) ends the sign-blind PID's runs, which finish on the same file without it.
#[test]
fn a_level_file_with_a_perturbation_runs_through_train() {
    let dir = tempfile::tempdir().unwrap();
    let source =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/levels/flat-sine.ron"))
            .unwrap();
    let write = |name: &str, perturbations: &str| {
        let text = source
            .replacen("name: \"flat-sine\"", &format!("name: \"{name}\""), 1)
            .replacen(
                "    surface: (0.276, 0.231),\n",
                &format!("    surface: (0.276, 0.231),\n    perturbations: [{perturbations}],\n"),
                1,
            );
        assert!(text.contains("perturbations:") && text.contains(name));
        let path = dir.path().join(format!("{name}.ron"));
        std::fs::write(&path, text).unwrap();
        path
    };
    write("plain", "");
    let reversed = write(
        "reversed",
        "(axis: Outer, region: (min: (0.0, 0.0), max: (0.276, 0.1155)), effect: Reversal)",
    );
    common::labyrinth_ok([
        OsStr::new("levels"),
        OsStr::new("check"),
        reversed.as_os_str(),
    ]);
    let finished = |name: &str| {
        let levels_dir = [OsStr::new("--levels-dir"), dir.path().as_os_str()];
        let train = [
            "train",
            "--level",
            name,
            "--controller",
            "pid",
            "--runs",
            "2",
        ];
        let text = common::labyrinth_ok(levels_dir.into_iter().chain(train.map(OsStr::new)));
        let runs = common::finished_runs(&text);
        assert_eq!(runs.len(), 2, "{text}");
        runs.into_iter().filter(|f| *f).count()
    };
    assert_eq!(finished("plain"), 2);
    assert_eq!(finished("reversed"), 0);
}
