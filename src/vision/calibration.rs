//! Camera calibration from views of a flat checkerboard (Zhang, "A flexible new technique for
//! camera calibration", 2000): a homography per view, the intrinsics in closed form from them
//! (zero skew), each view's pose, then Levenberg–Marquardt on the reprojection error over the
//! focal lengths, principal point, radial distortion (k₁, k₂) and every pose.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SMatrix, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::homography::Homography;
use crate::camera::Intrinsics;
use crate::ron_file::FileError;

/// One view of the checkerboard: its corners on the board (metres, the board's plane z = 0)
/// and the pixels they were seen at.
#[derive(Debug, Clone, Default)]
pub struct View {
    pub board: Vec<[f64; 2]>,
    pub image: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub intrinsics: Intrinsics,
    /// Root mean square reprojection error over all corners, pixels.
    pub rms_px: f64,
    pub views: usize,
    pub corners: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CalibrationError {
    #[error("{0} usable views of the checkerboard; at least 3 are needed")]
    TooFewViews(usize),
    #[error("the views do not determine the camera (are they all from the same angle?)")]
    Degenerate,
}

/// Views with fewer corners than this are left out.
const MIN_CORNERS: usize = 8;
const ITERATIONS: usize = 100;

/// Calibrates a camera of `size` (pixels) from `views`.
pub fn calibrate(views: &[View], size: (u32, u32)) -> Result<Calibration, CalibrationError> {
    let mut used: Vec<(&View, Homography)> = views
        .iter()
        .filter(|v| v.board.len() >= MIN_CORNERS && v.board.len() == v.image.len())
        .filter_map(|v| Homography::from_points(&v.board, &v.image).map(|h| (v, h)))
        .collect();
    if used.len() < 3 {
        return Err(CalibrationError::TooFewViews(used.len()));
    }
    let k = closed_form(&used.iter().map(|(_, h)| *h).collect::<Vec<_>>(), size)
        .ok_or(CalibrationError::Degenerate)?;
    let poses: Vec<Pose> = used
        .iter()
        .filter_map(|(_, h)| pose_from_homography(&k, h))
        .collect();
    if poses.len() != used.len() {
        used.truncate(0);
        return Err(CalibrationError::Degenerate);
    }
    let views: Vec<&View> = used.iter().map(|(v, _)| *v).collect();
    let mut params = vec![k.fx, k.fy, k.cx, k.cy, 0.0, 0.0];
    for p in &poses {
        params.extend(p.rotation.scaled_axis().iter());
        params.extend(p.translation.iter());
    }
    let params = levenberg_marquardt(&views, DVector::from_vec(params));
    let residuals = reprojection(&views, &params);
    let corners = residuals.len() / 2;
    let rms_px = (residuals.norm_squared() / corners as f64).sqrt();
    let intrinsics = Intrinsics {
        width: size.0,
        height: size.1,
        fx: params[0],
        fy: params[1],
        cx: params[2],
        cy: params[3],
        k1: params[4],
        k2: params[5],
    };
    if intrinsics.check().is_err() || !rms_px.is_finite() {
        return Err(CalibrationError::Degenerate);
    }
    Ok(Calibration {
        intrinsics,
        rms_px,
        views: views.len(),
        corners,
    })
}

#[derive(Debug, Clone, Copy)]
struct Pose {
    rotation: Rotation3<f64>,
    translation: Vector3<f64>,
}

/// Zhang's closed form with zero skew: B = K⁻ᵀK⁻¹ from hᵢᵀBhⱼ constraints.
fn closed_form(homographies: &[Homography], size: (u32, u32)) -> Option<Intrinsics> {
    let v = |h: &Matrix3<f64>, i: usize, j: usize| {
        let (a, b) = (h.column(i), h.column(j));
        SMatrix::<f64, 6, 1>::from([
            a[0] * b[0],
            a[0] * b[1] + a[1] * b[0],
            a[1] * b[1],
            a[2] * b[0] + a[0] * b[2],
            a[2] * b[1] + a[1] * b[2],
            a[2] * b[2],
        ])
    };
    let mut vtv = SMatrix::<f64, 6, 6>::zeros();
    // Conditioned: pixels scaled to about unit size.
    let scale = 1.0 / size.0.max(size.1) as f64;
    let t = Matrix3::new(scale, 0.0, 0.0, 0.0, scale, 0.0, 0.0, 0.0, 1.0);
    for h in homographies {
        let h = t * h.0;
        let h = h / h.norm();
        for row in [v(&h, 0, 1), v(&h, 0, 0) - v(&h, 1, 1)] {
            vtv += row * row.transpose();
        }
    }
    // Zero skew: B₁₂ = 0, weighted in.
    let mut skew = SMatrix::<f64, 6, 1>::zeros();
    skew[1] = 1.0;
    vtv += skew * skew.transpose() * vtv.norm();
    let eig = SymmetricEigen::new(vtv);
    let (i, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let b = eig.eigenvectors.column(i);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / den).sqrt();
    let u0 = -b13 * alpha * alpha / lambda;
    let k = Intrinsics {
        width: size.0,
        height: size.1,
        fx: alpha / scale,
        fy: beta / scale,
        cx: u0 / scale,
        cy: v0 / scale,
        k1: 0.0,
        k2: 0.0,
    };
    k.check().is_ok().then_some(k)
}

/// The board's pose in the camera frame from its homography, the rotation made orthonormal.
fn pose_from_homography(k: &Intrinsics, h: &Homography) -> Option<Pose> {
    let (r, translation) = h.pose(&k.matrix())?;
    let rotation = Rotation3::from_matrix_eps(&r, 1e-12, 100, Rotation3::identity());
    Some(Pose {
        rotation,
        translation,
    })
}

/// Reprojection residuals (pixels, u and v per corner) of all views under `p`.
fn reprojection(views: &[&View], p: &DVector<f64>) -> DVector<f64> {
    let k = Intrinsics {
        fx: p[0],
        fy: p[1],
        cx: p[2],
        cy: p[3],
        k1: p[4],
        k2: p[5],
        ..Intrinsics::default()
    };
    let n: usize = views.iter().map(|v| v.board.len()).sum();
    let mut out = DVector::zeros(2 * n);
    let mut row = 0;
    for (i, view) in views.iter().enumerate() {
        let o = 6 + 6 * i;
        let rotation = Rotation3::new(Vector3::new(p[o], p[o + 1], p[o + 2]));
        let t = Vector3::new(p[o + 3], p[o + 4], p[o + 5]);
        for (b, seen) in view.board.iter().zip(&view.image) {
            let c = rotation * Vector3::new(b[0], b[1], 0.0) + t;
            let px = k.project_normalised([c.x / c.z, c.y / c.z]);
            out[row] = px[0] - seen[0];
            out[row + 1] = px[1] - seen[1];
            row += 2;
        }
    }
    out
}

/// Levenberg–Marquardt with a forward-difference Jacobian.
fn levenberg_marquardt(views: &[&View], mut p: DVector<f64>) -> DVector<f64> {
    let mut r = reprojection(views, &p);
    let mut cost = r.norm_squared();
    let mut damping = 1e-3;
    for _ in 0..ITERATIONS {
        let mut j = DMatrix::zeros(r.len(), p.len());
        for c in 0..p.len() {
            let step = 1e-6 * p[c].abs().max(1e-3);
            let mut q = p.clone();
            q[c] += step;
            j.set_column(c, &((reprojection(views, &q) - &r) / step));
        }
        let jtj = j.transpose() * &j;
        let jtr = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for d in 0..p.len() {
                a[(d, d)] += damping * jtj[(d, d)].max(1e-9);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&jtr)) else {
                damping *= 10.0;
                continue;
            };
            let q = &p - step;
            let rq = reprojection(views, &q);
            let cq = rq.norm_squared();
            if cq.is_finite() && cq < cost {
                let gain = (cost - cq) / cost.max(1e-300);
                (p, r, cost) = (q, rq, cq);
                damping = (damping / 3.0).max(1e-12);
                improved = gain > 1e-12;
                break;
            }
            damping *= 10.0;
        }
        if !improved {
            break;
        }
    }
    p
}

