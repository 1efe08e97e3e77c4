//! A session recording as identification data: each tick's command and measured position.

use super::Recording;
use crate::estimation::{AxisLog, SysidLog};

impl Recording {
    /// The ticks as identification data, the measurements lagging by `latency` ticks; `None`
    /// when there are too few ticks or no loop rate.
    pub fn sysid_log(&self, latency: usize) -> Option<SysidLog> {
        if self.records.len() < 2 || self.header.loop_hz <= 0.0 {
            return None;
        }
        let mut log = SysidLog {
            period_s: 1.0 / self.header.loop_hz,
            stamped_lag_ticks: latency,
            outer: AxisLog::default(),
            inner: AxisLog::default(),
        };
        for r in &self.records {
            for (i, axis) in [&mut log.outer, &mut log.inner].into_iter().enumerate() {
                axis.u.push(if r.u[i].is_finite() { r.u[i] } else { 0.0 });
                axis.y
                    .push(r.measured.map(|m| m[i]).filter(|v| v.is_finite()));
            }
        }
        Some(log)
    }
}
