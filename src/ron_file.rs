//! Reading a RON document from a file, with errors that name the file, line and column, and
//! writing files whole or not at all.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

/// A file that could not be read, written or used; every message starts with the file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// Opening, reading or writing failed. (Not a `source`: the message says it already, and
    /// a chain printed with `{:#}` would say it twice.)
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not RON, or not the document's shape.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        col: usize,
        message: String,
    },
    /// A line of a text file that is not what it must be.
    #[error("{}:{line}: {message}", path.display())]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// Parsed, but an item holds what it may not; `what` names the item.
    #[error("{}: {what}", path.display())]
    Invalid { path: PathBuf, what: String },
}

impl FileError {
    pub fn io(path: &Path, source: std::io::Error) -> FileError {
        FileError::Io {
            path: path.to_path_buf(),
            error: source,
        }
    }

    pub fn invalid(path: &Path, what: impl Into<String>) -> FileError {
        FileError::Invalid {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}

/// Reads and parses `path`; a syntax error reads `FILE:LINE:COL: what`.
pub fn read_ron<T: DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
    ron::from_str(&text).map_err(|e| FileError::Syntax {
        path: path.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })
}

/// Writes `value` as pretty RON to `path`, whole or not at all.
pub fn write_ron<T: Serialize>(
    path: &Path,
    value: &T,
    config: ron::ser::PrettyConfig,
) -> Result<(), FileError> {
    let text = ron::ser::to_string_pretty(value, config)
        .map_err(|e| FileError::invalid(path, format!("cannot be written as RON: {e}")))?;
    write_atomic(path, text.as_bytes()).map_err(|e| FileError::io(path, e))
}

/// Writes `path` whole or not at all: into a temporary file beside it, flushed to the disk,
/// then renamed over it. A crash, a full disk or an error midway leaves the old file as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |file| file.write_all(bytes))
}

/// Like [`write_atomic`], with the content written by `write` (which may fail midway).
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map_or_else(|| std::ffi::OsString::from("file"), |n| n.to_os_string());
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(&name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let written = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        write(&mut file)?;
        file.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_save_that_fails_midway_leaves_the_old_file_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.ron");
        write_atomic(&path, b"(old: 1)").unwrap();
        let failed = write_atomic_with(&path, |f| {
            f.write_all(b"(new: ")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "(old: 1)");
        // Nothing is left beside it.
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        write_atomic(&path, b"(new: 2)").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "(new: 2)");
    }
}
