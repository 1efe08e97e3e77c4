//! The BRIO mazes played as a new user would: `labyrinth train` on a board with walls and holes.

mod common;

/// Finished runs among `train`'s lines.
fn finished(text: &str) -> usize {
    common::finished_runs(text)
        .into_iter()
        .filter(|f| *f)
        .count()
}

/// The estimator knows the walls (it identified its model on the open plate and keeps the
/// estimate out of walls): on tuning seed 103, where either mistake alone left the PID finishing
/// none of 10 runs, it finishes the easy board (measured: 2 of 4 on issue 47's board, 3 of 4
/// on the kinder one before).
#[test]
fn the_pid_finishes_the_easy_maze_on_the_realistic_board() {
    let text = common::labyrinth_ok([
        "train",
        "--level",
        "brio-easy",
        "--controller",
        "pid",
        "--runs",
        "4",
        "--seed",
        "103",
    ]);
    assert!(finished(&text) >= 1, "{text}");
    // Forward only, from the start to the goal.
    assert!(
        text.lines().skip(1).all(|l| l.contains(",Forward,")),
        "{text}"
    );
}
