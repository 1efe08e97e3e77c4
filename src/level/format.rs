//! The level file format: what a `levels/*.ron` file holds, in SI units and the board frame
//! (origin at the lower-left corner of the playing surface, x right, y away from the player).

use serde::{Deserialize, Serialize};

/// A point or vector in the board plane, metres.
pub type Vec2 = [f64; 2];

/// One labyrinth: the playing surface and everything on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Level {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Width (x) and depth (y) of the playing surface, metres.
    pub surface: Vec2,
    #[serde(default)]
    pub walls: Vec<Wall>,
    #[serde(default)]
    pub holes: Vec<Hole>,
    pub start: Vec2,
    pub goal: Goal,
    /// The desired path from start to goal, a polyline.
    pub path: Vec<Vec2>,
    /// The four coloured vision markers on the plate, in the order red, green, blue, yellow.
    pub markers: Vec<Vec2>,
    #[serde(default)]
    pub unevenness: Unevenness,
    #[serde(default)]
    pub perturbation: Perturbation,
    /// This board's own imperfections on the realistic board (the defaults when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imperfections: Option<crate::sim::Imperfections>,
}

/// A straight wall: a segment swept by its thickness, standing `height` above the plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    pub from: Vec2,
    pub to: Vec2,
    pub thickness: f64,
    pub height: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hole {
    pub centre: Vec2,
    pub radius: f64,
}

/// The run ends successfully when the ball's centre comes within `radius` of `centre`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    pub centre: Vec2,
    pub radius: f64,
}

/// How the plate departs from flat: a bowl-like warp plus local bumps and dents.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Unevenness {
    /// Height of the plate's centre above its corners, metres (negative: sagging).
    #[serde(default)]
    pub warp: f64,
    #[serde(default)]
    pub bumps: Vec<Bump>,
}

/// A Gaussian bump (positive height) or dent (negative height) of the plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bump {
    pub centre: Vec2,
    /// Standard deviation of the Gaussian, metres.
    pub radius: f64,
    pub height: f64,
}

/// The paper's scenario perturbations, acting while the ball is in the bottom half (y < depth/2).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub enum Perturbation {
    #[default]
    None,
    /// A constant added to the outer servo's signal, radians (scenario 2a).
    Offset(f64),
    /// The outer servo's signal reversed (scenario 2b).
    Reversal,
}

impl Level {
    /// Length of the desired path, metres.
    pub fn path_length(&self) -> f64 {
        self.path
            .windows(2)
            .map(|w| crate::level::geometry::distance(w[0], w[1]))
            .sum()
    }

    /// One line for listings.
    pub fn summary(&self) -> String {
        format!(
            "{:.0} × {:.0} mm, {} walls, {} holes, path {:.2} m ({} points), perturbation {}",
            self.surface[0] * 1e3,
            self.surface[1] * 1e3,
            self.walls.len(),
            self.holes.len(),
            self.path_length(),
            self.path.len(),
            match self.perturbation {
                Perturbation::None => "none".to_string(),
                Perturbation::Offset(u) => format!("offset {u} rad"),
                Perturbation::Reversal => "reversal".to_string(),
            }
        )
    }
}
