//! What a recording holds, run by run, from its events.

use super::format::{Event, Record};
use crate::planning::Direction;
use crate::runs::Outcome;

/// One run of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub run: u32,
    pub direction: Direction,
    pub ticks: usize,
    /// The score the loop gave it, when the run ended inside the recording.
    pub end: Option<(Outcome, f64, f64)>,
    pub falls: usize,
    /// Share of ticks by each actor name.
    pub actors: Vec<(String, f64)>,
}

/// The runs of `records`, in order.
pub fn summarise(records: &[Record]) -> Vec<RunSummary> {
    let mut runs: Vec<RunSummary> = Vec::new();
    let mut actor_ticks: Vec<std::collections::BTreeMap<String, usize>> = Vec::new();
    for r in records {
        if runs.last().is_none_or(|s| s.run != r.run) {
            runs.push(RunSummary {
                run: r.run,
                direction: r.direction,
                ticks: 0,
                end: None,
                falls: 0,
                actors: Vec::new(),
            });
            actor_ticks.push(Default::default());
        }
        let s = runs.last_mut().expect("just pushed");
        s.ticks += 1;
        *actor_ticks
            .last_mut()
            .expect("one per run")
            .entry(format!("{:?}", r.actor).to_lowercase())
            .or_default() += 1;
        for e in &r.events {
            match *e {
                Event::RunEnd {
                    outcome,
                    rmsoe_mm,
                    duration_s,
                } => s.end = Some((outcome, rmsoe_mm, duration_s)),
                Event::Fall => s.falls += 1,
                Event::RunStart | Event::Goal => {}
            }
        }
    }
    for (s, counts) in runs.iter_mut().zip(actor_ticks) {
        s.actors = counts
            .into_iter()
            .map(|(a, n)| (a, n as f64 / s.ticks.max(1) as f64))
            .collect();
    }
    runs
}
