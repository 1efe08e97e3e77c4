//! The real board's settings, kept in the user's config directory
//! (`~/.config/labyrinth/hardware.ron` on Linux): servo calibration, vision settings and the
//! safety timings. `labyrinth calibrate` writes it, `labyrinth hardware` reads it.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::servos::Calibration;
use crate::ron_file::{FileError, write_ron};
use crate::vision::VisionConfig;

/// The largest latency a config may assume for frames without a timestamp: inside the
/// estimator's 0.5 s of history (25 ticks at 50 Hz), with 0.1 s to spare for the frame's wait
/// in the slot and the loop's tick, so that such a frame can still be used (a larger value is
/// a mistake: every frame would be too old, and the board held level). It was 0.15 s while the
/// estimator kept 160 ms.
pub const MAX_CAMERA_LATENCY_S: f64 = 0.4;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HardwareConfig {
    pub calibration: Calibration,
    pub vision: VisionConfig,
    /// Seconds without a new camera frame before the board is levelled.
    pub frame_timeout_s: f64,
    /// Seconds the ball may be out of sight before the board is levelled and the run ends.
    pub lost_ball_s: f64,
    /// Seconds between attempts to reopen a lost camera or serial port.
    pub retry_s: f64,
    /// Seconds from the end of a frame's exposure to its arrival, for cameras that send no
    /// timestamp (every V4L2 webcam here; an MJPEG stream with `X-Timestamp` says it per
    /// frame). The estimator corrects the tick the frame was exposed in; 0: stamped at arrival.
    pub camera_latency_s: f64,
}

impl Default for HardwareConfig {
    fn default() -> Self {
        HardwareConfig {
            calibration: Calibration::default(),
            vision: VisionConfig::default(),
            frame_timeout_s: 0.25,
            lost_ball_s: 0.3,
            retry_s: 1.0,
            camera_latency_s: 0.0,
        }
    }
}

impl HardwareConfig {
    /// Where the config lives unless `--config` says otherwise.
    pub fn default_path() -> Option<PathBuf> {
        dirs::config_dir().map(|d| d.join("labyrinth").join("hardware.ron"))
    }

    /// Where `labyrinth calibrate camera` writes the camera's calibration by default.
    pub fn camera_path() -> Option<PathBuf> {
        dirs::config_dir().map(|d| d.join("labyrinth").join("camera.ron"))
    }

    /// Reads `path`; a missing file gives the defaults (and says so), a broken one an error that
    /// names file, line and column.
    pub fn load(path: &Path) -> Result<(HardwareConfig, bool), FileError> {
        if !path.exists() {
            return Ok((HardwareConfig::default(), false));
        }
        let config: HardwareConfig = crate::ron_file::read_ron(path)?;
        config.check().map_err(|e| FileError::invalid(path, e))?;
        Ok((config, true))
    }

    /// Writes `path` (creating its folder), through a temporary file so a crash never leaves
    /// half a config.
    pub fn save(&self, path: &Path) -> Result<(), FileError> {
        self.check().map_err(|e| FileError::invalid(path, e))?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| FileError::io(dir, e))?;
        }
        write_ron(path, self, ron::ser::PrettyConfig::default())
    }

    /// Values that would make the board unsafe or the loop meaningless.
    pub fn check(&self) -> Result<(), String> {
        if let Some(k) = &self.vision.intrinsics {
            k.check().map_err(|e| format!("vision.intrinsics: {e}"))?;
        }
        self.vision
            .markers
            .check()
            .map_err(|e| format!("vision.markers: {e}"))?;
        for (name, a) in [
            ("outer", self.calibration.outer),
            ("inner", self.calibration.inner),
        ] {
            let finite = [a.neutral_us, a.min_us, a.max_us, a.us_per_rad]
                .iter()
                .all(|v| v.is_finite());
            if !(finite && a.min_us <= a.neutral_us && a.neutral_us <= a.max_us) {
                return Err(format!(
                    "calibration.{name}: need min_us ≤ neutral_us ≤ max_us, got {} ≤ {} ≤ {}",
                    a.min_us, a.neutral_us, a.max_us
                ));
            }
            if !(500.0..=2500.0).contains(&a.min_us) || !(500.0..=2500.0).contains(&a.max_us) {
                return Err(format!(
                    "calibration.{name}: pulses must lie within 500–2500 µs"
                ));
            }
            if a.us_per_rad == 0.0 {
                return Err(format!("calibration.{name}.us_per_rad must not be 0"));
            }
        }
        let positive = [
            (
                "calibration.max_rate_us_per_s",
                self.calibration.max_rate_us_per_s,
            ),
            ("frame_timeout_s", self.frame_timeout_s),
            ("lost_ball_s", self.lost_ball_s),
            ("retry_s", self.retry_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive, got {v}"));
            }
        }
        let latency = self.camera_latency_s;
        if !(latency.is_finite() && (0.0..=MAX_CAMERA_LATENCY_S).contains(&latency)) {
            return Err(format!(
                "camera_latency_s must lie within 0–{MAX_CAMERA_LATENCY_S} s, got {latency}"
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saves_and_loads_back_and_refuses_an_unsafe_range() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("hardware.ron");
        assert!(!HardwareConfig::load(&path).unwrap().1);
        let mut c = HardwareConfig::default();
        c.calibration.inner.neutral_us = 1520.0;
        c.calibration.inner.us_per_rad = -600.0;
        c.save(&path).unwrap();
        let (back, found) = HardwareConfig::load(&path).unwrap();
        assert!(found);
        assert_eq!(back, c);
        c.calibration.outer.neutral_us = 2000.0;
        assert!(
            c.save(&path)
                .unwrap_err()
                .to_string()
                .contains("calibration.outer")
        );
    }

    #[test]
    fn a_slow_webcams_latency_is_taken_and_one_the_estimator_cannot_use_refused() {
        let with = |latency| HardwareConfig {
            camera_latency_s: latency,
            ..HardwareConfig::default()
        };
        assert!(with(0.3).check().is_ok());
        for bad in [0.6, -0.01, f64::NAN] {
            let e = with(bad).check().unwrap_err();
            assert!(e.contains("camera_latency_s"), "{e}");
        }
    }

    #[test]
    fn a_broken_file_names_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("hardware.ron");
        std::fs::write(&path, "(\n  lost_ball_s: 0.3,\n  retry_s: oops,\n)").unwrap();
        let e = HardwareConfig::load(&path).unwrap_err().to_string();
        assert!(e.contains("hardware.ron:3:"), "{e}");
    }
}
