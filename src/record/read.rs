//! Reading a recording: the header, then every row whose checksum holds. A row that is cut
//! (the file ended mid-row, as after a crash) or corrupted is reported with its byte offset and
//! skipped; the rows after it still load.

use std::path::Path;

use super::format::{FORMAT, Header, OLDEST_VERSION, Record, VERSION};

/// A loaded recording.
#[derive(Debug, Clone)]
pub struct Recording {
    pub header: Header,
    /// The format version it was written in.
    pub version: u32,
    pub records: Vec<Record>,
    /// What was skipped, with byte offsets.
    pub warnings: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a labyrinth recording: {what}")]
    NotARecording { path: String, what: String },
}

/// Reads `bytes` of a recording; `path` names it in messages.
pub fn parse_recording(path: &str, bytes: &[u8]) -> Result<Recording, ReadError> {
    let bad = |what: String| ReadError::NotARecording {
        path: path.to_string(),
        what,
    };
    let mut header: std::collections::HashMap<String, String> = Default::default();
    let mut records = Vec::new();
    let mut warnings = Vec::new();
    let mut offset = 0usize;
    let mut version = None;
    let mut line_no = 0usize;
    while offset < bytes.len() {
        let end = bytes[offset..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|i| offset + i);
        let line_end = end.unwrap_or(bytes.len());
        let line = &bytes[offset..line_end];
        let start = offset;
        offset = end.map_or(bytes.len(), |e| e + 1);
        line_no += 1;
        let Ok(text) = std::str::from_utf8(line) else {
            warnings.push(format!("byte {start}: a row that is not text was skipped"));
            continue;
        };
        if let Some(rest) = text.strip_prefix("# ") {
            if let Some((k, v)) = rest.split_once(": ") {
                header.insert(k.to_string(), v.to_string());
            }
            continue;
        }
        let Some(version) = version else {
            if !text.starts_with("tick,") {
                return Err(bad(format!("byte {start}: expected the column line")));
            }
            let v = format_version(&header).map_err(bad)?;
            if v == 1 {
                warnings.push(
                    "format 1 does not hold the estimator's sign per tick: its commands are \
                     learned as sent (on a board the estimator found reversed somewhere, that \
                     region is taught with the other sign)"
                        .to_string(),
                );
            }
            version = Some(v);
            continue;
        };
        match Record::decode(text, version) {
            // A number that is not finite would reach a learner through pretraining.
            Some(r) if !r.is_finite() => warnings.push(format!(
                "line {line_no} (byte {start}): a row with a non-finite number was skipped"
            )),
            Some(r) => records.push(r),
            None if end.is_none() => warnings.push(format!(
                "byte {start}: the file ends inside a row (cut short); loaded the {} rows before it",
                records.len()
            )),
            None => warnings.push(format!("byte {start}: a corrupted row was skipped")),
        }
    }
    let Some(version) = version else {
        // Without a column line, a missing or foreign format is the likelier fault to name.
        format_version(&header).map_err(bad)?;
        return Err(bad("no column line".into()));
    };
    let get = |k: &str| {
        header
            .get(k)
            .cloned()
            .ok_or_else(|| bad(format!("the header has no {k:?}")))
    };
    let loop_hz: f64 = get("loop_hz")?
        .parse()
        .ok()
        .filter(|hz: &f64| hz.is_finite() && *hz > 0.0)
        .ok_or_else(|| bad("loop_hz is not a positive number".into()))?;
    Ok(Recording {
        header: Header {
            program: get("program")?,
            level: get("level")?,
            level_hash: get("level_hash")?,
            loop_hz,
            scenario: get("scenario")?,
            sensing: get("sensing")?,
            controller: get("controller")?,
            date: get("date")?,
        },
        version,
        records,
        warnings,
    })
}

/// The version in the header's format line, if this build reads it.
fn format_version(header: &std::collections::HashMap<String, String>) -> Result<u32, String> {
    let format = header.get("format").ok_or("no format line")?;
    format
        .strip_prefix(FORMAT)
        .and_then(|v| v.trim().parse::<u32>().ok())
        .filter(|v| (OLDEST_VERSION..=VERSION).contains(v))
        .ok_or_else(|| {
            format!("format {format:?}, this build reads {FORMAT} {OLDEST_VERSION} to {VERSION}")
        })
}

/// Reads the recording at `path`.
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_recording(&path.display().to_string(), &bytes)
}
