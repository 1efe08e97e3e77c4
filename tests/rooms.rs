//! The rooms keep to themselves: Perceive, Estimate, Plan, Control and Learn (and the level's
//! data) import neither the simulated board, nor the run protocol, nor the real board, so that
//! only Sense and Actuate differ between the boards (docs/architecture.md).

use std::path::{Path, PathBuf};

const ROOMS: [&str; 6] = [
    "vision",
    "estimation",
    "planning",
    "control",
    "learning",
    "level",
];
const FORBIDDEN: [&str; 3] = ["sim", "runs", "hardware"];

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("readable").path();
        if path.is_dir() {
            files.extend(rust_files(&path));
        } else if path.extension().is_some_and(|x| x == "rs") {
            files.push(path);
        }
    }
    files
}

/// The top-level modules of the crate a source names: `crate::sim::X` gives `sim`, and
/// `crate::{sim::X, level}` gives `sim` and `level`.
fn crate_modules(source: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = Vec::new();
    let mut rest = source;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 1 => {
                        found.push(ident(&item));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    break;
                }
                if depth == 1 {
                    item.push(c);
                }
            }
            found.push(ident(&item));
        } else {
            found.push(ident(rest));
        }
    }
    found.retain(|m| !m.is_empty());
    found
}

#[test]
fn the_reader_finds_modules_in_paths_and_groups() {
    assert_eq!(crate_modules("use crate::sim::BoardSim;"), ["sim"]);
    assert_eq!(
        crate_modules("use crate::{level::Level, runs::{RunLog, X}, rng};"),
        ["level", "runs", "rng"]
    );
    assert!(crate_modules("use super::sim_like;").is_empty());
}

#[test]
fn perceive_estimate_plan_control_learn_and_level_import_no_board() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut breaches = Vec::new();
    for room in ROOMS {
        for file in rust_files(&src.join(room)) {
            let text = std::fs::read_to_string(&file).expect("readable");
            for module in crate_modules(&text) {
                if FORBIDDEN.contains(&module.as_str()) {
                    breaches.push(format!("{} uses crate::{module}", file.display()));
                }
            }
        }
    }
    assert!(
        breaches.is_empty(),
        "rooms reaching out:\n{}",
        breaches.join("\n")
    );
}

/// The run protocol (its rules and its stage) scores from what the loop publishes: it names
/// neither a board nor the rooms whose runs it starts (they answer its `RunBegun`). The stepped
/// app on the simulated board (`runs/app.rs`) is built beside it, from the loop builder.
#[test]
fn the_run_protocol_reaches_into_no_board_and_no_other_room() {
    let runs = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/runs");
    let mut breaches = Vec::new();
    for name in ["plugin.rs", "rules.rs"] {
        let text = std::fs::read_to_string(runs.join(name)).expect("readable");
        for module in crate_modules(&text) {
            if ["sim", "hardware", "control", "learning", "estimation"].contains(&module.as_str()) {
                breaches.push(format!("runs/{name} uses crate::{module}"));
            }
        }
    }
    assert!(
        breaches.is_empty(),
        "the run protocol reaching out:\n{}",
        breaches.join("\n")
    );
}
