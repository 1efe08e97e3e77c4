//! What makes a real board differ from its model: servo deadband, backlash and pulse frame, a
//! tilt offset, an uneven surface with dusty patches, lively walls. Each effect has a named
//! parameter with its source; the random parts (offsets, dents, patches, the pulse phase) are
//! drawn from the board's seed, so one seed is one physical board.

use super::servo::ServoParams;
use crate::level::{Bump, Imperfections, Unevenness, Wave};
use crate::rng::SplitMix64;

/// A patch of rolling resistance above (positive) or below its mean.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Patch {
    centre: [f64; 2],
    radius: f64,
    weight: f64,
}

/// The drawn parts of one board.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnBoard {
    /// θ₀ per axis (outer, inner), radians.
    pub tilt_offset: [f64; 2],
    /// Phase of the servo pulses after each reset, seconds in [0, pulse period).
    pub pulse_phase_s: f64,
    /// The surface's unevenness (the level's own where it has one), with the plywood's waves.
    pub unevenness: Unevenness,
    /// Each axis's servo behind its linkage (outer, inner).
    pub servos: [ServoParams; 2],
    /// Each axis's deadband, radians of tilt.
    pub deadband_rad: [f64; 2],
    /// Each axis's play either side, radians.
    pub backlash_rad: [f64; 2],
    patches: Vec<Patch>,
    spread: f64,
}

/// Plane waves making up the plywood's unevenness.
const PLYWOOD_WAVES: usize = 8;

impl DrawnBoard {
    /// Draws the board of `seed` for a surface of `size` whose level gives `unevenness`, its
    /// servos about the model `servo`.
    pub fn draw(
        imp: &Imperfections,
        seed: u64,
        size: [f64; 2],
        unevenness: &Unevenness,
        servo: &ServoParams,
    ) -> Self {
        let mut rng = SplitMix64::new(seed ^ 0xb0a2_d5ee_d000_0000);
        let mut symmetric = |limit: f64| limit * (2.0 * rng.u01() - 1.0);
        let tilt_offset = [
            symmetric(imp.max_tilt_offset_rad),
            symmetric(imp.max_tilt_offset_rad),
        ];
        let pulse_phase_s = imp.pulse_period_s * rng.u01();
        let flat = unevenness.warp == 0.0
            && unevenness.bumps.is_empty()
            && (imp.warp_m > 0.0 || imp.dents > 0);
        let mut unevenness = if flat {
            let sign = if rng.u01() < 0.5 { -1.0 } else { 1.0 };
            let bumps = (0..imp.dents)
                .map(|_| {
                    let centre = [size[0] * rng.u01(), size[1] * rng.u01()];
                    let depth = imp.dent_depth_m[0]
                        + (imp.dent_depth_m[1] - imp.dent_depth_m[0]) * rng.u01();
                    Bump {
                        centre,
                        radius: 0.01 + 0.015 * rng.u01(),
                        height: -depth,
                    }
                })
                .collect();
            Unevenness {
                warp: sign * imp.warp_m,
                bumps,
                waves: Vec::new(),
            }
        } else {
            unevenness.clone()
        };
        let patches = (0..8)
            .map(|_| Patch {
                centre: [size[0] * rng.u01(), size[1] * rng.u01()],
                radius: 0.02 + 0.03 * rng.u01(),
                weight: 2.0 * rng.u01() - 1.0,
            })
            .collect();
        // Drawn after the older parts, so a seed's offsets, dents and dust stay what they were.
        let mut within = |[lo, hi]: [f64; 2]| lo + (hi - lo) * rng.u01();
        let deadband_rad = [within(imp.deadband_rad), within(imp.deadband_rad)];
        let backlash_rad = [within(imp.backlash_rad), within(imp.backlash_rad)];
        let servos = [0; 2].map(|_| {
            let mut factor = |spread: f64| within([1.0 - spread, 1.0 + spread]);
            drawn_servo(
                servo,
                factor(imp.servo_speed_spread),
                factor(imp.servo_damping_spread),
                factor(imp.linkage_spread),
            )
        });
        if imp.plywood_pp_m[1] > 0.0 {
            let pp = within(imp.plywood_pp_m);
            unevenness
                .waves
                .extend(plywood(&mut rng, size, pp, imp.plywood_wavelength_m));
        }
        DrawnBoard {
            tilt_offset,
            pulse_phase_s,
            unevenness,
            servos,
            deadband_rad,
            backlash_rad,
            patches,
            spread: imp.rolling_spread,
        }
    }

