//! Plane-to-image homographies by the normalised direct linear transform (Hartley), and the
//! camera centre they imply for known intrinsics.

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector3};

/// A homography mapping board points (metres) to image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography(pub Matrix3<f64>);

impl Homography {
    /// From four or more correspondences (board, image); `None` when they are degenerate.
    pub fn from_points(board: &[[f64; 2]], image: &[[f64; 2]]) -> Option<Homography> {
        let n = board.len();
        if n < 4 || image.len() != n {
            return None;
        }
        let (tb, ti) = (normaliser(board), normaliser(image));
        let mut ata = SMatrix::<f64, 9, 9>::zeros();
        for (b, i) in board.iter().zip(image) {
            let p = tb * Vector3::new(b[0], b[1], 1.0);
            let q = ti * Vector3::new(i[0], i[1], 1.0);
            let (x, y, u, v) = (p.x, p.y, q.x, q.y);
            let rows = [
                [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u],
                [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v],
            ];
            for r in rows {
                let r = SMatrix::<f64, 9, 1>::from(r);
                ata += r * r.transpose();
            }
        }
        let eig = SymmetricEigen::new(ata);
        let (k, _) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))?;
        let h = eig.eigenvectors.column(k);
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
        let full = ti.try_inverse()? * hn * tb;
        let scale = full[(2, 2)];
        if !scale.is_finite() || scale.abs() < 1e-15 {
            return None;
        }
        let m = full / scale;
        m.iter().all(|v| v.is_finite()).then_some(Homography(m))
    }

    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let v = self.0 * Vector3::new(p[0], p[1], 1.0);
        [v.x / v.z, v.y / v.z]
    }

    pub fn inverse(&self) -> Option<Homography> {
        self.0.try_inverse().map(Homography)
    }

    /// The focal length (pixels) of a camera with square pixels and its principal point at
    /// `centre` that sees the board through this homography: the board's x and y axes are
    /// orthogonal and equally long in the camera's frame (Zhang's two constraints, one view).
    /// `None` when the view is too close to head-on for the perspective to tell.
    pub fn focal_length(&self, centre: [f64; 2]) -> Option<f64> {
        let shift = Matrix3::new(1.0, 0.0, -centre[0], 0.0, 1.0, -centre[1], 0.0, 0.0, 1.0);
        let m = shift * self.0;
        let (a, b) = (m.column(0), m.column(1));
        // With w = 1/f²: w·(a₀b₀ + a₁b₁) + a₂b₂ = 0 and w·(|a|² − |b|²)₀₁ + (a₂² − b₂²) = 0.
        let eqs = [
            (a[0] * b[0] + a[1] * b[1], a[2] * b[2]),
            (
                a[0] * a[0] + a[1] * a[1] - b[0] * b[0] - b[1] * b[1],
                a[2] * a[2] - b[2] * b[2],
            ),
        ];
        let (num, den) = eqs
            .iter()
            .fold((0.0, 0.0), |(n, d), (p, q)| (n - p * q, d + p * p));
        // How strongly the perspective terms speak, against the in-plane ones.
        let perspective = eqs.iter().map(|(_, q)| q * q).sum::<f64>().sqrt();
        let scale = (a[0] * a[0] + a[1] * a[1]).max(1e-300);
        let w = num / den;
        (w.is_finite() && w > 0.0 && perspective / scale > 1e-12).then(|| 1.0 / w.sqrt())
    }

    /// The board's pose in the camera frame, from intrinsics K (K⁻¹H = λ[r₁ r₂ t]): the
    /// rotation's columns r₁, r₂, r₁ × r₂ (not yet orthonormalised) and the translation.
    pub fn pose(&self, k: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        let m = k.try_inverse()? * self.0;
        let (c1, c2, c3) = (
            m.column(0).into_owned(),
            m.column(1).into_owned(),
            m.column(2).into_owned(),
        );
        let mut lambda = 2.0 / (c1.norm() + c2.norm());
        // The board lies in front of the camera.
        if c3.z * lambda < 0.0 {
            lambda = -lambda;
        }
        let (r1, r2, t) = (c1 * lambda, c2 * lambda, c3 * lambda);
        let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
        (r.iter().chain(t.iter()).all(|v| v.is_finite())).then_some((r, t))
    }

    /// The camera's centre in the board frame (metres, z toward the camera), from intrinsics K.
    pub fn camera_centre(&self, k: &Matrix3<f64>) -> Option<Vector3<f64>> {
        let (r, t) = self.pose(k)?;
        Some(-(r.transpose() * t))
    }
}

/// Similarity moving the points' centroid to the origin and their mean distance to √2.
fn normaliser(points: &[[f64; 2]]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p[0]).sum::<f64>() / n,
        points.iter().map(|p| p[1]).sum::<f64>() / n,
    );
    let mean_d = points
        .iter()
        .map(|p| ((p[0] - mx).powi(2) + (p[1] - my).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let s = if mean_d > 0.0 {
        std::f64::consts::SQRT_2 / mean_d
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_homography() {
        let truth = Homography(Matrix3::new(
            900.0, 30.0, 100.0, -20.0, -880.0, 400.0, 0.1, 0.3, 1.0,
        ));
        let board = [
            [0.0, 0.0],
            [0.27, 0.0],
            [0.27, 0.22],
            [0.0, 0.22],
            [0.1, 0.1],
        ];
        let image: Vec<[f64; 2]> = board.iter().map(|p| truth.apply(*p)).collect();
        let h = Homography::from_points(&board, &image).unwrap();
        for p in [[0.05, 0.2], [0.2, 0.03]] {
            let (a, b) = (h.apply(p), truth.apply(p));
            assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
        }
        assert!(Homography::from_points(&board[..3], &image[..3]).is_none());
    }
}

#[cfg(test)]
mod focal_tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn the_focal_length_is_recovered_from_one_oblique_view() {
        let f = 820.0;
        let k = Matrix3::new(f, 0.0, 320.0, 0.0, f, 240.0, 0.0, 0.0, 1.0);
        // A plane seen 20° off head-on from half a metre.
        let r = Rotation3::from_euler_angles(0.35, 0.1, 0.05);
        let t = Vector3::new(-0.1, -0.1, 0.5);
        let m = k * Matrix3::from_columns(&[
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            t,
        ]);
        let h = Homography(m / m[(2, 2)]);
        let estimate = h.focal_length([320.0, 240.0]).unwrap();
        assert!((estimate - f).abs() < 1e-6 * f, "{estimate}");
        // Head-on, the perspective cannot tell.
        let flat = k * Matrix3::new(1.0, 0.0, -0.1, 0.0, 1.0, -0.1, 0.0, 0.0, 0.5);
        assert!(Homography(flat).focal_length([320.0, 240.0]).is_none());
    }
}
