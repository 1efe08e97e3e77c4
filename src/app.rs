//! The headless app that tests and command-line tools build on.

use std::time::Duration;

use bevy::app::PluginsState;
use bevy::ecs::schedule::{ScheduleLabel, SingleThreadedExecutor};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;

use crate::schedule::{LoopConfig, LoopPlugin};

/// An app without window or renderer, with the loop's stages, ready to be stepped with
/// [`StepTicks::step_ticks`] as fast as the CPU allows (wall time is never consulted).
pub fn headless_app(config: LoopConfig) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin, LoopPlugin { config }))
        .insert_resource(TimeUpdateStrategy::FixedTimesteps(0));
    single_threaded_fixed_schedules(&mut app);
    app
}

/// The loop's systems run one after another anyway; a single-threaded executor for the fixed
/// schedules saves the cost of waking worker threads every tick and keeps runs deterministic.
pub fn single_threaded_fixed_schedules(app: &mut App) {
    for label in [
        FixedFirst.intern(),
        FixedPreUpdate.intern(),
        FixedUpdate.intern(),
        FixedPostUpdate.intern(),
        FixedLast.intern(),
    ] {
        app.edit_schedule(label, |schedule| {
            schedule.set_executor(SingleThreadedExecutor::new());
        });
    }
}

/// Runs the fixed loop a given number of ticks.
pub trait StepTicks {
    /// Runs exactly `n` ticks of the loop (and one pass of the frame schedules).
    fn step_ticks(&mut self, n: u32);
}

impl StepTicks for App {
    fn step_ticks(&mut self, n: u32) {
        match self.plugins_state() {
            PluginsState::Ready => {
                self.finish();
                self.cleanup();
            }
            PluginsState::Finished => self.cleanup(),
            PluginsState::Adding | PluginsState::Cleaned => {}
        }
        // Bevy's time starts with a zero delta: the first update advances no fixed ticks.
        if self
            .world()
            .resource::<Time<Real>>()
            .first_update()
            .is_none()
        {
            self.insert_resource(TimeUpdateStrategy::FixedTimesteps(0));
            self.update();
        }
        let timestep = self.world().resource::<Time<Fixed>>().timestep();
        let span = (timestep * n).max(Duration::from_millis(250));
        self.world_mut()
            .resource_mut::<Time<Virtual>>()
            .set_max_delta(span);
        self.insert_resource(TimeUpdateStrategy::FixedTimesteps(n));
        self.update();
    }
}
