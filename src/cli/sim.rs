//! `labyrinth sim bench`: how fast the simulated board runs, headless, through the loop.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use bevy::prelude::*;
use clap::{Args, Subcommand};
use labyrinth::level::find_level;
use labyrinth::signals::{Actor, ControlSignal};
use labyrinth::sim::VisionPlugin;
use labyrinth::sim::{BallLost, BoardSim, GoalReached, ResetRun, SimConfig, SimPlugin, SimSensor};
use labyrinth::{LoopConfig, LoopSystems, StepTicks, headless_app};

#[derive(Args, Debug)]
pub struct SimArgs {
    #[command(subcommand)]
    pub action: SimAction,
}

#[derive(Subcommand, Debug)]
pub enum SimAction {
    /// Run the simulation headless with a fixed tilt pattern and print its speed.
    Bench {
        #[arg(long, default_value = "brio-hard")]
        level: String,
        /// Simulated seconds.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Physics steps per second.
        #[arg(long, default_value_t = 1000.0)]
        physics_hz: f64,
        /// Control loop ticks per second.
        #[arg(long, default_value_t = 50.0)]
        loop_hz: f64,
        /// How the loop sees the ball: the simulated sensor, or the synthetic camera and the
        /// vision pipeline (much slower: a frame is rendered every tick).
        #[arg(long, value_enum, default_value_t = Sensing::Sim)]
        sensing: Sensing,
        /// Seed of the board (its drawn imperfections) and of the sensor's noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        board: super::board::BoardArgs,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensing {
    Sim,
    Vision,
}

#[derive(Resource, Default)]
struct Tally {
    falls: u32,
    goals: u32,
}

pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    let SimAction::Bench {
        level,
        seconds,
        physics_hz,
        loop_hz,
        sensing,
        seed,
        board: board_args,
    } = args.action;
    let level = find_level(&level)?;
    let config = SimConfig {
        physics_hz,
        ..board_args.sim(seed, &level)
    };
    let board = BoardSim::new(&level, config).context("building the simulated board")?;
    let mut app = headless_app(LoopConfig { rate_hz: loop_hz });
    match sensing {
        Sensing::Sim => app.add_plugins(SimPlugin::new(
            board,
            Some(SimSensor::new(board_args.sensing(seed))),
        )),
        Sensing::Vision => app.add_plugins(SimPlugin::new(board, None)).add_plugins(
            VisionPlugin::calibrated(&board_args.sensing(seed))
                .context("calibrating the synthetic camera")?,
        ),
    };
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
    let elapsed = wall.elapsed().as_secs_f64();
    let tally = app.world().resource::<Tally>();
    println!(
        "level {}: {seconds} s simulated at {physics_hz} Hz physics, {loop_hz} Hz loop, {sensing:?} sensing, {:?} board",
        level.name, board_args.board
    );
    println!("runs ended: {} falls, {} goals", tally.falls, tally.goals);
    let loop_ticks = app.world().resource::<labyrinth::LoopTick>().0;
    println!(
        "simulated: {:.3} s in {loop_ticks} loop ticks",
        loop_ticks as f64 / loop_hz
    );
    println!("wall time: {elapsed:.3} s");
    println!("realtime factor: {:.1}", seconds / elapsed);
    Ok(ExitCode::SUCCESS)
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
