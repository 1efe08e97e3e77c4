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
        }
    }
}

impl Intrinsics {
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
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
