//! The simulated board's physical settings: the ideal board's and the realistic one's.

use serde::{Deserialize, Serialize};

use super::imperfections::DrawnBoard;
use super::servo::ServoParams;
use crate::level::{Imperfections, Level, Perturbation};

/// Physical settings of the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Physics steps per second (independent of the loop rate). 1000 Hz: the contact spring (200
    /// Hz) is resolved by five steps a period; 500 Hz halves the cost but is another board
    /// (docs/tuning.md#physics_hz).
    pub physics_hz: f64,
    pub servo: ServoParams,
    /// Rolling resistance coefficient of steel on wood.
    pub rolling_resistance: f64,
    pub ball_radius: f64,
    /// kg/m³ (steel: 7850).
    pub ball_density: f64,
    /// Friction of the ball on the plate.
    pub friction: f64,
    /// Restitution of the ball on walls and rim: 0.4 for steel on wood on the realistic board
    /// (0.1 on the ideal one).
    pub wall_restitution: f64,
    /// Friction of the ball on walls and rim: 0.4 on the realistic board (μk ≈ 0.3, μs ≈ 0.5
    /// for steel on wood); the plate's on the ideal one.
    #[serde(default = "default_friction")]
    pub wall_friction: f64,
    /// Height of the frame's rim around the surface, metres.
    pub rim_height: f64,
    /// Rapier's velocity-solver iterations: a rolling ball against a plate needs few.
    pub solver_iterations: usize,
    /// On the open plate, away from walls, rim and holes, the ball rolls by its exact equation
    /// (`sim::rolling`) instead of rapier's contact solver; rapier takes it near any contact.
    #[serde(default = "yes")]
    pub exact_rolling: bool,
    /// Overrides the level's perturbations when set (`Some(vec![])`: none).
    pub perturbations: Option<Vec<Perturbation>>,
    /// How far the board is from the ideal one (none by default: `SimConfig::realistic` has them).
    #[serde(default = "Imperfections::none")]
    pub imperfections: Imperfections,
    /// Draws the board's random parts (tilt offsets, dents, dust, the pulse phase).
    #[serde(default)]
    pub board_seed: u64,
}

fn yes() -> bool {
    true
}

fn default_friction() -> f64 {
    0.6
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            physics_hz: 1000.0,
            servo: ServoParams::default(),
            rolling_resistance: 0.0012,
            ball_radius: 0.006,
            ball_density: 7850.0,
            friction: 0.6,
            wall_restitution: 0.1,
            wall_friction: 0.6,
            rim_height: 0.015,
            solver_iterations: 1,
            exact_rolling: true,
            perturbations: None,
            imperfections: Imperfections::none(),
            board_seed: 0,
        }
    }
}

impl SimConfig {
    /// The ideal board: the servo model exact, a flat even surface, sluggish walls.
    pub fn ideal() -> SimConfig {
        SimConfig::default()
    }

    /// The stand-in for a real board: every imperfection at its sourced default, the random
    /// parts drawn from `board_seed` (one seed, one physical board), lively wooden walls.
    pub fn realistic(board_seed: u64) -> SimConfig {
        SimConfig {
            wall_restitution: 0.4,
            wall_friction: 0.4,
            imperfections: Imperfections::default(),
            board_seed,
            ..SimConfig::default()
        }
    }

    /// The board these settings draw for `level` (its servos, play, surface and offsets).
    pub fn drawn(&self, level: &Level) -> DrawnBoard {
        DrawnBoard::draw(
            &self.imperfections,
            self.board_seed,
            level.surface,
            &level.unevenness,
            &self.servo,
        )
    }

    /// These settings with a level's own imperfections (a flat board and a maze board are
    /// different wood), where the level gives them and the board is not the ideal one.
    pub fn for_level(mut self, level: &Level) -> SimConfig {
        if self.imperfections != Imperfections::none()
            && let Some(own) = &level.imperfections
        {
            self.imperfections = own.clone();
        }
        self
    }
}
