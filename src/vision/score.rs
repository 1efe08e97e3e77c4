//! How the pipeline did over a folder of rendered frames against their truth: the detection
//! rate among frames with the ball visible, the RMS error of the detections, and the false
//! detections where it was hidden.

/// The tally so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DetectionScore {
    pub visible: usize,
    pub detected: usize,
    pub false_detections: usize,
    squared_error: f64,
}

impl DetectionScore {
    /// Frame `k`'s detection `found` against its truth row (`frame,time_s,x_m,y_m,visible`);
    /// frame 0 only starts the background model.
    pub fn add(&mut self, k: usize, truth: &[f64], found: Option<[f64; 2]>) {
        if k == 0 || truth.len() < 5 {
            return;
        }
        if truth[4] > 0.5 {
            self.visible += 1;
            if let Some(p) = found {
                self.detected += 1;
                self.squared_error += (p[0] - truth[2]).powi(2) + (p[1] - truth[3]).powi(2);
            }
        } else if found.is_some() {
            self.false_detections += 1;
        }
    }

    /// The summary's lines.
    pub fn lines(&self) -> [String; 3] {
        [
            format!(
                "# detection rate: {:.2} % ({} of {} frames with the ball visible)",
                100.0 * self.detected as f64 / self.visible.max(1) as f64,
                self.detected,
                self.visible
            ),
            format!(
                "# RMS error: {:.3} mm",
                1e3 * (self.squared_error / self.detected.max(1) as f64).sqrt()
            ),
            format!("# false detections: {}", self.false_detections),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detections_are_scored_against_the_truth_after_the_first_frame() {
        let mut s = DetectionScore::default();
        s.add(0, &[0.0, 0.0, 0.1, 0.1, 1.0], None);
        s.add(1, &[1.0, 0.02, 0.1, 0.1, 1.0], Some([0.101, 0.1]));
        s.add(2, &[2.0, 0.04, 0.1, 0.1, 1.0], None);
        s.add(3, &[3.0, 0.06, 0.1, 0.1, 0.0], Some([0.2, 0.2]));
        assert_eq!((s.visible, s.detected, s.false_detections), (2, 1, 1));
        assert_eq!(s.lines()[1], "# RMS error: 1.000 mm");
        assert!(s.lines()[0].starts_with("# detection rate: 50.00 %"));
    }
}
