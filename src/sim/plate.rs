//! The plate's geometry in its own frame (the board frame, z up, top surface at z = 0): the
//! playing surface as a triangle mesh with real circular holes, and the slope of its
//! unevenness.

use crate::level::{Level, Unevenness};

/// Sides of the polygon that stands for a hole's circle.
const HOLE_SIDES: usize = 24;

/// Margin of plate kept around a hole inside its mesh patch, metres.
const PATCH_MARGIN: f64 = 0.003;

/// The playing surface, split for fast contacts: small triangle-mesh patches around the holes
/// (which need the exact circular openings) and axis-aligned rectangles for the rest (a ball on
/// a box is far cheaper to collide than on a mesh). All pieces are flush at z = 0.
#[derive(Debug, Clone, Default)]
pub struct SurfacePieces {
    /// Rectangles [x0, y0, x1, y1] of solid plate.
    pub rectangles: Vec<[f64; 4]>,
    /// Vertices and counter-clockwise triangles of the patches around holes.
    pub vertices: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

pub fn surface_pieces(level: &Level) -> SurfacePieces {
    let patches = hole_patches(level);
    let mut pieces = SurfacePieces::default();
    let mut earcut = earcut::Earcut::new();
    for (rect, holes) in &patches {
        let base = pieces.vertices.len() as u32;
        let mut polygon = vec![
            [rect[0], rect[1]],
            [rect[2], rect[1]],
            [rect[2], rect[3]],
            [rect[0], rect[3]],
        ];
        let mut starts = Vec::new();
        for &h in holes {
            starts.push(polygon.len() as u32);
            polygon.extend(hole_polygon(level.holes[h].centre, level.holes[h].radius));
        }
        let mut indices: Vec<u32> = Vec::new();
        earcut.earcut(polygon.iter().copied(), &starts, &mut indices);
        for t in indices.chunks_exact(3) {
            pieces
                .triangles
                .push(counter_clockwise(&polygon, [t[0], t[1], t[2]]).map(|i| i + base));
        }
        pieces.vertices.extend(polygon);
    }
    pieces.rectangles = open_rectangles(level.surface, &patches);
    pieces
}

/// Boxes around the holes (each with the holes it holds), merged while they overlap.
fn hole_patches(level: &Level) -> Vec<([f64; 4], Vec<usize>)> {
    let [w, d] = level.surface;
    let mut patches: Vec<([f64; 4], Vec<usize>)> = level
        .holes
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let m = h.radius * circumscribe() + PATCH_MARGIN;
            (
                [
                    (h.centre[0] - m).max(0.0),
                    (h.centre[1] - m).max(0.0),
                    (h.centre[0] + m).min(w),
                    (h.centre[1] + m).min(d),
                ],
                vec![i],
            )
        })
        .collect();
    'merge: loop {
        for i in 0..patches.len() {
            for j in i + 1..patches.len() {
                let (a, b) = (patches[i].0, patches[j].0);
                if a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3] {
                    let (_, holes) = patches.swap_remove(j);
                    let p = &mut patches[i];
                    p.0 = [
                        a[0].min(b[0]),
                        a[1].min(b[1]),
                        a[2].max(b[2]),
                        a[3].max(b[3]),
                    ];
                    p.1.extend(holes);
                    continue 'merge;
                }
            }
        }
        break;
    }
    patches
}

/// The surface outside the patches: cells of the grid through every patch edge, merged into
/// strips and blocks.
fn open_rectangles([w, d]: [f64; 2], patches: &[([f64; 4], Vec<usize>)]) -> Vec<[f64; 4]> {
    let mut xs: Vec<f64> = vec![0.0, w];
    let mut ys: Vec<f64> = vec![0.0, d];
    for (r, _) in patches {
        xs.extend([r[0], r[2]]);
        ys.extend([r[1], r[3]]);
    }
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let covered = |x: f64, y: f64| {
        patches
            .iter()
            .any(|(r, _)| x > r[0] && x < r[2] && y > r[1] && y < r[3])
    };
    let mut open: Vec<[f64; 4]> = Vec::new();
    for j in 0..ys.len() - 1 {
        let yc = (ys[j] + ys[j + 1]) / 2.0;
        let mut i = 0;
        while i < xs.len() - 1 {
            if covered((xs[i] + xs[i + 1]) / 2.0, yc) {
                i += 1;
                continue;
            }
            let start = i;
            while i < xs.len() - 1 && !covered((xs[i] + xs[i + 1]) / 2.0, yc) {
                i += 1;
            }
            let strip = [xs[start], ys[j], xs[i], ys[j + 1]];
            // Grow the block below when it spans the same x range.
            match open
                .iter_mut()
                .find(|r| r[0] == strip[0] && r[2] == strip[2] && r[3] == strip[1])
            {
                Some(r) => r[3] = strip[3],
                None => open.push(strip),
            }
        }
    }
    open
}

