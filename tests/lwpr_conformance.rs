//! The LWPR port reproduces the reference C library on its `cross` and `crossc` tasks: every
//! prediction returned by update, every receptive-field count, and the test-grid predictions.

use std::io::{BufRead, BufReader};

use labyrinth::learning::lwpr::tasks::{self, SplitMix64};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/lwpr");

struct TraceRow {
    index: i64,
    x: Vec<f64>,
    prediction: f64,
    n_rfs: usize,
}

fn read_trace(task: &str) -> Vec<TraceRow> {
    let file = std::fs::File::open(format!("{DATA}/{task}/trace.csv.gz")).unwrap();
    BufReader::new(flate2::read::GzDecoder::new(file))
        .lines()
        .map(|line| {
            let line = line.unwrap();
            // update#, epoch, index, the inputs, the prediction, the number of fields
            let f: Vec<&str> = line.split(',').collect();
            let n = f.len();
            TraceRow {
                index: f[2].parse().unwrap(),
                x: f[3..n - 2].iter().map(|v| v.parse().unwrap()).collect(),
                prediction: f[n - 2].parse().unwrap(),
                n_rfs: f[n - 1].parse().unwrap(),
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
fn follow_trace<const N: usize>(
    model: &mut labyrinth::learning::lwpr::Lwpr,
    samples: &[([f64; N], f64)],
    trace: &[TraceRow],
) -> f64 {
    assert_eq!(samples.len(), trace.len());
    let mut worst: f64 = 0.0;
    for (k, ((x, y), row)) in samples.iter().zip(trace).enumerate() {
        assert_eq!(
            x[..],
            row.x[..],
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

/// The `cross` training set and its 20 shuffled epochs, checked against the reference's
/// training set (when `check_train`) and the trace's permutations.
fn cross_epochs(trace: &[TraceRow], check_train: bool) -> Vec<([f64; 2], f64)> {
    let mut rng = SplitMix64::new(1);
    let train = tasks::cross_training_set(&mut rng);
    if check_train {
        let reference_train = read_csv(&format!("{DATA}/cross/train.csv"));
        for (k, ((x, y), row)) in train.iter().zip(&reference_train).enumerate() {
            assert_eq!(
                [x[0], x[1], *y],
                [row[1], row[2], row[3]],
                "training row {k}"
            );
        }
    }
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
    samples
}

/// Predictions and confidence bounds on the test grid (x1, x2, y_true, y_pred, conf; cutoff
/// 0.001) against the reference's.
fn check_conf_grid(model: &labyrinth::learning::lwpr::Lwpr, task: &str) {
    let reference = read_csv(&format!("{DATA}/{task}/test_pred.csv"));
    let grid = tasks::test_grid();
    assert_eq!(reference.len(), grid.len());
    for (x, row) in grid.iter().zip(&reference) {
        assert_eq!((x[0], x[1]), (row[0], row[1]));
        let p = model.predict_conf(x, 0.001).unwrap();
        assert!(
            close(p.y[0], row[3]),
            "{task} at {x:?}: {} vs {}",
            p.y[0],
            row[3]
        );
        assert!(
            close(p.conf[0], row[4]),
            "{task} at {x:?}: bound {} vs {}",
            p.conf[0],
            row[4]
        );
    }
}

#[test]
fn cross_matches_the_reference() {
    let trace = read_trace("cross");
    let samples = cross_epochs(&trace, true);
    let mut model = tasks::cross_model();
    let worst = follow_trace(&mut model, &samples, &trace);
    eprintln!("cross: worst deviation from the reference trace {worst:e}");
    assert_eq!(model.num_rfs(), vec![40]);
    assert_eq!(model.sub_models()[0].n_pruned, 0);
    check_test_grid(&model, "cross", 0.0303195);
}

#[test]
fn bisquare_kernel_matches_the_reference() {
    let trace = read_trace("bisquare");
    let samples = cross_epochs(&trace, false);
    let mut model = tasks::bisquare_model();
    let worst = follow_trace(&mut model, &samples, &trace);
    eprintln!("bisquare: worst deviation from the reference trace {worst:e}");
    assert_eq!(model.num_rfs(), vec![38]);
    check_conf_grid(&model, "bisquare");
}

#[test]
fn pruning_matches_the_reference() {
    let trace = read_trace("prune");
    let samples = cross_epochs(&trace, false);
    let mut model = tasks::prune_model();
    let worst = follow_trace(&mut model, &samples, &trace);
    eprintln!("prune: worst deviation from the reference trace {worst:e}");
    assert_eq!(model.num_rfs(), vec![44]);
    assert_eq!(model.sub_models()[0].n_pruned, 155);
    check_conf_grid(&model, "prune");
}

#[test]
fn four_normalised_inputs_match_the_reference() {
    let mut rng = SplitMix64::new(1);
    let samples: Vec<([f64; 4], f64)> = (0..6000).map(|_| tasks::lwpr4n_sample(&mut rng)).collect();
    let trace = read_trace("lwpr4n");
    let mut model = tasks::lwpr4n_model();
    let worst = follow_trace(&mut model, &samples, &trace);
    eprintln!("lwpr4n: worst deviation from the reference trace {worst:e}");
    assert_eq!(model.num_rfs(), vec![62]);
    // x1..x4, cutoff, y_true, y_pred, conf, max_w: queries drawn after training from the same
    // stream, at the learner's cutoff (0.2) and the library's usual one (0.001) in turn.
    let reference = read_csv(&format!("{DATA}/lwpr4n/test_pred.csv"));
    assert_eq!(reference.len(), 500);
    for (k, row) in reference.iter().enumerate() {
        let x = tasks::lwpr4n_input(&mut rng);
        assert_eq!(x[..], row[..4], "query {k}");
        let cutoff = if k % 2 == 1 { 0.2 } else { 0.001 };
        assert_eq!(cutoff, row[4]);
        assert_eq!(tasks::lwpr4n_target(&x), row[5]);
        let p = model.predict_conf(&x, cutoff).unwrap();
        assert!(close(p.y[0], row[6]), "query {k}: {} vs {}", p.y[0], row[6]);
        assert!(
            close(p.conf[0], row[7]),
            "query {k}: bound {} vs {}",
            p.conf[0],
            row[7]
        );
        let w = model.max_activation(&x).unwrap()[0];
        assert!(close(w, row[8]), "query {k}: activation {w} vs {}", row[8]);
    }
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
