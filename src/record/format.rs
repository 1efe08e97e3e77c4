//! The recording format: CSV with a typed, self-describing header, one row per loop tick, each
//! row ending in the CRC-32 of the bytes before its last comma. Any CSV reader can read it
//! (lines starting with `#` are the header; the `crc32` column can be ignored); this reader uses
//! the checksum to tell a cut or corrupted row from a good one, skips it with a warning naming
//! its byte offset, and goes on. Floats are written in Rust's shortest round-trip form, so a
//! write → read round trip is exact.

use std::fmt::Write as _;

use crate::planning::Direction;
use crate::runs::Outcome;
use crate::signals::Actor;

/// Format name and version in the header's `format:` line.
pub const FORMAT: &str = "labyrinth-recording";
pub const VERSION: u32 = 2;
/// The oldest version this build reads: version 1 lacks the `negated_*` columns (its commands
/// are learned as sent).
pub const OLDEST_VERSION: u32 = 1;

/// The columns, with their types (`?`: may be empty).
pub const COLUMNS: [(&str, &str); 26] = [
    ("tick", "u64"),
    ("time_s", "f64"),
    ("run", "u32"),
    ("direction", "forward|reverse"),
    ("measured_x_m", "f64?"),
    ("measured_y_m", "f64?"),
    ("est_x_m", "f64"),
    ("est_y_m", "f64"),
    ("est_vx_mps", "f64"),
    ("est_vy_mps", "f64"),
    ("tilt_outer_rad", "f64"),
    ("tilt_inner_rad", "f64"),
    ("stale", "bool"),
    ("negated_outer", "bool"),
    ("negated_inner", "bool"),
    ("target_x_m", "f64"),
    ("target_y_m", "f64"),
    ("nearest_x_m", "f64"),
    ("nearest_y_m", "f64"),
    ("desired_vx_mps", "f64"),
    ("desired_vy_mps", "f64"),
    ("u_outer_rad", "f64"),
    ("u_inner_rad", "f64"),
    (
        "actor",
        "nobody|human|pid|lwpr2|lwpr4|teacher|lqr|excitation",
    ),
    ("events", "text"),
    ("crc32", "hex"),
];

/// The index of column `name` in [`COLUMNS`], at compile time (a misspelt name fails the build).
const fn column(name: &str) -> usize {
    let mut i = 0;
    while i < COLUMNS.len() {
        if same(COLUMNS[i].0, name) {
            return i;
        }
        i += 1;
    }
    panic!("no such column")
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

const TICK: usize = column("tick");
const TIME: usize = column("time_s");
const RUN: usize = column("run");
const DIRECTION: usize = column("direction");
const MEASURED: usize = column("measured_x_m");
const POSITION: usize = column("est_x_m");
const VELOCITY: usize = column("est_vx_mps");
const TILT: usize = column("tilt_outer_rad");
const STALE: usize = column("stale");
const NEGATED: usize = column("negated_outer");
const TARGET: usize = column("target_x_m");
const NEAREST: usize = column("nearest_x_m");
const DESIRED_VELOCITY: usize = column("desired_vx_mps");
const U: usize = column("u_outer_rad");
const ACTOR: usize = column("actor");
const EVENTS: usize = column("events");
// Each pair is read from two neighbouring columns.
const _: () = {
    assert!(column("measured_y_m") == MEASURED + 1);
    assert!(column("est_y_m") == POSITION + 1);
    assert!(column("est_vy_mps") == VELOCITY + 1);
    assert!(column("tilt_inner_rad") == TILT + 1);
    assert!(column("negated_inner") == NEGATED + 1);
    assert!(column("target_y_m") == TARGET + 1);
    assert!(column("nearest_y_m") == NEAREST + 1);
    assert!(column("desired_vy_mps") == DESIRED_VELOCITY + 1);
    assert!(column("u_inner_rad") == U + 1);
    // Version 1 lacks exactly the two columns after `stale`.
    assert!(NEGATED == STALE + 1);
};

/// The session a recording belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub program: String,
    pub level: String,
    /// CRC-32 of the level's canonical RON form (see [`level_hash`]).
    pub level_hash: String,
    pub loop_hz: f64,
    pub scenario: String,
    pub sensing: String,
    pub controller: String,
    /// RFC 3339, UTC.
    pub date: String,
}

/// Something that happened at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    RunStart,
    RunEnd {
        outcome: Outcome,
        rmsoe_mm: f64,
        duration_s: f64,
    },
    /// The ball fell through a hole or off the board.
    Fall,
    /// The run reached the path's end.
    Goal,
}

