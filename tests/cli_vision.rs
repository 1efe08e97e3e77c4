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
    // The camera calibrated as a user calibrates a webcam: checkerboard pictures, then
    // `calibrate camera`.
    let boards = dir.path().join("checkerboard");
    let boards = boards.to_str().unwrap();
    common::labyrinth_ok(["vision", "render", "--checkerboard", "--out", boards]);
    let calibration = format!("{out_dir}/my-camera.ron");
    let said = common::labyrinth_ok([
        "calibrate",
        "camera",
        "--frames",
        boards,
        "--out",
        calibration.as_str(),
    ]);
    assert!(said.contains("reprojection error"), "{said}");
    let text = common::labyrinth_ok([
        "vision",
        "run",
        "--frames",
        out_dir.as_str(),
        "--truth",
        truth.as_str(),
        "--camera",
        calibration.as_str(),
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

/// The number after `key` in the calibration file (`key: value,`).
fn ron_number(text: &str, key: &str) -> f64 {
    let at = text
        .find(&format!("{key}:"))
        .unwrap_or_else(|| panic!("no {key} in {text}"));
    text[at + key.len() + 1..]
        .trim_start()
        .split(|c: char| c == ',' || c.is_whitespace())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn calibration_recovers_the_renderers_focal_length_and_distortion() {
    let dir = tempfile::tempdir().unwrap();
    let boards = dir.path().to_str().unwrap();
    common::labyrinth_ok([
        "vision",
        "render",
        "--checkerboard",
        "--seed",
        "4",
        "--out",
        boards,
    ]);
    let out = dir.path().join("calibration.ron");
    common::labyrinth_ok([
        "calibrate",
        "camera",
        "--frames",
        boards,
        "--out",
        out.to_str().unwrap(),
    ]);
    // What rendered the views (the pipeline never reads this), against what was found.
    let truth = std::fs::read_to_string(dir.path().join("camera.ron")).unwrap();
    let found = std::fs::read_to_string(&out).unwrap();
    let (f, f_true) = (ron_number(&found, "fx"), ron_number(&truth, "fx"));
    let (k1, k1_true) = (ron_number(&found, "k1"), ron_number(&truth, "k1"));
    assert!(
        (f - f_true).abs() < 0.01 * f_true,
        "fx {f} against {f_true}"
    );
    assert!(
        (k1 - k1_true).abs() < 0.1 * k1_true.abs(),
        "k1 {k1} against {k1_true}"
    );
}

#[test]
fn calibrating_a_folder_without_a_checkerboard_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().to_str().unwrap();
    common::labyrinth_ok(["vision", "render", "--frames", "3", "--out", frames]);
    let out = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args(["calibrate", "camera", "--frames", frames, "--out"])
        .arg(dir.path().join("c.ron"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("usable views"), "{err}");
    assert!(!dir.path().join("c.ron").exists());
}

/// A photo of a board marked in the builder's own colours: `vision locate` finds its four
/// markers (and prints the homography) once the configuration names their hues, and says it
/// found fewer without.
#[cfg(feature = "servo")]
#[test]
fn locate_finds_markers_of_the_colours_the_configuration_names() {
    use labyrinth::camera::SyntheticConfig;
    use labyrinth::hardware::HardwareConfig;
    use labyrinth::vision::MarkerColours;

    let dir = tempfile::tempdir().unwrap();
    let camera = SyntheticConfig {
        marker_colours: [
            [210, 40, 200],
            [40, 200, 210],
            [235, 130, 30],
            [120, 60, 220],
        ],
        ..SyntheticConfig::default()
    };
    let photo = photo(dir.path(), "brio-easy", camera);
    let standard = locate("brio-easy", &photo, &dir.path().join("none.ron"));
    assert!(!standard.status.success());
    let mut config = HardwareConfig::default();
    config.vision.markers = MarkerColours::Hues {
        hues_deg: [303.0, 183.0, 27.0, 263.0],
        tolerance_deg: 20.0,
        min_saturation: 0.5,
        min_value: 100.0,
    };
    let path = dir.path().join("hardware.ron");
    config.save(&path).unwrap();
    let out = locate("brio-easy", &photo, &path);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert_eq!(text.matches(": Seen at (").count(), 4, "{text}");
    assert!(
        text.contains("homography, board metres to image pixels:"),
        "{text}"
    );
}

/// `calibrate markers` finds the builder's colours in a webcam's photo and saves them; then
/// `vision locate` with that configuration finds all four markers. An existing config keeps its
/// other settings.
#[cfg(feature = "servo")]
#[test]
fn calibrate_markers_finds_the_colours_that_locate_then_uses() {
    use labyrinth::camera::{SyntheticConfig, WebcamPreset};
    use labyrinth::hardware::HardwareConfig;
    use labyrinth::vision::MarkerColours;

    let dir = tempfile::tempdir().unwrap();
    let camera = SyntheticConfig {
        // Pink, teal, lime and lavender: paints a builder might have.
        marker_colours: [
            [210, 70, 150],
            [50, 170, 160],
            [150, 200, 40],
            [140, 80, 210],
        ],
        ..SyntheticConfig::webcam(WebcamPreset::Vga60, 11)
    };
    let photo = photo(dir.path(), "brio-medium", camera);
    let path = dir.path().join("hardware.ron");
    let before = HardwareConfig {
        lost_ball_s: 0.7,
        ..HardwareConfig::default()
    };
    before.save(&path).unwrap();
    let out = common::command()
        .args(["calibrate", "markers", "--level", "brio-medium", "--image"])
        .arg(&photo)
        .arg("--config")
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("finds all 4 markers"), "{text}");
    let (after, _) = HardwareConfig::load(&path).unwrap();
    assert!(matches!(after.vision.markers, MarkerColours::Hues { .. }));
    assert_eq!(after.lost_ball_s, 0.7);
    let out = locate("brio-medium", &photo, &path);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert_eq!(text.matches(": Seen at (").count(), 4, "{text}");
}

/// `level`'s board as `camera` photographs it, saved in `dir`.
#[cfg(feature = "servo")]
fn photo(
    dir: &std::path::Path,
    level: &str,
    camera: labyrinth::camera::SyntheticConfig,
) -> std::path::PathBuf {
    use labyrinth::camera::{BoardView, SyntheticCamera};
    let level = labyrinth::level::find_level(level).unwrap();
    let path = dir.join("photo.png");
    SyntheticCamera::new(&level, camera)
        .render(&BoardView::empty())
        .save_png(&path)
        .unwrap();
    path
}

/// `labyrinth vision locate` on `photo` of `level` with the configuration at `config`.
#[cfg(feature = "servo")]
fn locate(level: &str, photo: &std::path::Path, config: &std::path::Path) -> std::process::Output {
    common::command()
        .args(["vision", "locate", "--level", level, "--image"])
        .arg(photo)
        .arg("--config")
        .arg(config)
        .output()
        .unwrap()
}
