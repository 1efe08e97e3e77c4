//! The camera's error in the loop: each frame's detection against the position the synthetic
//! camera drew (the ball's mean over the exposure). What `eval --sensing vision` reports, so that
//! the simulated sensor's error model (`SensingConfig::realistic`) can be checked against the
//! pipeline it stands in for. Plain Rust.

/// A detection this far from the truth is a false one (another blob, a ball mid-fall), counted
/// apart and kept out of the statistics, which describe the detector when it sees the ball.
pub const OUTLIER_M: f64 = 0.003;

/// Running sums of the detections' errors.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraErrorLog {
    /// Frames that showed the ball.
    frames: u64,
    /// Of those, frames with a detection within [`OUTLIER_M`].
    detected: u64,
    /// Detections farther off than [`OUTLIER_M`], or where no ball was shown.
    outliers: u64,
    sum: [f64; 2],
    sum_sq: [f64; 2],
}

/// Per axis (x, y) in millimetres: the constant part of the error, its spread about it, and
/// both together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraErrorSummary {
    pub frames: u64,
    pub detected: u64,
    pub outliers: u64,
    pub bias_mm: [f64; 2],
    pub sd_mm: [f64; 2],
    pub rms_mm: [f64; 2],
}

impl CameraErrorLog {
    /// One frame: where the camera drew the ball (`None`: not shown) and what was detected.
    pub fn add(&mut self, truth: Option<[f64; 2]>, detected: Option<[f64; 2]>) {
        let detected = detected.filter(|p| p.iter().all(|v| v.is_finite()));
        let Some(truth) = truth.filter(|p| p.iter().all(|v| v.is_finite())) else {
            self.outliers += u64::from(detected.is_some());
            return;
        };
        self.frames += 1;
        let Some(p) = detected else { return };
        let e = [p[0] - truth[0], p[1] - truth[1]];
        if e[0].hypot(e[1]) > OUTLIER_M {
            self.outliers += 1;
            return;
        }
        self.detected += 1;
        for (i, e) in e.into_iter().enumerate() {
            self.sum[i] += e;
            self.sum_sq[i] += e * e;
        }
    }

    /// Adds `other`'s frames to these (the logs of several runs or cells, pooled).
    pub fn merge(&mut self, other: &CameraErrorLog) {
        self.frames += other.frames;
        self.detected += other.detected;
        self.outliers += other.outliers;
        for i in 0..2 {
            self.sum[i] += other.sum[i];
            self.sum_sq[i] += other.sum_sq[i];
        }
    }

    /// The statistics so far; `None` before the first detection.
    pub fn summary(&self) -> Option<CameraErrorSummary> {
        if self.detected == 0 {
            return None;
        }
        let n = self.detected as f64;
        let bias = self.sum.map(|s| s / n);
        let mean_sq = self.sum_sq.map(|s| s / n);
        let mm = 1000.0;
        Some(CameraErrorSummary {
            frames: self.frames,
            detected: self.detected,
            outliers: self.outliers,
            bias_mm: bias.map(|b| b * mm),
            sd_mm: [0, 1].map(|i| (mean_sq[i] - bias[i] * bias[i]).max(0.0).sqrt() * mm),
            rms_mm: mean_sq.map(|m| m.sqrt() * mm),
        })
    }
}

impl std::fmt::Display for CameraErrorSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "camera error, detection vs drawn ball (x / y): bias {:+.3} / {:+.3} mm, SD {:.3} / \
             {:.3} mm, RMS {:.3} / {:.3} mm; detected in {} of {} frames, {} false (> {} mm off)",
            self.bias_mm[0],
            self.bias_mm[1],
            self.sd_mm[0],
            self.sd_mm[1],
            self.rms_mm[0],
            self.rms_mm[1],
            self.detected,
            self.frames,
            self.outliers,
            OUTLIER_M * 1000.0
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_and_spread_are_told_apart() {
        let mut log = CameraErrorLog::default();
        for k in 0..100 {
            let wobble = if k % 2 == 0 { 0.0001 } else { -0.0001 };
            log.add(
                Some([0.1, 0.1]),
                Some([0.1 + 0.0002 + wobble, 0.1 - 0.0001]),
            );
        }
        let s = log.summary().unwrap();
        assert_eq!((s.frames, s.detected, s.outliers), (100, 100, 0));
        assert!((s.bias_mm[0] - 0.2).abs() < 1e-9 && (s.bias_mm[1] + 0.1).abs() < 1e-9);
        assert!((s.sd_mm[0] - 0.1).abs() < 1e-9 && s.sd_mm[1] < 1e-6);
        assert!((s.rms_mm[0] - 0.05f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn merged_logs_equal_one_log_of_all_their_frames() {
        type Shown = Option<[f64; 2]>;
        let frames: Vec<(Shown, Shown)> = (0..40)
            .map(|k| {
                let t = [0.01 * k as f64, 0.2 - 0.003 * k as f64];
                let seen = (k % 7 != 0).then(|| [t[0] + 1e-5 * (k % 5) as f64, t[1] - 2e-5]);
                (Some(t), if k == 13 { Some([0.5, 0.5]) } else { seen })
            })
            .collect();
        let mut all = CameraErrorLog::default();
        let (mut first, mut second) = (CameraErrorLog::default(), CameraErrorLog::default());
        for (k, (t, d)) in frames.iter().enumerate() {
            all.add(*t, *d);
            if k < 25 {
                first.add(*t, *d)
            } else {
                second.add(*t, *d)
            }
        }
        first.merge(&second);
        let (a, b) = (all.summary().unwrap(), first.summary().unwrap());
        assert_eq!((a.frames, a.detected, a.outliers), (40, 33, 1));
        assert_eq!((b.frames, b.detected, b.outliers), (40, 33, 1));
        for i in 0..2 {
            assert!((a.bias_mm[i] - b.bias_mm[i]).abs() < 1e-9);
            assert!((a.sd_mm[i] - b.sd_mm[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn misses_and_false_detections_are_counted_not_averaged() {
        let mut log = CameraErrorLog::default();
        assert_eq!(log.summary(), None);
        log.add(Some([0.1, 0.1]), Some([0.1, 0.1]));
        log.add(Some([0.1, 0.1]), None);
        log.add(Some([0.1, 0.1]), Some([0.12, 0.1]));
        log.add(None, Some([0.05, 0.05]));
        log.add(None, None);
        log.add(Some([0.1, 0.1]), Some([f64::NAN, 0.1]));
        let s = log.summary().unwrap();
        assert_eq!((s.frames, s.detected, s.outliers), (4, 1, 2));
        assert_eq!(s.rms_mm, [0.0, 0.0]);
    }
}
