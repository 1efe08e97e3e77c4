//! Shared by the command-line tests: running the `labyrinth` binary as a user would.
// Each test binary that includes this module uses part of it.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::process::{Command, Output};

/// The `labyrinth` binary as a command, run in the project folder.
#[allow(dead_code)] // not every test binary that shares this module builds its own commands
pub fn command() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_labyrinth"));
    command.current_dir(env!("CARGO_MANIFEST_DIR"));
    command
}

/// Runs `labyrinth ARGS…` in the project folder.
fn labyrinth<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    command().args(args).output().expect("the binary runs")
}

/// Runs `labyrinth ARGS…`, requires it to fail, and returns stderr.
#[allow(dead_code)] // not every test binary that shares this module refuses something
pub fn labyrinth_fails<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = labyrinth(args);
    assert!(
        !out.status.success(),
        "labyrinth succeeded where it should refuse"
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Whether each run finished, in order, from a runs table with a header line (`train`'s
/// output or `eval`'s `runs.csv`: the fourth column).
#[allow(dead_code)] // not every test binary that shares this module reads runs
pub fn finished_runs(table: &str) -> Vec<bool> {
    table
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3) == Some("true"))
        .collect()
}

/// Runs `labyrinth ARGS…`, requires it to succeed, and returns stdout.
pub fn labyrinth_ok<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = labyrinth(args);
    assert!(
        out.status.success(),
        "labyrinth failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("stdout is UTF-8")
}
