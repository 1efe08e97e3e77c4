//! The LWPR port reproduces the reference C library on its `cross` and `crossc` tasks: every
//! prediction returned by update, every receptive-field count, and the test-grid predictions.

use std::io::{BufRead, BufReader};

use labyrinth::learning::lwpr::tasks::{self, SplitMix64};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/lwpr");

struct TraceRow {
    index: i64,
    x: [f64; 2],
    prediction: f64,
    n_rfs: usize,
}

fn read_trace(task: &str) -> Vec<TraceRow> {
    let file = std::fs::File::open(format!("{DATA}/{task}/trace.csv.gz")).unwrap();
    BufReader::new(flate2::read::GzDecoder::new(file))
        .lines()
        .map(|line| {
            let line = line.unwrap();
            let f: Vec<&str> = line.split(',').collect();
            TraceRow {
                index: f[2].parse().unwrap(),
                x: [f[3].parse().unwrap(), f[4].parse().unwrap()],
                prediction: f[5].parse().unwrap(),
                n_rfs: f[6].parse().unwrap(),
            }
        })
        .collect()
}

fn read_csv(path: &str) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

/// Runs the trace against the model; returns the worst deviation seen.
fn follow_trace(
    model: &mut labyrinth::learning::lwpr::Lwpr,
    samples: &[([f64; 2], f64)],
    trace: &[TraceRow],
) -> f64 {
    assert_eq!(samples.len(), trace.len());
    let mut worst: f64 = 0.0;
    for (k, ((x, y), row)) in samples.iter().zip(trace).enumerate() {
        assert_eq!(
            *x,
            row.x,
            "update {}: inputs differ from the reference's",
            k + 1
        );
        let yp = model.update(x, &[*y]).unwrap()[0];
        worst = worst.max((yp - row.prediction).abs());
        assert!(
            close(yp, row.prediction),
            "update {}: prediction {yp} vs reference {}",
            k + 1,
            row.prediction
        );
        assert_eq!(
            model.num_rfs()[0],
            row.n_rfs,
            "update {}: receptive fields",
            k + 1
        );
    }
    worst
}

fn check_test_grid(model: &labyrinth::learning::lwpr::Lwpr, task: &str, reference_nmse: f64) {
    let reference = read_csv(&format!("{DATA}/{task}/test_pred.csv"));
    let grid = tasks::test_grid();
    assert_eq!(reference.len(), grid.len());
    let (mut se, mut sum, mut sum2) = (0.0, 0.0, 0.0);
    for (x, row) in grid.iter().zip(&reference) {
        assert_eq!((x[0], x[1]), (row[0], row[1]));
        let yp = model.predict(x, 0.001).unwrap()[0];
        assert!(
            close(yp, row[3]),
            "test point {x:?}: {yp} vs reference {}",
            row[3]
        );
        let y = tasks::cross(x[0], x[1]);
        assert!((y - row[2]).abs() < 1e-15);
        se += (yp - y) * (yp - y);
        sum += y;
        sum2 += y * y;
    }
    let n = grid.len() as f64;
    let variance = sum2 / n - (sum / n) * (sum / n);
    let nmse = se / n / variance;
    assert!(
        (nmse - reference_nmse).abs() < 1e-6,
        "nMSE {nmse} vs reference {reference_nmse}"
    );
}

#[test]
fn random_stream_matches_the_reference() {
    let mut rng = SplitMix64::new(1);
    assert_eq!(rng.next_u64(), 0x910a2dec89025cc1);
    assert_eq!(rng.next_u64(), 0xbeeb8da1658eec67);
    assert_eq!(rng.next_u64(), 0xf893a2eefb32555e);
}

#[test]
fn cross_matches_the_reference() {
    let mut rng = SplitMix64::new(1);
    let train: Vec<([f64; 2], f64)> = (0..500).map(|_| tasks::cross_sample(&mut rng)).collect();
    let reference_train = read_csv(&format!("{DATA}/cross/train.csv"));
    for (k, ((x, y), row)) in train.iter().zip(&reference_train).enumerate() {
        assert_eq!(
            [x[0], x[1], *y],
            [row[1], row[2], row[3]],
            "training row {k}"
        );
    }
    let trace = read_trace("cross");
    let mut samples = Vec::new();
    for epoch in 0..20 {
        let perm = rng.permutation(500);
        for (k, &i) in perm.iter().enumerate() {
            assert_eq!(
                trace[epoch * 500 + k].index,
                i as i64,
                "permutation of epoch {epoch}"
            );
            samples.push(train[i]);
        }
    }
    let mut model = tasks::cross_model();
    let worst = follow_trace(&mut model, &samples, &trace);
    eprintln!("cross: worst deviation from the reference trace {worst:e}");
    assert_eq!(model.num_rfs(), vec![40]);
    assert_eq!(model.sub_models()[0].n_pruned, 0);
    check_test_grid(&model, "cross", 0.0303195);
}

#[test]
fn crossc_matches_the_reference() {
    let mut rng = SplitMix64::new(1);
    let samples: Vec<([f64; 2], f64)> = (0..20_000)
        .map(|_| tasks::crossc_sample(&mut rng))
        .collect();
    let trace = read_trace("crossc");
    let mut model = tasks::crossc_model();
    let worst = follow_trace(&mut model, &samples, &trace);
    eprintln!("crossc: worst deviation from the reference trace {worst:e}");
    assert_eq!(model.num_rfs(), vec![58]);
    check_test_grid(&model, "crossc", 0.0231566);
}

#[test]
fn pruning_far_fields_changes_nothing() {
    let mut rng = SplitMix64::new(7);
    let mut fast = tasks::cross_model();
    let mut full = tasks::cross_model();
    full.set_pruning_far_fields(false);
    for _ in 0..5000 {
        let (x, y) = tasks::cross_sample(&mut rng);
        assert_eq!(
            fast.update(&x, &[y]).unwrap(),
            full.update(&x, &[y]).unwrap()
        );
    }
    assert_eq!(fast.num_rfs(), full.num_rfs());
    for x in tasks::test_grid() {
        for cutoff in [0.001, 0.1, 0.5] {
            assert_eq!(
                fast.predict(&x, cutoff).unwrap(),
                full.predict(&x, cutoff).unwrap()
            );
            assert_eq!(
                fast.predict_conf(&x, cutoff).unwrap(),
                full.predict_conf(&x, cutoff).unwrap()
            );
        }
    }
}