    /// The factor on the mean rolling resistance at `p`: within 1 ± spread.
    pub fn rolling_factor(&self, p: [f64; 2]) -> f64 {
        if self.spread == 0.0 {
            return 1.0;
        }
        let field: f64 = self
            .patches
            .iter()
            .map(|q| {
                let (dx, dy) = (p[0] - q.centre[0], p[1] - q.centre[1]);
                q.weight * (-(dx * dx + dy * dy) / (2.0 * q.radius * q.radius)).exp()
            })
            .sum();
        1.0 + self.spread * field.clamp(-1.0, 1.0)
    }
}

/// `servo` with its natural frequency, damping ratio and static gain scaled by these factors.
fn drawn_servo(servo: &ServoParams, speed: f64, damping: f64, linkage: f64) -> ServoParams {
    if [speed, damping, linkage] == [1.0; 3] {
        return *servo;
    }
    let omega = (servo.b * servo.k).sqrt() * speed;
    let zeta = servo.a / (2.0 * (servo.b * servo.k).sqrt()) * damping;
    ServoParams {
        a: 2.0 * zeta * omega,
        b: omega * omega / servo.k,
        k2: servo.k2 * linkage,
        ..*servo
    }
}

/// Plywood's unevenness: plane waves of random direction, wavelength and phase, scaled so that
/// the height's peak to peak over the plate (on a 5 mm grid) is `pp`.
fn plywood(rng: &mut SplitMix64, size: [f64; 2], pp: f64, [lo, hi]: [f64; 2]) -> Vec<Wave> {
    let mut waves: Vec<Wave> = (0..PLYWOOD_WAVES)
        .map(|_| Wave {
            direction_rad: std::f64::consts::TAU * rng.u01(),
            wavelength: lo + (hi - lo) * rng.u01(),
            amplitude: 1.0,
            phase: std::f64::consts::TAU * rng.u01(),
        })
        .collect();
    let (nx, ny) = (
        (size[0] / 0.005).ceil() as usize,
        (size[1] / 0.005).ceil() as usize,
    );
    let (mut min, mut max) = (f64::MAX, f64::MIN);
    for i in 0..=nx {
        for j in 0..=ny {
            let p = [
                size[0] * i as f64 / nx as f64,
                size[1] * j as f64 / ny as f64,
            ];
            let h: f64 = waves.iter().map(|w| w.at(p).0).sum();
            min = min.min(h);
            max = max.max(h);
        }
    }
    let scale = if max > min { pp / (max - min) } else { 0.0 };
    for w in &mut waves {
        w.amplitude = scale;
    }
    waves
}

