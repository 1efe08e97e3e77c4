//! `labyrinth vision render` then `labyrinth vision run`, as a user runs them.

mod common;

use std::process::Command;

#[test]
fn render_then_run_scores_the_detections() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().expect("a UTF-8 temp path").to_string();
    let truth = format!("{out_dir}/truth.csv");
    common::labyrinth_ok([
        "vision",
        "render",
        "--level",
        "brio-medium",
        "--frames",
        "40",
        "--seed",
        "2",
        "--out",
        out_dir.as_str(),
    ]);
    assert!(dir.path().join("frame_00039.png").exists() && dir.path().join("truth.csv").exists());
    let text = common::labyrinth_ok([
        "vision",
        "run",
        "--frames",
        out_dir.as_str(),
        "--truth",
        truth.as_str(),
    ]);
    assert!(text.starts_with("frame,x_m,y_m,confidence,markers_seen,homography_age\n"));
    assert_eq!(
        text.lines()
            .filter(|l| l.chars().next().is_some_and(|c| c.is_ascii_digit()))
            .count(),
        40
    );
    let value = |key: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("no {key} in {text}"));
        line[key.len()..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(value("# detection rate: ") >= 99.0, "{text}");
    assert!(value("# RMS error: ") < 0.5, "{text}");
    assert_eq!(value("# false detections: "), 0.0);
    // The time per frame is printed for information; `cargo bench --bench vision` measures it.
}

#[test]
fn run_without_frames_or_level_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args(["vision", "run", "--frames"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--level"));
}
