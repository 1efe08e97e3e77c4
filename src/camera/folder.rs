//! Frames from a folder of image files (a recording or a dataset), in file-name order.

use std::path::{Path, PathBuf};

use super::{Frame, FrameSource};

pub struct ImageFolder {
    files: Vec<PathBuf>,
    next: usize,
    period_s: f64,
}

impl ImageFolder {
    /// The PNG files of `dir`, played at `fps` frames per second.
    pub fn open(dir: &Path, fps: f64) -> std::io::Result<ImageFolder> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        Ok(ImageFolder {
            files,
            next: 0,
            period_s: 1.0 / fps,
        })
    }

    pub fn len(&self) -> usize {
        self.files.len()
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}

impl FrameSource for ImageFolder {
    fn next_frame(&mut self) -> Option<Frame> {
        while let Some(path) = self.files.get(self.next) {
            self.next += 1;
            match image::open(path) {
                Ok(img) => {
                    let rgb = img.to_rgb8();
                    let (width, height) = rgb.dimensions();
                    return Some(Frame {
                        width,
                        height,
                        rgb: rgb.into_raw(),
                        time_s: (self.next - 1) as f64 * self.period_s,
                    });
                }
                // An unreadable file is skipped with a warning, not fatal for the run.
                Err(e) => eprintln!("warning: {}: {e}; skipped", path.display()),
            }
        }
        None
    }
}
