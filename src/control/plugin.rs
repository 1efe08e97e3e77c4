//! The Control stage's shell: the decision (`decide`) reads the state, the target, the learner
//! and who plays, and writes the `ControlSignal`.

use bevy::prelude::*;

use super::decide::{ControlSetup, Controllers, Tick};
use crate::learning::Learning;
use crate::level::ActiveLevel;
use crate::schedule::{LoopConfig, LoopSystems};
use crate::signals::{
    BallState, ControlSignal, LearnerPart, RunBegun, RunsEnded, Target, WhoPlays,
};

/// The controller's choice in the Control stage; a real board may override it after this (to
/// hold the board level).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct ChooseControl;

/// The Control stage (needs the `ActiveLevel` first, and the `Learning` of the Learn stage).
pub struct ControlPlugin(pub ControlSetup);

impl Plugin for ControlPlugin {
    fn build(&self, app: &mut App) {
        let level = app
            .world()
            .get_resource::<ActiveLevel>()
            .map(|l| l.0.clone())
            .expect("ControlPlugin needs the ActiveLevel first");
        app.insert_resource(Controllers::new(&self.0, &level))
            .init_resource::<RunsEnded>()
            .init_resource::<LearnerPart>()
            .add_message::<RunBegun>()
            .add_systems(
                FixedUpdate,
                control.in_set(LoopSystems::Control).in_set(ChooseControl),
            )
            .add_systems(FixedUpdate, new_run.in_set(LoopSystems::Record));
    }
}

/// What the Control stage reads.
#[derive(bevy::ecs::system::SystemParam)]
struct Inputs<'w> {
    learning: Res<'w, Learning>,
    runs_ended: Res<'w, RunsEnded>,
    state: Res<'w, BallState>,
    target: Res<'w, Target>,
    config: Res<'w, LoopConfig>,
    who: Option<Res<'w, WhoPlays>>,
}

/// A new run: the PIDs' integrators and the run's tally start from zero.
fn new_run(mut begun: MessageReader<RunBegun>, mut controllers: ResMut<Controllers>) {
    if begun.read().count() > 0 {
        controllers.new_run();
    }
}

fn control(
    inputs: Inputs,
    mut controllers: ResMut<Controllers>,
    mut signal: ResMut<ControlSignal>,
    mut part: ResMut<LearnerPart>,
) {
    *signal = controllers.decide(&Tick {
        learner: inputs.learning.learner.as_ref(),
        runs_ended: inputs.runs_ended.0,
        state: &inputs.state,
        target: &inputs.target,
        dt: inputs.config.period_s(),
        who: inputs.who.map(|w| (w.mode, w.human_u)),
    });
    part.share = controllers.learner_share();
}
