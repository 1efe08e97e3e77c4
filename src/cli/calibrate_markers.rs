//! `labyrinth calibrate markers --image FILE`: the marker colours of the user's board from one
//! photo, checked and saved in the hardware config.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use labyrinth::hardware::HardwareConfig;
use labyrinth::level::find_level;
use labyrinth::vision::locate::locate;
use labyrinth::vision::marker_hues::find_marker_hues;
use labyrinth::vision::{MarkerColours, MarkerState, VisionConfig};

pub(super) fn markers(
    image: &Path,
    level: &str,
    config: Option<PathBuf>,
    dry_run: bool,
) -> anyhow::Result<ExitCode> {
    let level = find_level(level)?;
    let frame = labyrinth::camera::Frame::open(image)
        .with_context(|| format!("reading {}", image.display()))?;
    let found =
        find_marker_hues(&frame, &level).with_context(|| format!("in {}", image.display()))?;
    for (k, spot) in found.spots.iter().enumerate() {
        let [x, y] = level.markers[k];
        println!(
            "marker {k} (board {x:.3}, {y:.3} m): hue {:.0}°, saturation {:.2}, value {:.0}, \
             {} px at ({:.1}, {:.1})",
            spot.hue_deg, spot.saturation, spot.value, spot.pixels, spot.centre[0], spot.centre[1]
        );
    }
    if let MarkerColours::Hues {
        tolerance_deg,
        min_saturation,
        min_value,
        ..
    } = found.colours
    {
        println!(
            "tolerance ±{tolerance_deg:.0}°, saturation ≥ {min_saturation:.2}, value ≥ {min_value:.0}"
        );
    }
    let vision = VisionConfig {
        markers: found.colours,
        ..VisionConfig::default()
    };
    let seen = locate(&frame, vision, &level)
        .markers
        .iter()
        .filter(|m| m.0 == MarkerState::Seen)
        .count();
    if seen < 4 {
        println!("with these colours the vision finds {seen} of the 4 markers: not saved");
        return Ok(ExitCode::FAILURE);
    }
    println!("with these colours the vision finds all 4 markers");
    if dry_run {
        return Ok(ExitCode::SUCCESS);
    }
    let Some(path) = config.or_else(HardwareConfig::default_path) else {
        anyhow::bail!("no config folder: pass --config FILE");
    };
    let (mut hardware, _) = HardwareConfig::load(&path)?;
    hardware.vision.markers = found.colours;
    hardware.save(&path)?;
    println!("saved in {}", path.display());
    Ok(ExitCode::SUCCESS)
}
