//! A pinhole camera: intrinsics and a pose in the room (the world frame of the simulation: the
//! gimbal's pivot at the origin, z up).

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    /// Focal lengths and principal point, pixels.
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Radial distortion (Brown): a point at normalised radius r is seen at r·(1 + k₁r² + k₂r⁴).
    #[serde(default)]
    pub k1: f64,
    #[serde(default)]
    pub k2: f64,
}

impl Default for Intrinsics {
    /// 640 × 480 with a field of view that holds the whole board from half a metre.
    fn default() -> Self {
        Intrinsics {
            width: 640,
            height: 480,
            fx: 820.0,
            fy: 820.0,
            cx: 320.0,
            cy: 240.0,
            k1: 0.0,
            k2: 0.0,
        }
    }
}

impl Intrinsics {
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// A typical 640 × 480 USB webcam's lens: mild barrel distortion (k₁ = −0.08, k₂ = 0.02,
    /// in the range OpenCV calibrations of such webcams report).
    pub fn webcam() -> Intrinsics {
        Intrinsics {
            k1: -0.08,
            k2: 0.02,
            ..Intrinsics::default()
        }
    }

    /// The radial factor at normalised radius² `r2`.
    #[inline]
    fn radial(&self, r2: f64) -> f64 {
        1.0 + self.k1 * r2 + self.k2 * r2 * r2
    }

    /// Pixel where the ray through normalised image point (x, y) (z = 1) is seen.
    pub fn project_normalised(&self, p: [f64; 2]) -> [f64; 2] {
        let f = self.radial(p[0] * p[0] + p[1] * p[1]);
        [self.fx * p[0] * f + self.cx, self.fy * p[1] * f + self.cy]
    }

    /// The normalised image point (ray at z = 1) a pixel sees: the inverse of
    /// [`Intrinsics::project_normalised`], by fixed-point iteration (converges for the mild
    /// distortion of webcam lenses).
    pub fn normalise(&self, pixel: [f64; 2]) -> [f64; 2] {
        let d = [
            (pixel[0] - self.cx) / self.fx,
            (pixel[1] - self.cy) / self.fy,
        ];
        if self.k1 == 0.0 && self.k2 == 0.0 {
            return d;
        }
        let mut u = d;
        for _ in 0..20 {
            let f = self.radial(u[0] * u[0] + u[1] * u[1]);
            u = [d[0] / f, d[1] / f];
        }
        u
    }

    /// A pixel with the lens distortion taken out: where an ideal pinhole camera with the same
    /// focal lengths and centre would see it.
    pub fn undistort(&self, pixel: [f64; 2]) -> [f64; 2] {
        let n = self.normalise(pixel);
        [self.fx * n[0] + self.cx, self.fy * n[1] + self.cy]
    }

    /// Where an ideal pinhole pixel is seen through the lens (inverse of `undistort`).
    pub fn distort(&self, ideal: [f64; 2]) -> [f64; 2] {
        self.project_normalised([
            (ideal[0] - self.cx) / self.fx,
            (ideal[1] - self.cy) / self.fy,
        ])
    }

    /// Whether the values are usable (finite, positive focal lengths, a sensible size).
    pub fn check(&self) -> Result<(), String> {
        let values = [self.fx, self.fy, self.cx, self.cy, self.k1, self.k2];
        if values.iter().any(|v| !v.is_finite()) {
            return Err("intrinsics hold a value that is not a finite number".into());
        }
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(format!(
                "focal lengths must be positive, got fx {} fy {}",
                self.fx, self.fy
            ));
        }
        if self.width == 0 || self.height == 0 {
            return Err("image size must not be zero".into());
        }
        Ok(())
    }
}

/// Where the camera is and where it looks, in the room frame (metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    pub position: [f64; 3],
    pub look_at: [f64; 3],
}

impl Default for CameraPose {
    /// Above the board and a little toward the player, looking at the pivot: not straight down.
    fn default() -> Self {
        CameraPose {
            position: [0.02, -0.16, 0.52],
            look_at: [0.0, 0.0, 0.0],
        }
    }
}

impl CameraPose {
    /// Rotation from camera axes (x right, y down, z forward) to room axes.
    pub fn room_from_camera(&self) -> Rotation3<f64> {
        let p = Vector3::from(self.position);
        let forward = (Vector3::from(self.look_at) - p).normalize();
        // Image "up" is the room's +y (away from the player), so image rows run toward the player.
        let up_hint = Vector3::new(0.0, 1.0, 0.0);
        let right = forward.cross(&up_hint).normalize();
        let down = forward.cross(&right);
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undistort_inverts_distort_across_the_image() {
        let k = Intrinsics::webcam();
        for (x, y) in [
            (0.0, 0.0),
            (5.0, 470.0),
            (630.0, 12.0),
            (320.0, 240.0),
            (400.0, 100.0),
        ] {
            let u = k.undistort([x, y]);
            let back = k.distort(u);
            assert!(
                (back[0] - x).abs() < 1e-6 && (back[1] - y).abs() < 1e-6,
                "{back:?}"
            );
        }
        // Barrel distortion pulls the corners in: their ideal positions lie further out.
        assert!(k.undistort([0.0, 0.0])[0] < 0.0);
    }
}
