//! Evaluation: the paper's scenarios and protocol (`scenario`), the table, and the figures
//! (`plots`). It plays runs with `runs` and adds nothing to the loop.

pub mod cells;
pub mod drawn;
pub mod findings;
pub mod plots;
pub mod protocol;
pub mod race_plots;
pub mod report;
pub mod scenario;
pub mod table;

pub use scenario::{
    EvalError, EvalOptions, Evaluation, Scenario, Summary, Taught, evaluate, parse_seeds, pooled,
    seeds_text,
};