/// One loop tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub tick: u64,
    pub time_s: f64,
    /// 0-based run number within the session.
    pub run: u32,
    pub direction: Direction,
    pub measured: Option<[f64; 2]>,
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub tilt: [f64; 2],
    pub stale: bool,
    /// Per axis, whether the estimator found the command acting negated where the ball was
    /// (`BallState::negated`): LWPR-4 learns `u` negated there, in the loop and in pretraining.
    pub negated: [bool; 2],
    pub target: [f64; 2],
    pub nearest: [f64; 2],
    pub desired_velocity: [f64; 2],
    pub u: [f64; 2],
    pub actor: Actor,
    pub events: Vec<Event>,
}

impl Header {
    /// The header of a session recorded now on `level` at the default loop rate.
    pub fn for_session(
        level: &crate::level::Level,
        scenario: &str,
        sensing: &str,
        controller: &str,
    ) -> Header {
        Header {
            program: format!("labyrinth {}", env!("CARGO_PKG_VERSION")),
            level: level.name.clone(),
            level_hash: level_hash(level),
            loop_hz: crate::schedule::LoopConfig::default().rate_hz,
            scenario: scenario.to_string(),
            sensing: sensing.to_string(),
            controller: controller.to_string(),
            date: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        }
    }
}

/// The hash of a level that the header carries (to refuse recordings of another level).
pub fn level_hash(level: &crate::level::Level) -> String {
    let canonical = ron::to_string(level).expect("a level serialises");
    format!("crc32:{:08x}", crc32fast::hash(canonical.as_bytes()))
}

fn actor_name(a: Actor) -> &'static str {
    match a {
        Actor::Nobody => "nobody",
        Actor::Human => "human",
        Actor::Pid => "pid",
        Actor::Lwpr2 => "lwpr2",
        Actor::Lwpr4 => "lwpr4",
        Actor::Teacher => "teacher",
        Actor::Lqr => "lqr",
        Actor::Excitation => "excitation",
    }
}

fn parse_actor(s: &str) -> Option<Actor> {
    Some(match s {
        "nobody" => Actor::Nobody,
        "human" => Actor::Human,
        "pid" => Actor::Pid,
        "lwpr2" => Actor::Lwpr2,
        "lwpr4" => Actor::Lwpr4,
        "teacher" => Actor::Teacher,
        "lqr" => Actor::Lqr,
        "excitation" => Actor::Excitation,
        _ => return None,
    })
}

fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Finished => "finished",
        Outcome::TimedOut => "timed_out",
        Outcome::Lost => "lost",
        Outcome::OffPath => "off_path",
    }
}

fn parse_outcome(s: &str) -> Option<Outcome> {
    Some(match s {
        "finished" => Outcome::Finished,
        "timed_out" => Outcome::TimedOut,
        "lost" => Outcome::Lost,
        "off_path" => Outcome::OffPath,
        _ => return None,
    })
}

impl Event {
    fn write(&self, out: &mut String) {
        match self {
            Event::RunStart => out.push_str("run_start"),
            Event::RunEnd {
                outcome,
                rmsoe_mm,
                duration_s,
            } => {
                let _ = write!(
                    out,
                    "run_end:{}:{rmsoe_mm}:{duration_s}",
                    outcome_name(*outcome)
                );
            }
            Event::Fall => out.push_str("fall"),
            Event::Goal => out.push_str("goal"),
        }
    }

    fn parse(s: &str) -> Option<Event> {
        let mut parts = s.split(':');
        Some(match parts.next()? {
            "run_start" => Event::RunStart,
            "fall" => Event::Fall,
            "goal" => Event::Goal,
            "run_end" => Event::RunEnd {
                outcome: parse_outcome(parts.next()?)?,
                rmsoe_mm: parts.next()?.parse().ok()?,
                duration_s: parts.next()?.parse().ok()?,
            },
            _ => return None,
        })
    }
}

impl Header {
    /// The header lines, the column line included.
    pub fn encode(&self) -> String {
        let mut out = String::from("# labyrinth recording: one row per loop tick; see README.md\n");
        let _ = writeln!(out, "# format: {FORMAT} {VERSION}");
        for (key, value) in [
            ("program", &self.program),
            ("level", &self.level),
            ("level_hash", &self.level_hash),
            ("loop_hz", &self.loop_hz.to_string()),
            ("scenario", &self.scenario),
            ("sensing", &self.sensing),
            ("controller", &self.controller),
            ("date", &self.date),
        ] {
            let _ = writeln!(out, "# {key}: {}", value.replace('\n', " "));
        }
        let typed: Vec<String> = COLUMNS.iter().map(|(n, t)| format!("{n}:{t}")).collect();
        let _ = writeln!(out, "# columns: {}", typed.join(","));
        let names: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
        let _ = writeln!(out, "{}", names.join(","));
        out
    }
}

/// Writes `v` (the shortest form that reads back exactly).
fn f(out: &mut String, v: f64) {
    let _ = write!(out, "{v},");
}

