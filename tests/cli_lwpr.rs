//! `labyrinth lwpr train` / `predict` on a user's CSV file.

mod common;

use labyrinth::learning::lwpr::tasks::{self, SplitMix64};

fn write_cross_csv(path: &std::path::Path, n: usize, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let mut text = String::from("x1,x2,y\n");
    for _ in 0..n {
        let (x, y) = tasks::cross_sample(&mut rng);
        text.push_str(&format!("{},{},{}\n", x[0], x[1], y));
    }
    std::fs::write(path, text).unwrap();
}

const REFERENCE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/lwpr/cross");

/// The reference's `cross` training sequence (its 20 shuffled epochs in order) as a CSV file.
fn write_reference_sequence(path: &std::path::Path) {
    use std::io::BufRead;
    let train: Vec<String> = std::fs::read_to_string(format!("{REFERENCE}/train.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split_once(',').unwrap().1.to_string())
        .collect();
    let trace = std::fs::File::open(format!("{REFERENCE}/trace.csv.gz")).unwrap();
    let mut text = String::from("x1,x2,y\n");
    for line in std::io::BufReader::new(flate2::read::GzDecoder::new(trace)).lines() {
        let index: usize = line.unwrap().split(',').nth(2).unwrap().parse().unwrap();
        text.push_str(&train[index]);
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn train_then_predict_gives_the_reference_model() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("cross.csv");
    let model = dir.path().join("cross.lwpr");
    write_reference_sequence(&data);
    // The reference's task through the command line: one pass over its update sequence, with
    // its parameters, must end in its model.
    let out = common::command()
        .args(["lwpr", "train", "--inputs", "2", "--epochs", "1"])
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
    let rfs: usize = line
        .split(", ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(rfs, 40, "the reference ends with 40 fields: {line}");

    // The test grid with its targets: every prediction and the nMSE are the reference's.
    let reference: Vec<Vec<f64>> = std::fs::read_to_string(format!("{REFERENCE}/test_pred.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let grid = dir.path().join("grid.csv");
    let rows: Vec<String> = reference
        .iter()
        .map(|r| format!("{},{},{}", r[0], r[1], r[2]))
        .collect();
    std::fs::write(&grid, rows.join("\n")).unwrap();
    let out = common::command()
        .args(["lwpr", "predict", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&grid)
        .output()
        .unwrap();
    assert!(out.status.success());
    let predictions: Vec<f64> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(predictions.len(), reference.len());
    for (p, r) in predictions.iter().zip(&reference) {
        assert!(
            (p - r[3]).abs() <= 1e-9 * r[3].abs().max(1.0),
            "at ({}, {}): {p} vs the reference's {}",
            r[0],
            r[1],
            r[3]
        );
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    let nmse: f64 = stderr
        .split("nMSE ")
        .nth(1)
        .unwrap_or_else(|| panic!("no nMSE in {stderr}"))
        .trim()
        .parse()
        .unwrap();
    assert!(
        (nmse - 0.030319).abs() <= 1.5e-6,
        "nMSE {nmse}, reference 0.030319"
    );

    // The model is not overwritten silently.
    let out = common::command()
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
fn shuffled_epochs_train_a_usable_model() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("cross.csv");
    let model = dir.path().join("cross.lwpr");
    write_cross_csv(&data, 500, 1);
    let out = common::command()
        .args(["lwpr", "train", "--inputs", "2", "--epochs", "20"])
        .args([
            "--shuffle-seed",
            "1",
            "--set",
            "init_D=25",
            "--set",
            "w_gen=0.2",
        ])
        .arg("--data")
        .arg(&data)
        .arg("--save")
        .arg(&model)
        .output()
        .unwrap();
    assert!(out.status.success());
    let query = dir.path().join("query.csv");
    std::fs::write(&query, "0,0\n").unwrap();
    let out = common::command()
        .args(["lwpr", "predict", "--conf", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&query)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let fields: Vec<f64> = text.trim().split(',').map(|v| v.parse().unwrap()).collect();
    // f(0, 0) = 1.25; the noise is σ = 0.1, and the bound is of that size.
    assert!((fields[0] - 1.25).abs() < 0.1, "predicted {}", fields[0]);
    assert!(fields[1] > 0.0 && fields[1] < 0.5, "bound {}", fields[1]);
}

#[test]
fn bad_rows_are_reported_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("bad.csv");
    std::fs::write(&data, "x,y\n0.1,0.2\n0.3,oops\n").unwrap();
    let out = common::command()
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
    let out = common::command()
        .args(["lwpr", "train", "--inputs", "1", "--set", "w_gen=7"])
        .arg("--data")
        .arg(dir.path().join("none.csv"))
        .arg("--save")
        .arg(dir.path().join("m"))
        .output()
        .unwrap();
    assert!(!out.status.success());
}
