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
    /// Changes to the servos' signals where the ball is (the paper's scenarios 2a and 2b),
    /// applied in order; none on a plain board.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub perturbations: Vec<Perturbation>,
    /// This board's own imperfections on the realistic board (the defaults when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imperfections: Option<super::Imperfections>,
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
    /// Plane waves of height over the whole plate (a plywood panel's uneven thickness).
    #[serde(default)]
    pub waves: Vec<Wave>,
}

/// A plane wave of the plate's height: h = amplitude · cos(2π·(p·n)/wavelength + phase), n the
/// unit vector at `direction_rad` from x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wave {
    pub direction_rad: f64,
    /// Metres.
    pub wavelength: f64,
    /// Metres.
    pub amplitude: f64,
    pub phase: f64,
}

impl Wave {
    /// The wave's height and gradient at p.
    pub fn at(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let (s, c) = self.direction_rad.sin_cos();
        let k = std::f64::consts::TAU / self.wavelength;
        let arg = k * (p[0] * c + p[1] * s) + self.phase;
        let d = -self.amplitude * k * arg.sin();
        (self.amplitude * arg.cos(), [d * c, d * s])
    }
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

/// A change to one servo's signal while the ball is inside a rectangle of the board: the
/// system change a learner must meet (scenario 2a is an offset in the bottom half, 2b a reversal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    pub axis: ServoAxis,
    pub region: Region,
    pub effect: Effect,
}

/// Which servo: the outer ring (tilts about y, moves the ball in x) or the inner (about x).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ServoAxis {
    Outer,
    Inner,
}

impl ServoAxis {
    /// The index of the axis in `[outer, inner]` pairs.
    pub fn index(self) -> usize {
        match self {
            ServoAxis::Outer => 0,
            ServoAxis::Inner => 1,
        }
    }
}

/// An axis-aligned rectangle of the board, metres (min inclusive, max exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    pub min: Vec2,
    pub max: Vec2,
}

impl Region {
    pub fn contains(&self, p: Vec2) -> bool {
        (0..2).all(|i| p[i] >= self.min[i] && p[i] < self.max[i])
    }
}

/// What a perturbation does to the commanded tilt u.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Effect {
    /// u + RAD.
    Offset(f64),
    /// u × FACTOR.
    Gain(f64),
    /// −u.
    Reversal,
}

impl Effect {
    pub fn apply(self, u: f64) -> f64 {
        match self {
            Effect::Offset(offset) => u + offset,
            Effect::Gain(factor) => u * factor,
            Effect::Reversal => -u,
        }
    }
}

/// The commands `u` (outer, inner) as the servos receive them with the ball at `ball`.
pub fn perturbed(perturbations: &[Perturbation], u: [f64; 2], ball: Vec2) -> [f64; 2] {
    let mut u = u;
    for p in perturbations.iter().filter(|p| p.region.contains(ball)) {
        let i = p.axis.index();
        u[i] = p.effect.apply(u[i]);
    }
    u
}

impl Level {
    /// The holes as (centre, radius), as the planner and the controllers take them.
    pub fn hole_circles(&self) -> Vec<(Vec2, f64)> {
        self.holes.iter().map(|h| (h.centre, h.radius)).collect()
    }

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
            "{:.0} × {:.0} mm, {} walls, {} holes, path {:.2} m ({} points), perturbations {}",
            self.surface[0] * 1e3,
            self.surface[1] * 1e3,
            self.walls.len(),
            self.holes.len(),
            self.path_length(),
            self.path.len(),
            match self.perturbations.len() {
                0 => "none".to_string(),
                1 => "1 region".to_string(),
                n => format!("{n} regions"),
            }
        )
    }
}
