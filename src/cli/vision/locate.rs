//! `labyrinth vision locate --image FILE`: the four markers of one photo and their homography.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use labyrinth::level::find_level;
use labyrinth::vision::locate::locate;
use labyrinth::vision::{MarkerState, VisionConfig};

pub(super) fn locate_markers(
    image: &Path,
    level: &str,
    config: VisionConfig,
) -> anyhow::Result<ExitCode> {
    let level = find_level(level)?;
    let frame = labyrinth::camera::Frame::open(image)
        .with_context(|| format!("reading {}", image.display()))?;
    let found = locate(&frame, config, &level);
    for (k, (state, at)) in found.markers.iter().enumerate() {
        let [x, y] = level.markers.get(k).copied().unwrap_or([f64::NAN; 2]);
        match at {
            Some([u, v]) => {
                println!("marker {k} (board {x:.3}, {y:.3} m): {state:?} at ({u:.1}, {v:.1}) px")
            }
            None => println!("marker {k} (board {x:.3}, {y:.3} m): {state:?}"),
        }
    }
    match &found.homography {
        Some(h) => {
            println!("homography, board metres to image pixels:");
            for r in 0..3 {
                let row = h.0.row(r);
                println!("  {:12.4} {:12.4} {:12.4}", row[0], row[1], row[2]);
            }
        }
        None => println!("no homography: fewer than four markers were found"),
    }
    if let Some(f) = found.focal_px {
        println!("focal length from the markers: {f:.1} px");
    }
    let seen = found
        .markers
        .iter()
        .filter(|(s, _)| *s == MarkerState::Seen)
        .count();
    Ok(if seen == 4 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
