//! `labyrinth lwpr train` / `predict` on a user's CSV file.

use std::process::Command;

use labyrinth::learning::lwpr::tasks::{self, SplitMix64};

fn labyrinth() -> Command {
    Command::new(env!("CARGO_BIN_EXE_labyrinth"))
}

fn write_cross_csv(path: &std::path::Path, n: usize, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let mut text = String::from("x1,x2,y\n");
    for _ in 0..n {
        let (x, y) = tasks::cross_sample(&mut rng);
        text.push_str(&format!("{},{},{}\n", x[0], x[1], y));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn train_then_predict() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("cross.csv");
    let model = dir.path().join("cross.lwpr");
    write_cross_csv(&data, 500, 1);
    let out = labyrinth()
        .args([
            "lwpr",
            "train",
            "--inputs",
            "2",
            "--epochs",
            "20",
            "--shuffle-seed",
            "1",
        ])
        .args([
            "--set",
            "init_D=25",
            "--set",
            "init_alpha=250",
            "--set",
            "w_gen=0.2",
            "--set",
            "diag_only=0",
            "--set",
            "meta=1",
        ])
        .arg("--data")
        .arg(&data)
        .arg("--save")
        .arg(&model)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = text.lines().find(|l| l.contains("training nMSE")).unwrap();
    let nmse: f64 = line
        .split("nMSE ")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let rfs: usize = line
        .split(", ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(nmse < 0.2, "{line}");
    assert!((25..60).contains(&rfs), "{line}");

    let query = dir.path().join("query.csv");
    std::fs::write(&query, "0,0\n0.5,-0.5\n-1,1\n").unwrap();
    let out = labyrinth()
        .args(["lwpr", "predict", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&query)
        .output()
        .unwrap();
    assert!(out.status.success());
    let lines: Vec<f64> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert!(
        (lines[0] - 1.25).abs() < 0.2,
        "f(0,0) = 1.25, predicted {}",
        lines[0]
    );

    // The model is not overwritten silently.
    let out = labyrinth()
        .args(["lwpr", "train", "--inputs", "2"])
        .arg("--data")
        .arg(&data)
        .arg("--save")
        .arg(&model)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
}

#[test]
fn bad_rows_are_reported_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("bad.csv");
    std::fs::write(&data, "x,y\n0.1,0.2\n0.3,oops\n").unwrap();
    let out = labyrinth()
        .args(["lwpr", "train", "--inputs", "1"])
        .arg("--data")
        .arg(&data)
        .arg("--save")
        .arg(dir.path().join("m"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:3: column 2: \"oops\""), "{err}");
    let out = labyrinth()
        .args(["lwpr", "train", "--inputs", "1", "--set", "w_gen=7"])
        .arg("--data")
        .arg(dir.path().join("none.csv"))
        .arg("--save")
        .arg(dir.path().join("m"))
        .output()
        .unwrap();
    assert!(!out.status.success());
}
