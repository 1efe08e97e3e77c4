//! The results page `eval --table --report FILE` writes: both tables (no controller given the
//! estimator's sign map, then every controller given it), the command, commit, protocol and
//! machine that made them, and the paper's findings judged on the first table by their
//! intervals. Nothing on it is typed by hand.

use std::fmt::Write as _;

use super::findings::{MIN_SEEDS, PAPER, RESAMPLES};
use super::table::Table;

/// Where and how a page was made.
#[derive(Debug, Clone)]
pub struct Provenance {
    /// The command line, as a user would type it.
    pub command: String,
    /// `commit: … (clean)`.
    pub commit: String,
    /// `protocol: … (blake3 …)`.
    pub protocol: String,
    /// Cores and system.
    pub machine: String,
    /// Wall time of both tables, seconds.
    pub wall_s: f64,
    /// The table's seeds as written (`1001-1020`).
    pub seeds: String,
    /// The runs per cell.
    pub runs: usize,
}

/// The page: `paper` is the table without the sign map, `mapped` the one with it for all.
pub fn page(p: &Provenance, paper: &Table, mapped: &Table) -> String {
    let mut text = String::new();
    let _ = writeln!(text, "# Results\n");
    let _ = writeln!(
        text,
        "*Written by the command below; do not edit by hand: run it again. The page says what was \
         measured and nothing more.*\n"
    );
    let _ = writeln!(text, "```sh\n{}\n```\n", p.command);
    let _ = writeln!(
        text,
        "- {}\n- {}\n- seeds {}, {} runs a cell, RMSOE over runs {}–{}\n- machine: {}\n- wall \
         time: {:.0} min (both tables)\n",
        p.commit,
        p.protocol,
        p.seeds,
        p.runs,
        p.runs.saturating_sub(29).max(1),
        p.runs,
        p.machine,
        p.wall_s / 60.0
    );
    let _ = writeln!(
        text,
        "## The paper's setting: no controller follows the estimator's sign map\n"
    );
    text += &paper.markdown();
    let _ = writeln!(
        text,
        "\n## Every controller given the estimator's sign map (`--follow-sign-map`)\n"
    );
    text += &mapped.markdown();
    let _ = writeln!(text, "\n## The paper's findings, in the paper's setting\n");
    let _ = writeln!(
        text,
        "Each is a paired difference per seed between two columns of the first table (RMSOE as \
         the mean over all late runs, a failed run scored on what it played; or the share of late \
         runs finished), with a percentile bootstrap 95 % interval over the seeds ({RESAMPLES} \
         resamples). An RMSOE finding holds when the interval excludes zero in the paper's \
         direction and does not hold when it excludes zero the other way; \"finishes where … does \
         not\" holds when the interval of the difference in the share finished lies above one \
         half, and does not hold when it lies at or below one half. Otherwise, or with fewer than \
         {MIN_SEEDS} seeds, it is undecided. \"The PID\" is the paper's PID (`pid-paper`); 2b is \
         judged with the person-like teacher, the nearest to the paper's person.\n"
    );
    for f in PAPER {
        let _ = writeln!(text, "{}", f.judge(paper).line());
    }
    text
}
