//! Reading a RON document from a file, with errors that name the file, line and column.

use std::path::Path;

use serde::de::DeserializeOwned;

/// Reads and parses `path`; a syntax error reads `FILE:LINE:COL: what`.
pub fn read_ron<T: DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    let text =
        std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    ron::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}:{}:{}: {}",
            path.display(),
            e.span.start.line,
            e.span.start.col,
            e.code
        )
    })
}