/// The plate's angle behind the gears' and linkage's play: it moves only when the horn pushes
/// it, from either side of a gap of `play` radians.
pub fn take_up_play(plate: f64, horn: f64, play: f64) -> f64 {
    plate.clamp(horn - play, horn + play)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reversing_horn_moves_the_plate_only_after_the_play() {
        let play = 0.5f64.to_radians();
        let mut plate = 0.0;
        // Forward: the plate trails the horn by the play.
        for k in 0..=100 {
            plate = take_up_play(plate, 0.0002 * k as f64, play);
        }
        let top = plate;
        assert!((top - (0.02 - play)).abs() < 1e-12);
        // Back: the plate stays until the horn has crossed the whole gap (2 × play).
        let mut horn = 0.02;
        let mut moved_at = None;
        while horn > -0.02 {
            horn -= 0.0001;
            plate = take_up_play(plate, horn, play);
            if moved_at.is_none() && plate < top {
                moved_at = Some(0.02 - horn);
            }
        }
        let gap = moved_at.unwrap();
        assert!((gap - 2.0 * play).abs() < 2e-4, "moved after {gap} rad");
    }

    fn draw(imp: &Imperfections, seed: u64, level: &Unevenness) -> DrawnBoard {
        DrawnBoard::draw(imp, seed, SIZE, level, &ServoParams::default())
    }

    const SIZE: [f64; 2] = [0.276, 0.231];

    #[test]
    fn a_board_is_its_seed() {
        let imp = Imperfections::default();
        let flat = Unevenness::default();
        let a = draw(&imp, 7, &flat);
        assert_eq!(a, draw(&imp, 7, &flat));
        let b = draw(&imp, 8, &flat);
        assert_ne!(a.tilt_offset, b.tilt_offset);
        for board in [&a, &b] {
            assert!(
                board
                    .tilt_offset
                    .iter()
                    .all(|t| t.abs() <= 0.5f64.to_radians())
            );
            assert!((0.0..0.02).contains(&board.pulse_phase_s));
            assert_eq!(board.unevenness.warp.abs(), 0.0004);
            assert_eq!(board.unevenness.bumps.len(), 4);
            for d in &board.unevenness.bumps {
                assert!((-0.0002..=-0.0001).contains(&d.height), "{d:?}");
            }
        }
        // Rolling resistance stays within ±50 % and does vary.
        let factors: Vec<f64> = (0..400)
            .map(|k| {
                a.rolling_factor([
                    0.276 * (k % 20) as f64 / 20.0,
                    0.231 * (k / 20) as f64 / 20.0,
                ])
            })
            .collect();
        assert!(factors.iter().all(|f| (0.5..=1.5).contains(f)));
        let (lo, hi) = factors
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), f| (l.min(*f), h.max(*f)));
        assert!(hi - lo > 0.3, "{lo}..{hi}");
        // A level with its own unevenness keeps it, under the plywood's waves.
        let own = Unevenness {
            warp: -0.0003,
            bumps: Vec::new(),
            waves: Vec::new(),
        };
        let drawn = draw(&imp, 7, &own).unevenness;
        assert_eq!((drawn.warp, &drawn.bumps), (own.warp, &own.bumps));
        assert_eq!(drawn.waves.len(), PLYWOOD_WAVES);
        // The ideal board has nothing, and the model's servo on both axes.
        let ideal = draw(&Imperfections::none(), 7, &flat);
        assert_eq!(ideal.tilt_offset, [0.0, 0.0]);
        assert_eq!(ideal.unevenness, flat);
        assert_eq!(ideal.rolling_factor([0.1, 0.1]), 1.0);
        assert_eq!(ideal.servos, [ServoParams::default(); 2]);
        assert_eq!(
            (ideal.deadband_rad, ideal.backlash_rad),
            ([0.0; 2], [0.0; 2])
        );
    }

    #[test]
    fn servos_and_linkages_differ_by_axis_and_board_within_their_ranges() {
        let imp = Imperfections::default();
        let model = ServoParams::default();
        let omega0 = (model.b * model.k).sqrt();
        let zeta0 = model.a / (2.0 * omega0);
        let mut gains = Vec::new();
        for seed in 101..=120 {
            let board = draw(&imp, seed, &Unevenness::default());
            let [o, i] = board.servos;
            assert_ne!(o, i, "seed {seed}: both axes the same servo");
            for (k, s) in board.servos.iter().enumerate() {
                let omega = (s.b * s.k).sqrt();
                let zeta = s.a / (2.0 * omega);
                assert!((omega / omega0 - 1.0).abs() <= 0.15 + 1e-12, "{s:?}");
                assert!((zeta / zeta0 - 1.0).abs() <= 0.15 + 1e-12, "{s:?}");
                assert!((s.k2 / model.k2 - 1.0).abs() <= 0.15 + 1e-12, "{s:?}");
                let deadband_us = board.deadband_rad[k] * 630.0;
                assert!((4.0..=5.0).contains(&deadband_us), "{deadband_us} µs");
                let play = board.backlash_rad[k].to_degrees();
                assert!((0.25..=0.5).contains(&play), "{play}°");
                gains.push(s.k2);
            }
        }
        // Over 40 axes the linkage ratio spreads over most of its range.
        let (lo, hi) = gains
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), g| (l.min(*g), h.max(*g)));
        assert!(lo < 0.92 && hi > 1.08, "K₂ from {lo} to {hi}");
    }

    #[test]
    fn the_plywood_is_as_uneven_as_its_peak_to_peak_with_its_wavelengths() {
        let imp = Imperfections::default();
        for seed in [1, 2, 3] {
            let surface = draw(&imp, seed, &Unevenness::default()).unevenness;
            let height = |p: [f64; 2]| surface.waves.iter().map(|w| w.at(p).0).sum::<f64>();
            let (mut lo, mut hi) = (f64::MAX, f64::MIN);
            for i in 0..=100 {
                for j in 0..=100 {
                    let h = height([SIZE[0] * i as f64 / 100.0, SIZE[1] * j as f64 / 100.0]);
                    lo = lo.min(h);
                    hi = hi.max(h);
                }
            }
            let pp = hi - lo;
            assert!((0.00049..=0.00072).contains(&pp), "seed {seed}: {pp} m");
            for w in &surface.waves {
                assert!((0.05..=0.15).contains(&w.wavelength), "{w:?}");
            }
            // The slope the ball feels holds the waves' gradient.
            let p = [0.1, 0.08];
            let g = crate::sim::plate::slope(&surface, SIZE, p);
            let e = 1e-6;
            let dx = (height([p[0] + e, p[1]]) - height([p[0] - e, p[1]])) / (2.0 * e);
            let bumps = crate::sim::plate::slope(
                &Unevenness {
                    waves: Vec::new(),
                    ..surface.clone()
                },
                SIZE,
                p,
            )[0];
            assert!(
                (g[0] - bumps - dx).abs() < 1e-7,
                "{} vs {}",
                g[0] - bumps,
                dx
            );
        }
    }
}
