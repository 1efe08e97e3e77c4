//! `DIR/camera.ron` beside rendered frames: what rendered them (the level, the synthetic
//! camera, the frame rate), so that `vision run` can read them back and a calibration can be
//! checked against the camera that drew them (the pipeline never reads it).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::SyntheticConfig;
use crate::ron_file::{FileError, read_ron, write_ron};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RenderedScene {
    pub level: String,
    pub camera: SyntheticConfig,
    pub fps: f64,
}

impl RenderedScene {
    /// Writes `dir/camera.ron`.
    pub fn write(&self, dir: &Path) -> Result<(), FileError> {
        write_ron(
            &dir.join("camera.ron"),
            self,
            ron::ser::PrettyConfig::default(),
        )
    }

    /// Reads `dir/camera.ron`.
    pub fn read(dir: &Path) -> Result<RenderedScene, FileError> {
        read_ron(&dir.join("camera.ron"))
    }
}
