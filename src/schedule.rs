//! The loop's stages, declared and ordered once, in `FixedUpdate` at the loop rate.

use bevy::prelude::*;

/// One tick of the control loop runs these in order. Modules join a stage with
/// `.in_set(LoopSystems::X)`; they never order stages themselves.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LoopSystems {
    /// Take a camera frame, or the simulated measurement.
    Sense,
    /// Turn a frame into a ball measurement (vision).
    Perceive,
    /// Filter measurements into the ball's state (Kalman).
    Estimate,
    /// Pick the target on the path and the desired velocity.
    Plan,
    /// Choose the control signal (human, PID or LWPR).
    Control,
    /// Train the learner on (previous state, control, new state).
    Learn,
    /// Send the control signal to the servos (simulated or real).
    Actuate,
    /// Score the tick: the run protocol ends and logs runs; who played the tick is counted.
    Score,
    /// Keep what the scored tick did: recordings, a session's runs, the scene's pose.
    Record,
}

impl LoopSystems {
    pub const ALL: [LoopSystems; 9] = [
        LoopSystems::Sense,
        LoopSystems::Perceive,
        LoopSystems::Estimate,
        LoopSystems::Plan,
        LoopSystems::Control,
        LoopSystems::Learn,
        LoopSystems::Actuate,
        LoopSystems::Score,
        LoopSystems::Record,
    ];
}

/// Settings of the control loop.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Ticks per second of the control loop (the paper's camera rate).
    pub rate_hz: f64,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig { rate_hz: 50.0 }
    }
}

impl LoopConfig {
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

/// How many loop ticks have run; incremented before Sense.
#[derive(Resource, Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct LoopTick(pub u64);

/// Sets the loop rate and chains the stages.
#[derive(Default)]
pub struct LoopPlugin {
    pub config: LoopConfig,
}

impl Plugin for LoopPlugin {
    fn build(&self, app: &mut App) {
        assert!(
            self.config.rate_hz.is_finite() && self.config.rate_hz > 0.0,
            "loop rate must be positive, got {}",
            self.config.rate_hz
        );
        app.insert_resource(self.config)
            .insert_resource(Time::<Fixed>::from_hz(self.config.rate_hz))
            .init_resource::<LoopTick>()
            .configure_sets(
                FixedUpdate,
                (
                    LoopSystems::Sense,
                    LoopSystems::Perceive,
                    LoopSystems::Estimate,
                    LoopSystems::Plan,
                    LoopSystems::Control,
                    LoopSystems::Learn,
                    LoopSystems::Actuate,
                    LoopSystems::Score,
                    LoopSystems::Record,
                )
                    .chain(),
            )
            .add_systems(FixedFirst, |mut tick: ResMut<LoopTick>| tick.0 += 1);
    }
}
