//! The sizes of a board's imperfections, as a level file may set them (`imperfections:`): data
//! of the level, which the simulated board draws its own board from (`sim::DrawnBoard`).

use serde::{Deserialize, Serialize};

/// The imperfections' sizes. `Imperfections::none()` is the ideal board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Imperfections {
    /// Servo deadband per axis, radians of tilt, drawn within this range: the servo's amplifier
    /// does not drive while the horn is within half of it of the commanded position. 4–5 µs at
    /// 630 µs/rad ≈ 6–8 mrad (MG995 4 µs, HS-311 and MG90S 5 µs, datasheets).
    pub deadband_rad: [f64; 2],
    /// Play of gears and linkage per axis, radians either side, drawn within this range: the
    /// plate follows the horn only once the play is taken up. 0.25–0.5° (a sweep of 0.5–1°:
    /// servo specs ≤ 0.5°, about 1° measured on hobby servos).
    pub backlash_rad: [f64; 2],
    /// Each axis's servo natural frequency √(bK) is the model's times 1 ± up to this share,
    /// drawn per axis: units of one hobby model differ in speed, and a servo's speed changes by
    /// about 20 % between 4.8 V and 6 V (datasheets); ±15 %.
    pub servo_speed_spread: f64,
    /// Each axis's damping ratio is the model's times 1 ± up to this share (the gear train's
    /// friction and the amplifier's tuning differ by unit): ±15 %.
    pub servo_damping_spread: f64,
    /// Each axis's linkage ratio K₂ is the model's times 1 ± up to this share: a home-built
    /// linkage's horn and lever lengths, set by hand to a millimetre or two on arms of 10–20 mm;
    /// ±15 %.
    pub linkage_spread: f64,
    /// RC pulse frame, seconds: a new command takes effect at the next pulse, whose phase is not
    /// tied to the loop's. 20 ms, the standard frame.
    pub pulse_period_s: f64,
    /// Largest constant tilt offset θ₀ per axis (the paper's fifth state), radians: drawn per
    /// board within ±0.5°, as a knob linkage is never exactly level.
    pub max_tilt_offset_rad: f64,
    /// Warp of a board whose level gives no unevenness, metres at the centre (sign drawn per
    /// board): 0.4 mm.
    pub warp_m: f64,
    /// Dents of such a board: how many, and their depth range, metres (0.1–0.2 mm).
    pub dents: usize,
    pub dent_depth_m: [f64; 2],
    /// The plywood's own unevenness over the whole plate, under any level: peak to peak over
    /// the plate, metres, drawn within this range (a sanded panel's thickness varies by about
    /// 0.6 mm, plywood supplier data): 0.5–0.7 mm.
    pub plywood_pp_m: [f64; 2],
    /// Its wavelengths, metres, drawn within this range: 50–150 mm.
    pub plywood_wavelength_m: [f64; 2],
    /// Rolling resistance varies by this share either side of its mean in patches (dust, paper
    /// seams; the paper's notes name dents and dust): ±50 %.
    pub rolling_spread: f64,
}

impl Default for Imperfections {
    /// The realistic board's.
    fn default() -> Self {
        Imperfections {
            deadband_rad: [4.0 / 630.0, 5.0 / 630.0],
            backlash_rad: [0.25f64.to_radians(), 0.5f64.to_radians()],
            servo_speed_spread: 0.15,
            servo_damping_spread: 0.15,
            linkage_spread: 0.15,
            pulse_period_s: 0.02,
            max_tilt_offset_rad: 0.5f64.to_radians(),
            warp_m: 0.0004,
            dents: 4,
            dent_depth_m: [0.0001, 0.0002],
            plywood_pp_m: [0.0005, 0.0007],
            plywood_wavelength_m: [0.05, 0.15],
            rolling_spread: 0.5,
        }
    }
}

impl Imperfections {
    /// The ideal board: none of the effects.
    pub fn none() -> Imperfections {
        Imperfections {
            deadband_rad: [0.0; 2],
            backlash_rad: [0.0; 2],
            servo_speed_spread: 0.0,
            servo_damping_spread: 0.0,
            linkage_spread: 0.0,
            pulse_period_s: 0.0,
            max_tilt_offset_rad: 0.0,
            warp_m: 0.0,
            dents: 0,
            dent_depth_m: [0.0, 0.0],
            plywood_pp_m: [0.0; 2],
            plywood_wavelength_m: [0.05, 0.15],
            rolling_spread: 0.0,
        }
    }

    /// Every size finite and non-negative, ranges in order.
    pub fn check(&self) -> Result<(), String> {
        let ranges = [
            ("deadband_rad", self.deadband_rad),
            ("backlash_rad", self.backlash_rad),
            ("dent_depth_m", self.dent_depth_m),
            ("plywood_pp_m", self.plywood_pp_m),
            ("plywood_wavelength_m", self.plywood_wavelength_m),
        ];
        let named = [
            ("servo_speed_spread", self.servo_speed_spread),
            ("servo_damping_spread", self.servo_damping_spread),
            ("linkage_spread", self.linkage_spread),
            ("pulse_period_s", self.pulse_period_s),
            ("max_tilt_offset_rad", self.max_tilt_offset_rad),
            ("warp_m", self.warp_m),
            ("rolling_spread", self.rolling_spread),
        ]
        .into_iter()
        .chain(ranges.iter().flat_map(|(n, r)| r.map(|v| (*n, v))));
        for (name, v) in named {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be finite and non-negative, got {v}"));
            }
        }
        for (name, [lo, hi]) in ranges {
            if lo > hi {
                return Err(format!("{name}: the range is reversed"));
            }
        }
        if self.plywood_wavelength_m[0] <= 0.0 {
            return Err("plywood_wavelength_m must be above 0".into());
        }
        for (name, v) in [
            ("rolling_spread", self.rolling_spread),
            ("servo_speed_spread", self.servo_speed_spread),
            ("servo_damping_spread", self.servo_damping_spread),
            ("linkage_spread", self.linkage_spread),
        ] {
            if v >= 1.0 {
                return Err(format!("{name} must be below 1, got {v}"));
            }
        }
        Ok(())
    }
}