/// The polygon that stands for a hole: it circumscribes the circle, so the opening is never
/// smaller than the hole.
fn hole_polygon(centre: [f64; 2], radius: f64) -> Vec<[f64; 2]> {
    let r = radius * circumscribe();
    (0..HOLE_SIDES)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / HOLE_SIDES as f64;
            [centre[0] + r * a.cos(), centre[1] + r * a.sin()]
        })
        .collect()
}

/// The radius of the opening the plate has for a hole of `radius` (its polygon's corners).
pub fn hole_opening_radius(radius: f64) -> f64 {
    radius * circumscribe()
}

fn circumscribe() -> f64 {
    1.0 / (std::f64::consts::PI / HOLE_SIDES as f64).cos()
}

fn counter_clockwise(v: &[[f64; 2]], t: [u32; 3]) -> [u32; 3] {
    let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
    let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if cross >= 0.0 { t } else { [t[0], t[2], t[1]] }
}

/// Gradient (∂h/∂x, ∂h/∂y) of the plate's height above flat at board point p.
pub fn slope(uneven: &Unevenness, surface: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    let [w, d] = surface;
    let (hw, hd) = (w / 2.0, d / 2.0);
    // Warp: h = warp · (1 − (u² + v²)/2) with u, v from −1 to 1 across the plate.
    let (u, v) = ((p[0] - hw) / hw, (p[1] - hd) / hd);
    let mut g = [-uneven.warp * u / hw, -uneven.warp * v / hd];
    for b in &uneven.bumps {
        let (dx, dy) = (p[0] - b.centre[0], p[1] - b.centre[1]);
        let s2 = b.radius * b.radius;
        let h = b.height * (-(dx * dx + dy * dy) / (2.0 * s2)).exp();
        g[0] -= h * dx / s2;
        g[1] -= h * dy / s2;
    }
    for w in &uneven.waves {
        let (_, d) = w.at(p);
        g[0] += d[0];
        g[1] += d[1];
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::level::find_level;

    #[test]
    fn pieces_cover_the_surface_minus_the_holes() {
        for name in ["brio-easy", "brio-medium", "brio-hard", "flat-sine"] {
            let level = find_level(name).unwrap();
            let p = surface_pieces(&level);
            let (v, t) = (&p.vertices, &p.triangles);
            let mesh: f64 = t
                .iter()
                .map(|t| {
                    let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
                    let area =
                        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
                    assert!(area > 0.0, "{name}: a triangle faces down");
                    area
                })
                .sum();
            let boxes: f64 = p
                .rectangles
                .iter()
                .map(|r| (r[2] - r[0]) * (r[3] - r[1]))
                .sum();
            let holes: f64 = level
                .holes
                .iter()
                .map(|h| std::f64::consts::PI * h.radius * h.radius)
                .sum();
            let expected = level.surface[0] * level.surface[1] - holes;
            assert!(
                (mesh + boxes - expected).abs() < 0.002 * expected,
                "{name}: {} vs {expected}",
                mesh + boxes
            );
            // No point of the plate is covered twice.
            for (i, a) in p.rectangles.iter().enumerate() {
                for b in &p.rectangles[i + 1..] {
                    assert!(
                        !(a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]),
                        "{name}: rectangles overlap"
                    );
                }
            }
        }
    }

    #[test]
    fn slope_points_downhill_from_a_bump() {
        let level = find_level("brio-easy").unwrap();
        let bump = &level.unevenness.bumps[0];
        let east = [bump.centre[0] + bump.radius, bump.centre[1]];
        let g = slope(
            &Unevenness {
                warp: 0.0,
                bumps: vec![bump.clone()],
                waves: Vec::new(),
            },
            level.surface,
            east,
        );
        assert!(g[0] * bump.height < 0.0 && g[1].abs() < 1e-12);
    }
}
