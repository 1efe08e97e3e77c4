//! The inner corners of a printed checkerboard in a camera frame, labelled by their place in
//! the grid (the `calib-targets` crate's ChESS corners and grid labelling).

use calib_targets::chessboard::ChessboardParams;
use calib_targets::detect;
use calib_targets::image::GrayImage;

use super::calibration::View;
use crate::camera::Frame;

/// The checkerboard's corners seen in `frame`, as a calibration view: board points from the
/// grid labels (squares of `square_m`), pixels from the detector. `None` when no board is found.
pub fn checkerboard_view(frame: &Frame, square_m: f64) -> Option<View> {
    let grey: Vec<u8> = frame
        .rgb
        .chunks_exact(3)
        .map(|p| ((p[0] as u32 * 77 + p[1] as u32 * 150 + p[2] as u32 * 29) >> 8) as u8)
        .collect();
    let image = GrayImage::from_raw(frame.width, frame.height, grey)?;
    let found = detect::detect_chessboard(
        &image,
        &detect::default_chess_config(),
        &ChessboardParams::default(),
    )
    .ok()?;
    let mut view = View::default();
    for c in &found.corners {
        let p = [c.position.x as f64, c.position.y as f64];
        if p.iter().all(|v| v.is_finite()) {
            view.board
                .push([c.grid.u as f64 * square_m, c.grid.v as f64 * square_m]);
            view.image.push(p);
        }
    }
    Some(view)
}

/// Calibrates the synthetic camera as a user calibrates a webcam: 40 rendered views of the default
/// checkerboard, their corners found, then [`calibrate`](super::calibration::calibrate). Kept per
/// camera for the process's life (evaluations build many apps with one camera). Why 40:
/// docs/tuning.md#calibrate_synthetic.
pub fn calibrate_synthetic(
    config: &crate::camera::SyntheticConfig,
) -> Result<super::calibration::Calibration, super::calibration::CalibrationError> {
    use crate::camera::checkerboard::{Checkerboard, render_views};
    use std::sync::Mutex;
    type Cache = Vec<(crate::camera::Intrinsics, super::calibration::Calibration)>;
    static CACHE: Mutex<Cache> = Mutex::new(Vec::new());
    let key = config.intrinsics;
    if let Some((_, c)) = CACHE
        .lock()
        .ok()
        .and_then(|cache| cache.iter().find(|(k, _)| *k == key).copied())
    {
        return Ok(c);
    }
    let board = Checkerboard::default();
    let views: Vec<View> = render_views(config, &board, 40)
        .iter()
        .filter_map(|f| checkerboard_view(f, board.square_m))
        .collect();
    let size = (config.intrinsics.width, config.intrinsics.height);
    let c = super::calibration::calibrate(&views, size)?;
    if let Ok(mut cache) = CACHE.lock() {
        cache.push((key, c));
    }
    Ok(c)
}
