//! `labyrinth sim bench`: how fast the simulated board runs, headless, through the loop.

use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};
use labyrinth::level::find_level;
use labyrinth::runs::SensingMode;
use labyrinth::sim::SimConfig;
use labyrinth::sim::bench::bench;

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
        #[arg(long, value_enum, default_value_t = SensingMode::Sim)]
        sensing: SensingMode,
        /// Seed of the board (its drawn imperfections) and of the sensor's noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Every physics step through rapier's contact solver, as before exact rolling on the
        /// open plate (to compare).
        #[arg(long)]
        rapier_only: bool,
        #[command(flatten)]
        board: super::board::BoardArgs,
    },
}

pub fn run(args: SimArgs) -> anyhow::Result<ExitCode> {
    let SimAction::Bench {
        level,
        seconds,
        physics_hz,
        loop_hz,
        sensing,
        seed,
        rapier_only,
        board: board_args,
    } = args.action;
    let level = find_level(&level)?;
    let config = SimConfig {
        physics_hz,
        exact_rolling: !rapier_only,
        ..board_args.sim(seed, &level)
    };
    let board = (config, board_args.sensing(seed), sensing);
    let report = bench(&level, board, loop_hz, seconds).context("building the simulated board")?;
    println!(
        "level {}: {seconds} s simulated at {physics_hz} Hz physics, {loop_hz} Hz loop, {sensing:?} sensing, {:?} board",
        level.name, board_args.board
    );
    println!("runs ended: {} falls, {} goals", report.falls, report.goals);
    println!(
        "simulated: {:.3} s in {} loop ticks",
        report.loop_ticks as f64 / loop_hz,
        report.loop_ticks
    );
    println!(
        "physics steps by exact rolling: {:.0} % (the rest near contacts, by rapier)",
        100.0 * report.exact_share
    );
    println!("wall time: {:.3} s", report.wall_s);
    println!("realtime factor: {:.1}", seconds / report.wall_s);
    Ok(ExitCode::SUCCESS)
}
