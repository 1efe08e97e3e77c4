//! Identification data from a CSV file: `t,u_outer,u_inner,y_outer,y_inner` (seconds, radians,
//! metres; an empty y means no measurement that tick), with a header line or none.

use std::path::Path;

use super::sysid::{AxisLog, SysidLog};
use crate::ron_file::FileError;

/// Reads `path`; the measurements lag their positions by `latency` ticks.
pub fn read_csv(path: &Path, latency: usize) -> Result<SysidLog, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
    let mut log = SysidLog {
        period_s: 0.0,
        stamped_lag_ticks: latency,
        outer: AxisLog::default(),
        inner: AxisLog::default(),
    };
    let mut times = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let bad = |message: String| FileError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            message,
        };
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if line.trim().is_empty()
            || line.starts_with('#')
            || (i == 0 && fields[0].parse::<f64>().is_err())
        {
            continue;
        }
        if fields.len() != 5 {
            return Err(bad(format!(
                "expected 5 columns (t,u_outer,u_inner,y_outer,y_inner), got {}",
                fields.len()
            )));
        }
        let number = |k: usize| -> Result<f64, FileError> {
            fields[k]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(format!(
                        "column {}: {:?} is not a finite number",
                        k + 1,
                        fields[k]
                    ))
                })
        };
        let optional = |k: usize| -> Result<Option<f64>, FileError> {
            if fields[k].is_empty() {
                Ok(None)
            } else {
                number(k).map(Some)
            }
        };
        times.push(number(0)?);
        log.outer.u.push(number(1)?);
        log.inner.u.push(number(2)?);
        log.outer.y.push(optional(3)?);
        log.inner.y.push(optional(4)?);
    }
    if times.len() < 2 {
        return Err(FileError::invalid(path, "no data rows"));
    }
    log.period_s = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    if log.period_s <= 0.0 {
        return Err(FileError::invalid(path, "time must increase"));
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_csv_reads_with_gaps_and_a_bad_line_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        std::fs::write(&path, "t,uo,ui,yo,yi\n0,0.1,0,0.2,\n0.02,0.1,0,,0.3\n").unwrap();
        let log = read_csv(&path, 2).unwrap();
        assert_eq!(log.outer.y, vec![Some(0.2), None]);
        assert_eq!(log.inner.y, vec![None, Some(0.3)]);
        assert!((log.period_s - 0.02).abs() < 1e-12);
        assert_eq!(log.stamped_lag_ticks, 2);
        std::fs::write(&path, "0,0.1,0,0.2,0\n0.02,x,0,0.2,0\n").unwrap();
        let e = read_csv(&path, 1).unwrap_err().to_string();
        assert!(
            e.ends_with("log.csv:2: column 2: \"x\" is not a finite number"),
            "{e}"
        );
    }
}
