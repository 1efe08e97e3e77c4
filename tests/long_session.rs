//! A long training session stays flat in memory: the peak RSS grows by little per run (GNU
//! `time` measures it; `.ci/run` installs it).

use std::process::Command;

/// Peak RSS in kB of `train --controller lwpr4 --runs N` on the ideal board, whose model the
/// default estimator is (on the realistic board an unidentified estimator makes the learner
/// grow by what it must make up for, which is not what this measures).
fn peak_rss_kb(runs: usize, model: &std::path::Path) -> f64 {
    let out = Command::new("/usr/bin/time")
        .args(["-f", "%M"])
        .arg(env!("CARGO_BIN_EXE_labyrinth"))
        .args([
            "train",
            "--level",
            "flat-sine",
            "--board",
            "ideal",
            "--controller",
            "lwpr4",
            "--runs",
        ])
        .arg(runs.to_string())
        .arg("--model")
        .arg(model)
        .output()
        .expect("GNU time at /usr/bin/time (Debian package `time`)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    stderr
        .lines()
        .last()
        .and_then(|l| l.trim().parse().ok())
        .unwrap_or_else(|| panic!("no RSS figure in {stderr}"))
}

#[test]
fn memory_grows_by_little_per_run() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("estimator.ron");
    std::fs::write(
        &model,
        labyrinth::estimation::EstimatorModel::default().to_ron(),
    )
    .unwrap();
    let (short, long) = (peak_rss_kb(20, &model), peak_rss_kb(140, &model));
    let per_run = (long - short) / 120.0;
    eprintln!("peak RSS: 20 runs {short} kB, 140 runs {long} kB, {per_run:.1} kB per run");
    // 20 kB a run keeps 1000 runs within 1.3× of 200 (about 16 MB on a 53 MB process); measured
    // here: 4 kB a run (200 runs 53.0 MB, 1000 runs 56.2 MB).
    assert!(per_run < 20.0, "{per_run:.1} kB per run");
}
