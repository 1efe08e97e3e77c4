//! Reading level files: RON syntax errors with line and column, then the semantic rules.

use std::fmt;
use std::path::{Path, PathBuf};

use super::format::Level;
use super::locate::locate;
use super::validate::validate;

/// Where in the file a problem is, when it can be told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

/// One thing wrong with a level: the item it concerns and the rule it breaks.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub location: Option<Location>,
    /// The item, e.g. `hole 3` or `path point 0`; `syntax` for a parse error.
    pub item: String,
    pub message: String,
}

/// A level that could not be read or does not make sense.
#[derive(Debug, thiserror::Error)]
pub enum LevelError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}", format_problems(origin, problems))]
    Invalid {
        origin: String,
        problems: Vec<Problem>,
    },
}

impl LevelError {
    pub fn problems(&self) -> &[Problem] {
        match self {
            LevelError::Io { .. } => &[],
            LevelError::Invalid { problems, .. } => problems,
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.item, self.message)
    }
}

fn format_problems(origin: &str, problems: &[Problem]) -> String {
    problems
        .iter()
        .map(|p| match p.location {
            Some(l) => format!("{origin}:{}:{}: {p}", l.line, l.column),
            None => format!("{origin}: {p}"),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Parses and validates a level from its text; `origin` names it in messages (usually the path).
pub fn parse_level(source: &str, origin: &str) -> Result<Level, LevelError> {
    let level: Level = ron::from_str(source).map_err(|e| LevelError::Invalid {
        origin: origin.to_string(),
        problems: vec![Problem {
            location: Some(Location {
                line: e.span.start.line,
                column: e.span.start.col,
            }),
            item: "syntax".to_string(),
            message: e.code.to_string(),
        }],
    })?;
    let mut problems = validate(&level);
    if problems.is_empty() {
        return Ok(level);
    }
    for p in &mut problems {
        p.location = locate_item(source, &p.item);
    }
    Err(LevelError::Invalid {
        origin: origin.to_string(),
        problems,
    })
}

/// Reads, parses and validates one level file.
pub fn load_level(path: &Path) -> Result<Level, LevelError> {
    let source = std::fs::read_to_string(path).map_err(|source| LevelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_level(&source, &path.display().to_string())
}

/// Maps an item name from [`validate`] (`hole 3`, `path point 2`, `start` …) to its place.
fn locate_item(source: &str, item: &str) -> Option<Location> {
    let mut words = item.split_whitespace();
    let kind = words.next()?;
    let field = match kind {
        "wall" => "walls",
        "hole" => "holes",
        "marker" => "markers",
        "bump" => "unevenness",
        "perturbation" => "perturbations",
        "path" => "path",
        other => other,
    };
    let index = words.last().and_then(|w| w.parse::<usize>().ok());
    let found = match (field, index) {
        ("unevenness", _) => locate(source, field, None),
        (f, Some(i)) => locate(source, f, Some(i)).or_else(|| locate(source, f, None)),
        (f, None) => locate(source, f, None),
    };
    found.map(|(line, column)| Location { line, column })
}

/// The level files in a folder, sorted by name.
pub fn level_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    Ok(files)
}