/// A calibration as `labyrinth calibrate camera` writes it.
#[derive(Serialize, Deserialize)]
struct CameraFile {
    format: String,
    version: u32,
    calibration: Calibration,
}

const CAMERA_FORMAT: &str = "labyrinth-camera";

impl Calibration {
    /// Writes the calibration (RON), whole or not at all.
    pub fn save(&self, path: &std::path::Path) -> Result<(), FileError> {
        let file = CameraFile {
            format: CAMERA_FORMAT.into(),
            version: 1,
            calibration: *self,
        };
        crate::ron_file::write_ron(path, &file, ron::ser::PrettyConfig::default())
    }

    /// Reads a calibration written by [`Calibration::save`], checked.
    pub fn load(path: &std::path::Path) -> Result<Calibration, FileError> {
        let file: CameraFile = crate::ron_file::read_ron(path)?;
        if file.format != CAMERA_FORMAT || file.version != 1 {
            return Err(FileError::invalid(
                path,
                format!(
                    "not a camera calibration of version 1 (format {:?}, version {})",
                    file.format, file.version
                ),
            ));
        }
        file.calibration
            .intrinsics
            .check()
            .map_err(|e| FileError::invalid(path, format!("calibration.intrinsics: {e}")))?;
        Ok(file.calibration)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Corners of a 8 × 6 grid of 20 mm squares seen by `k` from random poses, with noise.
    fn synthetic_views(k: &Intrinsics, n: usize, noise_px: f64) -> Vec<View> {
        let mut rng = SplitMix64::new(7);
        let mut views = Vec::new();
        while views.len() < n {
            let rotation = Rotation3::from_euler_angles(
                0.6 * (rng.u01() - 0.5),
                0.6 * (rng.u01() - 0.5),
                0.8 * (rng.u01() - 0.5),
            );
            let t = Vector3::new(
                0.15 * (rng.u01() - 0.5) - 0.07,
                0.1 * (rng.u01() - 0.5) - 0.05,
                0.35 + 0.2 * rng.u01(),
            );
            let mut view = View::default();
            for v in 0..6 {
                for u in 0..8 {
                    let b = [u as f64 * 0.02, v as f64 * 0.02];
                    let c = rotation * Vector3::new(b[0], b[1], 0.0) + t;
                    let px = k.project_normalised([c.x / c.z, c.y / c.z]);
                    view.board.push(b);
                    view.image.push([
                        px[0] + noise_px * rng.gauss(),
                        px[1] + noise_px * rng.gauss(),
                    ]);
                }
            }
            views.push(view);
        }
        views
    }

    #[test]
    fn a_distorted_camera_is_recovered_from_noisy_corners() {
        let truth = Intrinsics {
            cx: 326.0,
            cy: 236.0,
            ..Intrinsics::webcam()
        };
        let views = synthetic_views(&truth, 12, 0.1);
        let c = calibrate(&views, (640, 480)).unwrap();
        let k = c.intrinsics;
        assert!((k.fx - truth.fx).abs() < 0.005 * truth.fx, "{k:?}");
        assert!((k.fy - truth.fy).abs() < 0.005 * truth.fy, "{k:?}");
        assert!(
            (k.cx - truth.cx).abs() < 2.0 && (k.cy - truth.cy).abs() < 2.0,
            "{k:?}"
        );
        assert!((k.k1 - truth.k1).abs() < 0.05 * truth.k1.abs(), "{k:?}");
        assert!(c.rms_px < 0.2, "{}", c.rms_px);
    }

    #[test]
    fn too_few_views_are_refused() {
        let views = synthetic_views(&Intrinsics::webcam(), 2, 0.0);
        assert_eq!(
            calibrate(&views, (640, 480)),
            Err(CalibrationError::TooFewViews(2))
        );
    }
}
