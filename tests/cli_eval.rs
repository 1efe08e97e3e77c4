//! `labyrinth eval` on a shortened protocol.

mod common;

#[test]
fn eval_writes_runs_and_summarises_the_last_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().expect("a UTF-8 temp path").to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "1",
        "--controller",
        "pid",
        "--runs",
        "6",
        "--out",
        out_dir.as_str(),
    ]);
    let last = text.lines().last().unwrap();
    assert!(
        last.starts_with("RMSOE runs 1-6: ") && last.ends_with("mm, finished 6/6"),
        "{last}"
    );
    let mean: f64 = last["RMSOE runs 1-6: ".len()..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(mean > 0.0 && mean < 3.0, "{last}");
    let csv = std::fs::read_to_string(dir.path().join("runs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(
        csv.starts_with("run,direction,rmsoe_mm,finished,duration_s,learner_share\n1,Forward,")
    );
}

#[test]
fn the_reversal_breaks_the_pid() {
    // Scenario 2b: the PID pushes the wrong way in the bottom half and cannot finish.
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().expect("a UTF-8 temp path").to_string();
    let text = common::labyrinth_ok([
        "eval",
        "--scenario",
        "2b",
        "--controller",
        "pid",
        "--runs",
        "2",
        "--out",
        out_dir.as_str(),
    ]);
    assert!(
        text.lines().last().unwrap().ends_with("finished 0/2"),
        "{text}"
    );
}
