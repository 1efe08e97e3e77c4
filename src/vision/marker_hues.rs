//! The marker colours of a board marked with whatever the builder had, found from one photo
//! (`labyrinth calibrate markers`): the vivid, compact spots of the image, four of distinct hue,
//! assigned to the level's markers by where they lie, as the camera sees the board from the
//! player's side (the board's lower-left corner at the image's lower left).

use super::markers::{MarkerColours, hsv};
use crate::camera::Frame;
use crate::level::Level;

/// Pixels at least this saturated (0–1) and bright (0–255) may be a marker's.
const VIVID_SATURATION: f64 = 0.45;
const VIVID_VALUE: f64 = 70.0;
/// Neighbouring vivid pixels within this many degrees of hue are one spot.
const SPOT_HUE_DEG: f64 = 25.0;
/// A marker's spot: at least this many pixels, and filling at least this share of its
/// bounding box, no more than this elongated (a printed line is not a marker).
const MIN_PIXELS: usize = 12;
const MIN_FILL: f64 = 0.45;
const MAX_ELONGATION: f64 = 3.0;
/// A marker covers at most this share of the picture (a board's frame or a wall is no marker).
const MAX_SHARE: f64 = 0.01;
/// Two markers' hues at least this far apart, degrees.
const DISTINCT_DEG: f64 = 30.0;

/// A vivid, compact spot of one hue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spot {
    /// Centroid, pixels.
    pub centre: [f64; 2],
    pub pixels: usize,
    /// Circular mean hue, degrees in [0, 360).
    pub hue_deg: f64,
    /// Medians over the spot's pixels.
    pub saturation: f64,
    pub value: f64,
}

/// What a photo gave: the colours to configure, and each marker's spot (the level's order).
#[derive(Debug, Clone, PartialEq)]
pub struct FoundHues {
    pub colours: MarkerColours,
    pub spots: [Spot; 4],
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum HueError {
    #[error(
        "found {0} marker-like spots of distinct colour, need 4: are all four markers in the \
         picture, well lit and of four clearly different colours?"
    )]
    TooFewSpots(usize),
    #[error("the level has {0} markers; four are needed")]
    Markers(usize),
}

/// The four markers' hues in `frame` of a board with `level`'s markers.
pub fn find_marker_hues(frame: &Frame, level: &Level) -> Result<FoundHues, HueError> {
    if level.markers.len() != 4 {
        return Err(HueError::Markers(level.markers.len()));
    }
    let mut spots = vivid_spots(frame);
    spots.sort_by_key(|s| std::cmp::Reverse(s.pixels));
    // The largest spots of distinct hue.
    let mut chosen: Vec<Spot> = Vec::new();
    for s in spots {
        if chosen.len() < 4
            && chosen
                .iter()
                .all(|c| hue_gap(c.hue_deg, s.hue_deg) >= DISTINCT_DEG)
        {
            chosen.push(s);
        }
    }
    if chosen.len() < 4 {
        return Err(HueError::TooFewSpots(chosen.len()));
    }
    // Each marker to the spot in its direction from the middle: the board's y is the image's
    // up.
    let mean = |f: &dyn Fn(usize) -> f64| (0..4).map(f).sum::<f64>() / 4.0;
    let (bx, by) = (
        mean(&|k| level.markers[k][0]),
        mean(&|k| level.markers[k][1]),
    );
    let (su, sv) = (
        mean(&|k| chosen[k].centre[0]),
        mean(&|k| chosen[k].centre[1]),
    );
    let mut left: Vec<Spot> = chosen;
    let spots: [Spot; 4] = std::array::from_fn(|k| {
        let m = level.markers[k];
        let want = (-(m[1] - by)).atan2(m[0] - bx);
        let best = (0..left.len())
            .min_by(|&i, &j| {
                let at = |s: &Spot| (s.centre[1] - sv).atan2(s.centre[0] - su);
                angle_gap(at(&left[i]), want).total_cmp(&angle_gap(at(&left[j]), want))
            })
            .expect("four spots for four markers");
        left.swap_remove(best)
    });
    let hues_deg = spots.map(|s| s.hue_deg);
    let mut closest = f64::INFINITY;
    for i in 0..4 {
        for j in i + 1..4 {
            closest = closest.min(hue_gap(hues_deg[i], hues_deg[j]));
        }
    }
    let colours = MarkerColours::Hues {
        hues_deg,
        // Half-way to the nearest other marker's hue, at most 20°.
        tolerance_deg: (0.45 * closest).min(20.0),
        min_saturation: 0.6 * spots.iter().map(|s| s.saturation).fold(1.0, f64::min),
        min_value: 0.5 * spots.iter().map(|s| s.value).fold(255.0, f64::min),
    };
    Ok(FoundHues { colours, spots })
}

