//! Numeric CSV tables (for datasets and logs): comma-separated numbers, an optional header line,
//! and errors that name the file, line and column.

use std::path::Path;

/// A table of finite numbers, one row per data line.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub header: Option<Vec<String>>,
    pub rows: Vec<Vec<f64>>,
    /// Line number (from 1) of each row in the file.
    pub lines: Vec<usize>,
}

#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}: column {column}: {text:?} is not a finite number")]
    NotANumber {
        file: String,
        line: usize,
        column: usize,
        text: String,
    },
    #[error("{file}:{line}: has {got} columns, expected {expected}")]
    Width {
        file: String,
        line: usize,
        got: usize,
        expected: usize,
    },
    #[error("{file}: no data rows")]
    Empty { file: String },
}

/// Parses CSV text. The first line is a header when any of its fields is not a number.
pub fn parse_table(text: &str, origin: &str) -> Result<Table, TableError> {
    let mut header = None;
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut width = None;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        let parsed: Vec<Option<f64>> = fields
            .iter()
            .map(|f| f.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        if rows.is_empty()
            && header.is_none()
            && parsed.iter().any(|p| p.is_none())
            && fields.iter().any(|f| f.parse::<f64>().is_err())
        {
            header = Some(fields.iter().map(|f| f.to_string()).collect());
            width = Some(fields.len());
            continue;
        }
        let expected = *width.get_or_insert(fields.len());
        if fields.len() != expected {
            return Err(TableError::Width {
                file: origin.into(),
                line: line_no,
                got: fields.len(),
                expected,
            });
        }
        let mut row = Vec::with_capacity(fields.len());
        for (k, (p, f)) in parsed.iter().zip(&fields).enumerate() {
            match p {
                Some(v) => row.push(*v),
                None => {
                    return Err(TableError::NotANumber {
                        file: origin.into(),
                        line: line_no,
                        column: k + 1,
                        text: f.to_string(),
                    });
                }
            }
        }
        rows.push(row);
        lines.push(line_no);
    }
    if rows.is_empty() {
        return Err(TableError::Empty {
            file: origin.into(),
        });
    }
    Ok(Table {
        header,
        rows,
        lines,
    })
}

pub fn read_table(path: &Path) -> Result<Table, TableError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TableError::Io {
        file: origin.clone(),
        source,
    })?;
    parse_table(&text, &origin)
}

impl Table {
    pub fn width(&self) -> usize {
        self.rows[0].len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_rows_and_errors() {
        let t = parse_table("x1,x2,y\n1,2,3\n\n4, 5 ,6\n", "d.csv").unwrap();
        assert_eq!(t.header.as_ref().unwrap(), &["x1", "x2", "y"]);
        assert_eq!(t.rows, vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
        assert_eq!(t.lines, vec![2, 4]);
        let e = parse_table("1,2\n3,x\n", "d.csv").unwrap_err().to_string();
        assert_eq!(
            e,
            "d.csv:2: column 2: \"x\" is not a number"
                .replace("is not a number", "is not a finite number")
        );
        let e = parse_table("1,2\n3\n", "d.csv").unwrap_err().to_string();
        assert_eq!(e, "d.csv:2: has 1 columns, expected 2");
        let e = parse_table("1,NaN\n", "d.csv").unwrap_err().to_string();
        assert!(e.contains("d.csv:1: column 2"), "{e}");
        assert!(parse_table("a,b\n", "d.csv").is_err());
    }
}
