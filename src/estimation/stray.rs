//! Stray tracks in an identification log: a camera that mistakes something for the ball does so
//! for a few frames in a row, far from it. The identification's cost is a sum of squared
//! prediction errors, which a burst of 100 mm errors among ones of half a millimetre outweighs
//! (through the webcam, ten such frames at an excitation's start moved the outer axis's K₂ by
//! 15 %). The measurements split where the ball would have had to jump faster than a ball rolls;
//! the short pieces between such jumps are the strays.

use super::sysid::SysidLog;

/// Faster than this between two measurements is a jump, not the ball rolling, m/s.
const JUMP_SPEED: f64 = 0.5;
/// Slack on a jump's distance for the measurements' noise, metres.
const JUMP_SLACK_M: f64 = 0.01;
/// A track of fewer measurements than this between jumps is a stray (a lost ball put back
/// starts a long one).
const SHORTEST_TRACK: usize = 25;

/// `log` without the measurements of stray tracks, and how many it dropped.
pub fn without_stray_tracks(log: &SysidLog) -> (SysidLog, usize) {
    let n = log.outer.y.len().min(log.inner.y.len());
    let seen: Vec<(usize, [f64; 2])> = (0..n)
        .filter_map(|k| Some((k, [log.outer.y[k]?, log.inner.y[k]?])))
        .collect();
    let mut tracks: Vec<Vec<usize>> = Vec::new();
    for (i, &(k, p)) in seen.iter().enumerate() {
        let jump = i > 0 && {
            let (j, q) = seen[i - 1];
            let reach = JUMP_SPEED * (k - j) as f64 * log.period_s + JUMP_SLACK_M;
            (p[0] - q[0]).hypot(p[1] - q[1]) > reach
        };
        match tracks.last_mut() {
            Some(track) if !jump => track.push(k),
            _ => tracks.push(vec![k]),
        }
    }
    let mut out = log.clone();
    let mut dropped = 0;
    for track in tracks.iter().filter(|t| t.len() < SHORTEST_TRACK) {
        for &k in track {
            out.outer.y[k] = None;
            out.inner.y[k] = None;
            dropped += 1;
        }
    }
    (out, dropped)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::sysid::AxisLog;

    /// A ball rolling steadily, seen every tick, but for ten frames on something 0.1 m away, and
    /// later put back elsewhere: the ten are dropped, the rest kept.
    #[test]
    fn a_short_burst_far_off_is_dropped_and_a_new_start_is_kept() {
        let n = 300;
        let mut x: Vec<Option<f64>> = (0..n).map(|k| Some(0.05 + 0.001 * k as f64)).collect();
        for v in &mut x[100..110] {
            *v = v.map(|v| v + 0.1);
        }
        // Put back at the start after a gap.
        for v in &mut x[200..205] {
            *v = None;
        }
        for (k, v) in x.iter_mut().enumerate().skip(205) {
            *v = Some(0.05 + 0.0005 * (k - 205) as f64);
        }
        let y: Vec<Option<f64>> = x.iter().map(|v| v.map(|_| 0.1)).collect();
        let log = SysidLog {
            period_s: 0.02,
            stamped_lag_ticks: 0,
            outer: AxisLog {
                u: vec![0.0; n],
                y: x.clone(),
            },
            inner: AxisLog { u: vec![0.0; n], y },
        };
        let (clean, dropped) = without_stray_tracks(&log);
        assert_eq!(dropped, 10);
        assert!(clean.outer.y[100..110].iter().all(Option::is_none));
        assert_eq!(clean.outer.y[99], x[99]);
        assert_eq!(clean.outer.y[110], x[110]);
        assert_eq!(clean.outer.y[250], x[250]);
        assert_eq!(without_stray_tracks(&clean).1, 0);
    }
}
