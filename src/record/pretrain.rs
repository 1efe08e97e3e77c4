//! Teaching a learner from recordings: (state, command, state `horizon` ticks later) from every
//! stretch of consecutive, fresh ticks within one run — whoever played them.

use super::format::{Header, Record};
use super::read::Recording;
use crate::control::Learner;

/// One learning example: at `velocity` and `position`, command `u` as sent led to
/// `next_velocity`; `negated` is where the estimator found the command acting negated then (the
/// learner applies its own signs, as the loop does: `Learner::signs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub velocity: [f64; 2],
    pub position: [f64; 2],
    pub u: [f64; 2],
    pub negated: [bool; 2],
    pub next_velocity: [f64; 2],
}

/// Whether a recording fits a session on `level_name` (with `level_hash`) at `loop_hz`; the
/// message says what differs.
pub fn check_compatible(
    header: &Header,
    level_name: &str,
    level_hash: &str,
    loop_hz: f64,
) -> Result<(), String> {
    if header.level != level_name || header.level_hash != level_hash {
        return Err(format!(
            "it was recorded on level {} ({}), this session plays {level_name} ({level_hash})",
            header.level, header.level_hash
        ));
    }
    if (header.loop_hz - loop_hz).abs() > 1e-9 {
        return Err(format!(
            "it was recorded at a {} Hz loop, this session runs at {loop_hz} Hz",
            header.loop_hz
        ));
    }
    Ok(())
}

fn usable(r: &Record) -> bool {
    !r.stale
        && r.velocity
            .iter()
            .chain(&r.position)
            .chain(&r.u)
            .all(|v| v.is_finite())
}

/// The transitions of a recording, `horizon` ticks apart.
pub fn transitions(records: &[Record], horizon: usize) -> Vec<Transition> {
    let mut out = Vec::new();
    for (k, now) in records.iter().enumerate() {
        let Some(later) = records.get(k + horizon) else {
            break;
        };
        let window = &records[k..=k + horizon];
        let contiguous = window
            .windows(2)
            .all(|w| w[1].tick == w[0].tick + 1 && w[1].run == w[0].run);
        if contiguous && window.iter().all(usable) {
            out.push(Transition {
                velocity: now.velocity,
                position: now.position,
                u: now.u,
                negated: now.negated,
                next_velocity: later.velocity,
            });
        }
    }
    out
}

/// Trains `learner` on every transition of `recordings`; returns how many it learned.
pub fn pretrain(learner: &mut Learner, recordings: &[Recording], horizon: usize) -> usize {
    let mut n = 0;
    for rec in recordings {
        for t in transitions(&rec.records, horizon) {
            if learner
                .learn(t.velocity, t.position, t.u, t.negated, t.next_velocity)
                .is_ok()
            {
                n += 1;
            }
        }
    }
    n
}
