//! The sizes of a board's imperfections, as a level file may set them (`imperfections:`): data
//! of the level, which the simulated board draws its own board from (`sim::DrawnBoard`).

use serde::{Deserialize, Serialize};

/// The imperfections' sizes. `Imperfections::none()` is the ideal board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Imperfections {
    /// Servo deadband, radians of tilt: the servo's amplifier does not drive while the horn is
    /// within half of it of the commanded position. 5 µs at 630 µs/rad ≈ 8 mrad (MG995 4 µs,
    /// HS-311 and MG90S 5 µs, datasheets).
    pub deadband_rad: f64,
    /// Play of gears and linkage per axis, radians either side: the plate follows the horn only
    /// once the play is taken up. 0.5° (a 1° sweep; servo specs ≤ 0.5°, ≈ 1° measured on
    /// hobby servos).
    pub backlash_rad: f64,
    /// RC pulse frame, seconds: a new command takes effect at the next pulse, whose phase is not
    /// tied to the loop's. 20 ms, the standard frame.
    pub pulse_period_s: f64,
    /// Largest constant tilt offset θ₀ per axis (the paper's fifth state), radians: drawn per
    /// board within ±0.5°, as a knob linkage is never exactly level.
    pub max_tilt_offset_rad: f64,
    /// Warp of a board whose level gives no unevenness, metres at the centre (sign drawn per
    /// board): sanded plywood varies by about 0.6 mm within a panel; 0.4 mm.
    pub warp_m: f64,
    /// Dents of such a board: how many, and their depth range, metres (0.1–0.2 mm).
    pub dents: usize,
    pub dent_depth_m: [f64; 2],
    /// Rolling resistance varies by this share either side of its mean in patches (dust, paper
    /// seams; the paper's notes name dents and dust): ±50 %.
    pub rolling_spread: f64,
}

impl Default for Imperfections {
    /// The realistic board's.
    fn default() -> Self {
        Imperfections {
            deadband_rad: 5.0 / 630.0,
            backlash_rad: 0.5f64.to_radians(),
            pulse_period_s: 0.02,
            max_tilt_offset_rad: 0.5f64.to_radians(),
            warp_m: 0.0004,
            dents: 4,
            dent_depth_m: [0.0001, 0.0002],
            rolling_spread: 0.5,
        }
    }
}

impl Imperfections {
    /// The ideal board: none of the effects.
    pub fn none() -> Imperfections {
        Imperfections {
            deadband_rad: 0.0,
            backlash_rad: 0.0,
            pulse_period_s: 0.0,
            max_tilt_offset_rad: 0.0,
            warp_m: 0.0,
            dents: 0,
            dent_depth_m: [0.0, 0.0],
            rolling_spread: 0.0,
        }
    }

    /// Every size finite and non-negative, ranges in order.
    pub fn check(&self) -> Result<(), String> {
        let named = [
            ("deadband_rad", self.deadband_rad),
            ("backlash_rad", self.backlash_rad),
            ("pulse_period_s", self.pulse_period_s),
            ("max_tilt_offset_rad", self.max_tilt_offset_rad),
            ("warp_m", self.warp_m),
            ("dent_depth_m", self.dent_depth_m[0]),
            ("dent_depth_m", self.dent_depth_m[1]),
            ("rolling_spread", self.rolling_spread),
        ];
        for (name, v) in named {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be finite and non-negative, got {v}"));
            }
        }
        if self.dent_depth_m[0] > self.dent_depth_m[1] {
            return Err("dent_depth_m: the range is reversed".into());
        }
        if self.rolling_spread >= 1.0 {
            return Err(format!(
                "rolling_spread must be below 1, got {}",
                self.rolling_spread
            ));
        }
        Ok(())
    }
}
