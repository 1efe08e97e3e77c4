//! How fast the simulated world runs against the wall clock: real time, slower, faster, or as
//! fast as the machine allows. Physics and the loop always take every step; at high speed a
//! rendered frame just covers many of them.

use std::time::Duration;

use bevy::prelude::*;

/// The speeds the controls step through; the last is "as fast as possible".
pub const STEPS: [f64; 10] = [
    0.25,
    0.5,
    1.0,
    2.0,
    4.0,
    8.0,
    16.0,
    32.0,
    64.0,
    f64::INFINITY,
];

#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct Speed {
    /// Index into [`STEPS`].
    pub step: usize,
    pub paused: bool,
}

impl Default for Speed {
    fn default() -> Self {
        Speed {
            step: 2,
            paused: false,
        }
    }
}

impl Speed {
    pub fn factor(&self) -> f64 {
        STEPS[self.step]
    }

    pub fn faster(&mut self) {
        self.step = (self.step + 1).min(STEPS.len() - 1);
    }

    pub fn slower(&mut self) {
        self.step = self.step.saturating_sub(1);
    }

    pub fn label(&self) -> String {
        match self.factor() {
            f if f.is_infinite() => "max".to_string(),
            f => format!("{f}×"),
        }
    }

    /// Closest step to a factor (for `--speed`).
    pub fn from_factor(factor: f64) -> Speed {
        // Compared on a log scale, with "max" standing for a million.
        let log = |f: f64| f.clamp(1e-3, 1e6).ln();
        let step = (0..STEPS.len())
            .min_by(|&a, &b| {
                let d = |k: usize| (log(STEPS[k]) - log(factor)).abs();
                d(a).total_cmp(&d(b))
            })
            .unwrap_or(2);
        Speed {
            step,
            paused: false,
        }
    }
}

pub fn plugin(app: &mut App) {
    app.init_resource::<Speed>().add_systems(First, apply);
}

fn apply(speed: Res<Speed>, mut time: ResMut<Time<Virtual>>) {
    if !speed.is_changed() {
        return;
    }
    if speed.paused {
        time.pause();
        return;
    }
    time.unpause();
    // Bevy clamps a frame's wall-clock delta to `max_delta` before scaling it by the speed, so
    // the cap is set in wall time: a frame covers at most `MAX_SIMULATED_PER_FRAME` of
    // simulation (200 ticks), and a slow frame lowers the frame rate, not the loop's steps.
    let f = match speed.factor() {
        f if f.is_infinite() => 1000.0,
        f => f,
    };
    time.set_relative_speed_f64(f);
    time.set_max_delta(Duration::from_secs_f64(
        (MAX_SIMULATED_PER_FRAME / f).min(0.25),
    ));
}

/// Simulated seconds one rendered frame may cover.
const MAX_SIMULATED_PER_FRAME: f64 = 4.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_step_and_saturate() {
        let mut s = Speed::default();
        assert_eq!(s.factor(), 1.0);
        for _ in 0..20 {
            s.faster();
        }
        assert!(s.factor().is_infinite());
        assert_eq!(s.label(), "max");
        assert_eq!(Speed::from_factor(8.0).factor(), 8.0);
        assert_eq!(Speed::from_factor(1e9).label(), "max");
        assert_eq!(Speed::from_factor(f64::INFINITY).label(), "max");
    }
}