/// The image's vivid spots of one colour: grown from the most vivid pixels over neighbours
/// within [`SPOT_HUE_DEG`] of the seed's hue and a third of its brightness (so a bright orange
/// marker stays apart from a dim brown frame of the same hue, and soft edges do not chain one
/// colour into the next).
pub fn vivid_spots(frame: &Frame) -> Vec<Spot> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let pixels: Vec<Option<(f64, f64, f64)>> = frame
        .rgb
        .chunks_exact(3)
        .map(|p| {
            let (hue, s, v) = hsv([p[0], p[1], p[2]]);
            (s >= VIVID_SATURATION && v >= VIVID_VALUE).then_some((hue, s, v))
        })
        .collect();
    let mut seeds: Vec<usize> = (0..w * h).filter(|&i| pixels[i].is_some()).collect();
    let vividness = |i: usize| pixels[i].map_or(0.0, |p| p.1 * p.2);
    seeds.sort_by(|&a, &b| vividness(b).total_cmp(&vividness(a)));
    let mut seen = vec![false; w * h];
    let mut spots = Vec::new();
    let mut stack = Vec::new();
    for start in seeds {
        if seen[start] {
            continue;
        }
        let Some((seed_hue, _, seed_value)) = pixels[start] else {
            continue;
        };
        seen[start] = true;
        stack.push(start);
        let mut members: Vec<usize> = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(i);
            let (x, y) = (i % w, i / w);
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if !seen[j]
                    && let Some((hue, _, value)) = pixels[j]
                    && hue_gap(hue, seed_hue) <= SPOT_HUE_DEG
                    && (value - seed_value).abs() <= seed_value / 3.0
                {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if members.len() as f64 <= MAX_SHARE * (w * h) as f64
            && let Some(spot) = spot_of(&members, &pixels, w)
        {
            spots.push(spot);
        }
    }
    spots
}

/// The spot `members` make, if it is compact enough to be a marker.
fn spot_of(members: &[usize], pixels: &[Option<(f64, f64, f64)>], w: usize) -> Option<Spot> {
    if members.len() < MIN_PIXELS {
        return None;
    }
    let (mut x0, mut x1, mut y0, mut y1) = (usize::MAX, 0, usize::MAX, 0);
    let (mut sx, mut sy, mut hc, mut hs) = (0.0, 0.0, 0.0, 0.0);
    let mut sats = Vec::with_capacity(members.len());
    let mut vals = Vec::with_capacity(members.len());
    for &i in members {
        let (x, y) = (i % w, i / w);
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        sx += x as f64;
        sy += y as f64;
        let (hue, s, v) = pixels[i]?;
        let (sin, cos) = hue.to_radians().sin_cos();
        hs += sin;
        hc += cos;
        sats.push(s);
        vals.push(v);
    }
    let (bw, bh) = ((x1 - x0 + 1) as f64, (y1 - y0 + 1) as f64);
    let fill = members.len() as f64 / (bw * bh);
    if fill < MIN_FILL || bw.max(bh) / bw.min(bh) > MAX_ELONGATION {
        return None;
    }
    let n = members.len() as f64;
    Some(Spot {
        centre: [sx / n + 0.5, sy / n + 0.5],
        pixels: members.len(),
        hue_deg: hs.atan2(hc).to_degrees().rem_euclid(360.0),
        saturation: median(&mut sats),
        value: median(&mut vals),
    })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Degrees between two hues, 0–180.
fn hue_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// Radians between two directions, 0–π.
fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{BoardView, SyntheticCamera, SyntheticConfig, WebcamPreset};
    use crate::level::find_level;
    use crate::vision::locate::locate;
    use crate::vision::{MarkerState, VisionConfig};

    /// Magenta, cyan, orange and violet markers, photographed by a webcam (noise, drift,
    /// MJPEG): the hues found make `locate` find all four, where the standard colours do not.
    #[test]
    fn the_hues_found_in_a_photo_find_the_builders_markers() {
        for name in ["brio-easy", "brio-hard"] {
            let level = find_level(name).unwrap();
            let colours = [
                [210, 40, 200],
                [40, 200, 210],
                [235, 130, 30],
                [120, 60, 220],
            ];
            let camera = SyntheticConfig {
                marker_colours: colours,
                ..SyntheticConfig::webcam(WebcamPreset::Vga30, 5)
            };
            let frame = SyntheticCamera::new(&level, camera).render(&BoardView::empty());
            let seen = |config: VisionConfig| {
                locate(&frame, config, &level)
                    .markers
                    .iter()
                    .filter(|m| m.0 == MarkerState::Seen)
                    .count()
            };
            assert!(seen(VisionConfig::default()) < 4, "{name}");
            let found = find_marker_hues(&frame, &level).unwrap();
            // Each marker's hue near the colour it was painted.
            for (k, c) in colours.iter().enumerate() {
                let painted = hsv(*c).0;
                assert!(
                    hue_gap(found.spots[k].hue_deg, painted) < 15.0,
                    "{name}, marker {k}: {} vs {painted}",
                    found.spots[k].hue_deg
                );
            }
            let config = VisionConfig {
                markers: found.colours,
                ..VisionConfig::default()
            };
            assert_eq!(seen(config), 4, "{name}: {:?}", found.colours);
        }
    }

    #[test]
    fn a_photo_without_markers_is_refused() {
        let level = find_level("brio-easy").unwrap();
        let frame = Frame {
            width: 64,
            height: 48,
            rgb: vec![128; 64 * 48 * 3],
            time_s: 0.0,
        };
        assert_eq!(
            find_marker_hues(&frame, &level),
            Err(HueError::TooFewSpots(0))
        );
    }
}
