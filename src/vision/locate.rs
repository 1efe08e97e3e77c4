//! The markers of one photo (`labyrinth vision locate --image FILE`): where each is in the
//! image, and the homography they give, so a user can check a photo of their own board (its
//! marker colours, the camera's view) before wiring anything.

use super::homography::Homography;
use super::markers::MarkerState;
use super::pipeline::{Vision, VisionConfig};
use crate::camera::Frame;
use crate::level::Level;

/// What one photo shows of the markers.
#[derive(Debug, Clone)]
pub struct Located {
    /// Per marker (in the level's order): whether it was seen, and where, pixels.
    pub markers: [(MarkerState, Option<[f64; 2]>); 4],
    /// Board (metres) to image (pixels), from the seen markers; `None` with fewer than four.
    pub homography: Option<Homography>,
    /// The focal length the homography implies without a calibration, pixels.
    pub focal_px: Option<f64>,
}

/// Finds `level`'s markers in `frame` with `config` (its marker colours and calibration).
pub fn locate(frame: &Frame, config: VisionConfig, level: &Level) -> Located {
    let mut vision = Vision::new(config, level.surface, &level.markers);
    // A marker rejected as out of place is looked for where the others put it in the next
    // frame: here, the same photo again.
    let mut detection = vision.process(frame);
    for _ in 0..2 {
        if !detection.markers.contains(&MarkerState::Rejected) {
            break;
        }
        detection = vision.process(frame);
    }
    let pixels = vision.marker_pixels();
    Located {
        markers: std::array::from_fn(|k| (detection.markers[k], pixels[k])),
        homography: vision.homography().cloned(),
        focal_px: vision.estimated_focal_length(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{BoardView, SyntheticCamera, SyntheticConfig};
    use crate::level::find_level;
    use crate::vision::MarkerColours;

    /// A board marked magenta, cyan, orange and violet: the standard colours find none of its
    /// markers, the same hues set in the configuration find all four, and the homography puts
    /// each where it projects.
    #[test]
    fn markers_of_the_builders_colours_are_found_when_the_configuration_names_them() {
        let level = find_level("brio-easy").unwrap();
        let camera = SyntheticConfig {
            marker_colours: [
                [210, 40, 200],
                [40, 200, 210],
                [235, 130, 30],
                [120, 60, 220],
            ],
            noise: 0.0,
            shake: 0.0,
            ..SyntheticConfig::default()
        };
        let view = BoardView::empty();
        let frame = SyntheticCamera::new(&level, camera).render(&view);
        let standard = locate(&frame, VisionConfig::default(), &level);
        let seen = |l: &Located| {
            l.markers
                .iter()
                .filter(|m| m.0 == MarkerState::Seen)
                .count()
        };
        assert!(seen(&standard) < 4, "{:?}", standard.markers);
        let config = VisionConfig {
            markers: MarkerColours::Hues {
                hues_deg: [303.0, 183.0, 27.0, 263.0],
                tolerance_deg: 20.0,
                min_saturation: 0.5,
                min_value: 100.0,
            },
            ..VisionConfig::default()
        };
        let found = locate(&frame, config, &level);
        assert_eq!(seen(&found), 4, "{:?}", found.markers);
        let h = found.homography.expect("four markers give a homography");
        for (k, m) in level.markers.iter().enumerate() {
            let at = found.markers[k].1.unwrap();
            let p = h.0 * nalgebra::Vector3::new(m[0], m[1], 1.0);
            let (u, v) = (p.x / p.z, p.y / p.z);
            assert!(
                (u - at[0]).hypot(v - at[1]) < 1.0,
                "marker {k}: {at:?} vs ({u}, {v})"
            );
        }
    }
}
