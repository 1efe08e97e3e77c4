//! `labyrinth sim bench`: the simulated board headless through the loop with a slow Lissajous
//! tilt in the controllers' place (restarting after each fall or goal), timed.

use std::time::Instant;

use bevy::prelude::*;

use super::{BallLost, GoalReached, ResetRun, SensingConfig, SimConfig};
use crate::app::{BoardSetup, BuildError, Shell, StepTicks, board_app};
use crate::level::Level;
use crate::runs::SensingMode;
use crate::schedule::{LoopConfig, LoopSystems, LoopTick};
use crate::signals::{Actor, ControlSignal};

/// How fast the board ran, and what happened on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchReport {
    pub falls: u32,
    pub goals: u32,
    pub loop_ticks: u64,
    pub wall_s: f64,
    /// The share of physics steps exact rolling took (the rest: rapier's contact solver).
    pub exact_share: f64,
}

#[derive(Resource, Default)]
struct Tally {
    falls: u32,
    goals: u32,
}

/// Runs `seconds` of `level` on a board of `config` at `loop_hz`, sensed as `mode` says.
pub fn bench(
    level: &Level,
    (config, sensing, mode): (SimConfig, SensingConfig, SensingMode),
    loop_hz: f64,
    seconds: f64,
) -> Result<BenchReport, BuildError> {
    let board = BoardSetup::Simulated {
        sim: config,
        sensing,
        mode,
    };
    let mut app = board_app(
        Shell::Stepped(LoopConfig { rate_hz: loop_hz }),
        level,
        board,
    )?;
    app.init_resource::<Tally>()
        .add_systems(FixedUpdate, tilt_pattern.in_set(LoopSystems::Control))
        .add_systems(FixedUpdate, restart_after_a_run.in_set(LoopSystems::Learn));
    let ticks = (seconds * loop_hz).round() as u32;
    let wall = Instant::now();
    let mut done = 0;
    while done < ticks {
        let chunk = (ticks - done).min(500);
        app.step_ticks(chunk);
        done += chunk;
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let tally = app.world().resource::<Tally>();
    Ok(BenchReport {
        falls: tally.falls,
        goals: tally.goals,
        loop_ticks: app.world().resource::<LoopTick>().0,
        wall_s,
        exact_share: app.world().resource::<super::SimBoard>().0.exact_share(),
    })
}

/// A slow Lissajous tilt: the ball tours the board, meets walls and holes.
fn tilt_pattern(time: Res<Time>, mut control: ResMut<ControlSignal>) {
    let t = time.elapsed_secs_f64();
    let amplitude = 3f64.to_radians();
    control.u = [
        amplitude * (2.0 * std::f64::consts::PI * 0.4 * t).sin(),
        amplitude * (2.0 * std::f64::consts::PI * 0.27 * t).cos(),
    ];
    control.actor = Actor::Nobody;
}

fn restart_after_a_run(
    mut lost: MessageReader<BallLost>,
    mut goal: MessageReader<GoalReached>,
    mut tally: ResMut<Tally>,
    mut reset: MessageWriter<ResetRun>,
) {
    let (l, g) = (lost.read().count() as u32, goal.read().count() as u32);
    tally.falls += l;
    tally.goals += g;
    if l + g > 0 {
        reset.write(ResetRun);
    }
}
