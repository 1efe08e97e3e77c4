//! `labyrinth race`: the line per run, the top speed following the outcomes, the best time.

mod common;

use common::labyrinth_ok;

#[test]
fn race_prints_a_line_per_run_and_the_best_time() {
    let out = labyrinth_ok([
        "race",
        "--level",
        "flat-sine",
        "--controller",
        "pid",
        "--runs",
        "3",
        "--board",
        "ideal",
    ]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0], "run,seconds,finished,top_speed_mps,rmsoe_mm",
        "{out}"
    );
    let runs: Vec<Vec<&str>> = lines[1..4].iter().map(|l| l.split(',').collect()).collect();
    let mut best: Option<(f64, usize)> = None;
    for (k, r) in runs.iter().enumerate() {
        assert_eq!(r.len(), 5, "{out}");
        assert_eq!(r[0], (k + 1).to_string());
        let seconds: f64 = r[1].parse().unwrap();
        if r[2] == "true" && best.is_none_or(|(b, _)| seconds < b) {
            best = Some((seconds, k + 1));
        }
        if k > 0 {
            let (before, now): (f64, f64) =
                (runs[k - 1][3].parse().unwrap(), r[3].parse().unwrap());
            if runs[k - 1][2] == "true" {
                assert!(now > before, "faster after a finished run: {out}");
            } else {
                assert!(now < before, "slower after a failed run: {out}");
            }
        }
    }
    let finished = runs.iter().filter(|r| r[2] == "true").count();
    let (seconds, run) = best.expect("the PID finishes flat-sine");
    assert_eq!(
        lines[4],
        format!("best time: {seconds:.2} s (run {run}), finished {finished}/3"),
        "{out}"
    );
}

#[test]
fn race_out_draws_the_times_and_the_best_run() {
    let dir = tempfile::tempdir().unwrap();
    let figures = dir.path().join("figures");
    let out = labyrinth_ok([
        "race",
        "--level",
        "flat-sine",
        "--controller",
        "pid",
        "--runs",
        "2",
        "--board",
        "ideal",
        "--out",
        figures.to_str().unwrap(),
    ]);
    assert!(
        out.lines().last().unwrap().starts_with("best time: "),
        "{out}"
    );
    for name in ["race_times.png", "best_run.png"] {
        let img = image::open(figures.join(name)).unwrap().to_rgb8();
        // Drawn on, not blank: the ball's blue path or the run's dots are there.
        let blue = img.pixels().filter(|p| p[2] > 150 && p[0] < 60).count();
        assert!(blue > 20, "{name}: {blue} blue pixels");
    }
}
