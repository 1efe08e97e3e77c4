//! Plane geometry on board-frame points: distances, segment tests, nearest points on a path.

use super::format::Vec2;

pub fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

pub fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub fn distance(a: Vec2, b: Vec2) -> f64 {
    let d = sub(a, b);
    dot(d, d).sqrt()
}

/// The point of segment `a`–`b` nearest to `p`, and its parameter t ∈ [0, 1] along the segment.
pub fn nearest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> (Vec2, f64) {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ([a[0] + t * ab[0], a[1] + t * ab[1]], t)
}

pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    distance(p, nearest_on_segment(p, a, b).0)
}

/// Whether the closed segments `a`–`b` and `c`–`d` intersect.
pub fn segments_intersect(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let d1 = cross(sub(b, a), sub(c, a));
    let d2 = cross(sub(b, a), sub(d, a));
    let d3 = cross(sub(d, c), sub(a, c));
    let d4 = cross(sub(d, c), sub(b, c));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    // Touching or collinear cases.
    point_segment_distance(c, a, b) == 0.0
        || point_segment_distance(d, a, b) == 0.0
        || point_segment_distance(a, c, d) == 0.0
        || point_segment_distance(b, c, d) == 0.0
}

/// Shortest distance between segments `a`–`b` and `c`–`d`.
pub fn segment_segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// The nearest point of a polyline to `p`: (point, distance, arc length from the path's start).
pub fn nearest_on_polyline(p: Vec2, path: &[Vec2]) -> Option<(Vec2, f64, f64)> {
    nearest_on_polyline_within(p, path, f64::NEG_INFINITY, f64::INFINITY)
}

/// The nearest point to `p` of the part of a polyline between arc lengths `from` and `to`
/// (clamped to the path): (point, distance, arc length from the path's start).
pub fn nearest_on_polyline_within(
    p: Vec2,
    path: &[Vec2],
    from: f64,
    to: f64,
) -> Option<(Vec2, f64, f64)> {
    let first = *path.first()?;
    let mut best: Option<(Vec2, f64, f64)> = None;
    let consider = |best: &mut Option<(Vec2, f64, f64)>, q: Vec2, s: f64| {
        let d = distance(p, q);
        if best.is_none_or(|(_, bd, _)| d < bd) {
            *best = Some((q, d, s));
        }
    };
    let mut walked = 0.0;
    for seg in path.windows(2) {
        let len = distance(seg[0], seg[1]);
        // The part of this segment inside the window, as parameters along it.
        let (t0, t1) = if len > 0.0 {
            (
                ((from - walked) / len).clamp(0.0, 1.0),
                ((to - walked) / len).clamp(0.0, 1.0),
            )
        } else {
            (0.0, 0.0)
        };
        if from <= walked + len && to >= walked {
            let at = |t: f64| {
                [
                    seg[0][0] + t * (seg[1][0] - seg[0][0]),
                    seg[0][1] + t * (seg[1][1] - seg[0][1]),
                ]
            };
            let (_, t) = nearest_on_segment(p, seg[0], seg[1]);
            let t = t.clamp(t0, t1);
            consider(&mut best, at(t), walked + t * len);
        }
        walked += len;
    }
    if best.is_none() {
        // A window outside the path (or a path of one point): its nearer end.
        let end = if from >= walked {
            (*path.last()?, walked)
        } else {
            (first, 0.0)
        };
        consider(&mut best, end.0, end.1);
    }
    best
}

/// The point at arc length `s` along a polyline, clamped to its ends.
pub fn point_at_arc_length(path: &[Vec2], s: f64) -> Option<Vec2> {
    let first = *path.first()?;
    if s <= 0.0 {
        return Some(first);
    }
    let mut walked = 0.0;
    for seg in path.windows(2) {
        let len = distance(seg[0], seg[1]);
        if walked + len >= s && len > 0.0 {
            let t = (s - walked) / len;
            return Some([
                seg[0][0] + t * (seg[1][0] - seg[0][0]),
                seg[0][1] + t * (seg[1][1] - seg[0][1]),
            ]);
        }
        walked += len;
    }
    path.last().copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_and_parallel_segments() {
        assert!(segments_intersect(
            [0.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [1.0, 0.0]
        ));
        assert!(!segments_intersect(
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [1.0, 1.0]
        ));
        assert!(
            (segment_segment_distance([0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]) - 1.0).abs()
                < 1e-12
        );
    }

    #[test]
    fn nearest_point_and_arc_length() {
        let path = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        let (q, d, s) = nearest_on_polyline([1.2, 0.5], &path).unwrap();
        assert_eq!(q, [1.0, 0.5]);
        assert!((d - 0.2).abs() < 1e-12);
        assert!((s - 1.5).abs() < 1e-12);
        assert_eq!(point_at_arc_length(&path, 1.5), Some([1.0, 0.5]));
        assert_eq!(point_at_arc_length(&path, 9.0), Some([1.0, 1.0]));
    }

    #[test]
    fn nearest_point_within_a_window_of_arc_length() {
        // A U: the two legs pass 0.2 apart; a point near the second leg, looked for on the
        // first leg only, is placed on the first.
        let path = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.2], [0.0, 0.2]];
        let p = [0.5, 0.18];
        let (_, _, s) = nearest_on_polyline(p, &path).unwrap();
        assert!((s - 1.7).abs() < 1e-12, "globally on the second leg: {s}");
        let (q, d, s) = nearest_on_polyline_within(p, &path, 0.4, 0.6).unwrap();
        assert_eq!(q, [0.5, 0.0]);
        assert!((d - 0.18).abs() < 1e-12 && (s - 0.5).abs() < 1e-12);
        // The window's end when the nearest point lies beyond it.
        let (q, _, s) = nearest_on_polyline_within([0.9, 0.0], &path, 0.0, 0.3).unwrap();
        assert_eq!(q, [0.3, 0.0]);
        assert!((s - 0.3).abs() < 1e-12);
        // A window past the end: the end.
        let (q, _, s) = nearest_on_polyline_within([0.9, 0.0], &path, 5.0, 6.0).unwrap();
        assert_eq!(q, [0.0, 0.2]);
        assert!((s - 2.2).abs() < 1e-12);
        assert_eq!(
            nearest_on_polyline_within([3.0, 4.0], &[[0.0, 0.0]], 0.0, 1.0),
            Some(([0.0, 0.0], 5.0, 0.0))
        );
    }
}