impl Record {
    /// Every number in the row is finite (a measurement may be absent, not NaN).
    pub fn is_finite(&self) -> bool {
        let pairs = [
            self.position,
            self.velocity,
            self.tilt,
            self.target,
            self.nearest,
            self.desired_velocity,
            self.u,
        ];
        self.time_s.is_finite()
            && self
                .measured
                .is_none_or(|m| m.iter().all(|v| v.is_finite()))
            && pairs.iter().flatten().all(|v| v.is_finite())
    }

    /// The row with its checksum and newline.
    pub fn encode(&self) -> String {
        let mut row = String::with_capacity(256);
        let _ = write!(row, "{},", self.tick);
        f(&mut row, self.time_s);
        let _ = write!(
            row,
            "{},{},",
            self.run,
            match self.direction {
                Direction::Forward => "forward",
                Direction::Reverse => "reverse",
            }
        );
        match self.measured {
            Some(m) => {
                f(&mut row, m[0]);
                f(&mut row, m[1]);
            }
            None => row.push_str(",,"),
        }
        for pair in [self.position, self.velocity, self.tilt] {
            f(&mut row, pair[0]);
            f(&mut row, pair[1]);
        }
        let _ = write!(
            row,
            "{},{},{},",
            self.stale, self.negated[0], self.negated[1]
        );
        for pair in [self.target, self.nearest, self.desired_velocity, self.u] {
            f(&mut row, pair[0]);
            f(&mut row, pair[1]);
        }
        let _ = write!(row, "{},", actor_name(self.actor));
        for (k, e) in self.events.iter().enumerate() {
            if k > 0 {
                row.push(';');
            }
            e.write(&mut row);
        }
        let crc = crc32fast::hash(row.as_bytes());
        let _ = writeln!(row, ",{crc:08x}");
        row
    }

    /// Reads one row (without its newline) of a recording of format `version`; `None` when its
    /// checksum or any field is wrong.
    pub fn decode(line: &str, version: u32) -> Option<Record> {
        let (body, crc) = line.rsplit_once(',')?;
        if crc.len() != 8 || u32::from_str_radix(crc, 16).ok()? != crc32fast::hash(body.as_bytes())
        {
            return None;
        }
        let fields: Vec<&str> = body.split(',').collect();
        // Version 1 has every column but the two `negated_*` after `stale`.
        let missing = if version == 1 { 2 } else { 0 };
        // Every column but the checksum.
        if fields.len() != COLUMNS.len() - 1 - missing {
            return None;
        }
        // The field of the current format's column `i` (version 1's lie before or after the
        // two it lacks).
        let at = |i: usize| if i > STALE { i - missing } else { i };
        let num = |i: usize| fields[at(i)].parse::<f64>().ok();
        let pair = |i: usize| Some([num(i)?, num(i + 1)?]);
        let flag = |i: usize| fields[at(i)].parse::<bool>().ok();
        let measured = match (fields[MEASURED], fields[MEASURED + 1]) {
            ("", "") => None,
            _ => Some(pair(MEASURED)?),
        };
        let events = if fields[at(EVENTS)].is_empty() {
            Vec::new()
        } else {
            fields[at(EVENTS)]
                .split(';')
                .map(Event::parse)
                .collect::<Option<Vec<_>>>()?
        };
        Some(Record {
            tick: fields[TICK].parse().ok()?,
            time_s: num(TIME)?,
            run: fields[RUN].parse().ok()?,
            direction: match fields[DIRECTION] {
                "forward" => Direction::Forward,
                "reverse" => Direction::Reverse,
                _ => return None,
            },
            measured,
            position: pair(POSITION)?,
            velocity: pair(VELOCITY)?,
            tilt: pair(TILT)?,
            stale: flag(STALE)?,
            negated: if missing == 0 {
                [flag(NEGATED)?, flag(NEGATED + 1)?]
            } else {
                [false; 2]
            },
            target: pair(TARGET)?,
            nearest: pair(NEAREST)?,
            desired_velocity: pair(DESIRED_VELOCITY)?,
            u: pair(U)?,
            actor: parse_actor(fields[at(ACTOR)])?,
            events,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_actor_column_type_names_every_actor_a_row_can_hold() {
        let listed: Vec<&str> = COLUMNS[ACTOR].1.split('|').collect();
        for actor in [
            Actor::Nobody,
            Actor::Human,
            Actor::Pid,
            Actor::Lwpr2,
            Actor::Lwpr4,
            Actor::Teacher,
            Actor::Lqr,
            Actor::Excitation,
        ] {
            let name = actor_name(actor);
            assert!(listed.contains(&name), "{name} missing from {listed:?}");
            assert_eq!(parse_actor(name), Some(actor));
        }
    }
}
