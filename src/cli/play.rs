//! `labyrinth play`: the game window (and `labyrinth` with no command).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Player {
    /// You, with keyboard, mouse or gamepad.
    Human,
    Pid,
    Lwpr2,
    Lwpr4,
}

#[derive(Args, Debug)]
pub struct PlayArgs {
    #[arg(long, default_value = "brio-easy")]
    level: String,
    /// Who plays first (switch any time with 1–4 or the panel).
    #[arg(long, value_enum, default_value_t = Player::Human)]
    controller: Player,
    /// Simulated seconds per second (0.25 to 64; `inf`: as fast as the machine allows).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    #[command(flatten)]
    window: WindowArgs,
    /// Record every tick of the session.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Replace an existing recording.
    #[arg(long)]
    force: bool,
    /// Seed of the board (its drawn imperfections) and of the sensor's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    board: super::board::BoardArgs,
    #[command(flatten)]
    model: super::board::ModelArgs,
    /// Race: the top speed up after each finished run, down after a fall, the best run as a
    /// ghost (also a switch on the panel).
    #[arg(long)]
    race: bool,
}

impl Default for PlayArgs {
    fn default() -> Self {
        PlayArgs {
            level: "brio-easy".into(),
            controller: Player::Human,
            speed: 1.0,
            window: WindowArgs::default(),
            record: None,
            force: false,
            seed: 1,
            board: super::board::BoardArgs {
                board: labyrinth::sim::BoardKind::Realistic,
            },
            model: super::board::ModelArgs { model: None },
            race: false,
        }
    }
}

/// The window's size, and a screenshot for documentation and tests.
#[derive(Args, Debug, Clone)]
pub struct WindowArgs {
    /// Save a screenshot (PNG) after `--frames` frames and exit.
    #[arg(long, value_name = "FILE.png")]
    pub screenshot: Option<PathBuf>,
    #[arg(long, default_value_t = 120)]
    pub frames: u32,
    /// Window size in pixels.
    #[arg(long, default_value = "1280x800")]
    pub size: String,
}

impl Default for WindowArgs {
    fn default() -> Self {
        WindowArgs {
            screenshot: None,
            frames: 120,
            size: "1280x800".into(),
        }
    }
}

/// A window size, and where to save a screenshot after how many frames.
pub type WindowPlan = ((u32, u32), Option<(PathBuf, u32)>);

impl WindowArgs {
    /// The size, checked, and the screenshot plan.
    pub fn parse(&self) -> anyhow::Result<WindowPlan> {
        let size = parse_size(&self.size)?;
        Ok((size, self.screenshot.clone().map(|p| (p, self.frames))))
    }
}

pub fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| anyhow::anyhow!("--size: expected WIDTHxHEIGHT, got {s:?}"))?;
    let (w, h): (u32, u32) = (w.trim().parse()?, h.trim().parse()?);
    if !(200..=8000).contains(&w) || !(200..=8000).contains(&h) {
        anyhow::bail!("--size: {w}x{h} is outside 200..8000 pixels");
    }
    Ok((w, h))
}

#[cfg(feature = "render")]
pub fn run(args: PlayArgs) -> anyhow::Result<ExitCode> {
    use labyrinth::control::Mapping;
    use labyrinth::signals::PlayMode;
    let level = labyrinth::level::find_level(&args.level)?;
    let (size, screenshot) = args.window.parse()?;
    if args.speed.is_nan() || args.speed <= 0.0 {
        anyhow::bail!("--speed must be positive");
    }
    super::require_display("the game window", None)?;
    let record = match &args.record {
        Some(path) => {
            let controller = format!("{:?}", args.controller).to_lowercase();
            Some(super::recording::start(
                path,
                &level,
                "-",
                "sim",
                &controller,
                args.force,
            )?)
        }
        None => None,
    };
    let (model, line) = args.model.estimator(
        &args.board,
        &level,
        args.seed,
        labyrinth::runs::SensingMode::Sim,
    )?;
    eprintln!("{line}");
    // The game plays by the built-in protocol, as `train` and `eval` do; its learners are set
    // up as the protocol's and fall back on its PID.
    let protocol = labyrinth::eval::protocol::LoadedProtocol::built_in().protocol;
    let learner = labyrinth::control::Learner::with_config(Mapping::Lwpr4, protocol.learner);
    let setup = labyrinth::runs::RunSetup {
        sim: args.board.sim(args.seed, &level),
        sensing: args.board.sensing(args.seed),
        model,
        play: labyrinth::app::PlayConfig {
            planner: protocol.planner,
            gains: protocol.pid,
            traditional: protocol.traditional(labyrinth::control::ControllerKind::Lwpr4),
            policy: labyrinth::control::Policy::Learner(learner),
            teacher: None,
            exploration: protocol.exploration,
            rules: protocol.rules,
            hole: protocol.hole_handover,
        },
        ..Default::default()
    };
    let mode = match args.controller {
        Player::Human => PlayMode::Human,
        Player::Pid => PlayMode::Pid,
        Player::Lwpr2 => PlayMode::Learner(Mapping::Lwpr2),
        Player::Lwpr4 => PlayMode::Learner(Mapping::Lwpr4),
    };
    labyrinth::game::run(labyrinth::game::GameOptions {
        level,
        mode,
        speed: args.speed,
        screenshot,
        record,
        size,
        setup,
        race: args.race,
    })?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "render"))]
pub fn run(args: PlayArgs) -> anyhow::Result<ExitCode> {
    args.window.parse()?;
    anyhow::bail!(
        "this labyrinth was built without the `render` feature, so it has no window; \
         build it with default features to play"
    )
}
