//! `labyrinth sysid`: identify the estimator's model from an excitation run of the loop (on the
//! simulated board, or a real one through its camera and servos), or from a recording.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use labyrinth::StepTicks;
use labyrinth::app::{BoardSetup, Shell, build_excitation};
use labyrinth::estimation::excitation::{Excitation, plate_of};
use labyrinth::estimation::identify::{ExcitationLog, ExcitePlugin, SharedLog};
use labyrinth::estimation::sysid_csv::read_csv;
use labyrinth::estimation::{SysidLog, estimator_from, identify_both};
use labyrinth::level::{Level, find_level};
use labyrinth::runs::SensingMode;
use labyrinth::sim::excitation::identification_report;

#[derive(Args, Debug)]
pub struct SysidArgs {
    /// Level to excite the simulated board on (a flat one keeps walls out of the data).
    #[arg(long, default_value = "flat-sine")]
    level: String,
    /// Simulated seconds of excitation.
    #[arg(long, default_value_t = 180.0)]
    seconds: f64,
    /// Seed of the board (its drawn imperfections) and of the excitation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Identify the simulated boards of several seeds (`101-110`, `1,2,3`) and print a
    /// Markdown table of each one's latency and servos against the truth (writes no model).
    #[arg(long, value_name = "SEEDS", conflicts_with_all = ["csv", "recording"])]
    table: Option<String>,
    #[command(flatten)]
    board: super::board::BoardArgs,
    /// Identify from a recording instead: CSV with columns t,u_outer,u_inner,y_outer,y_inner
    /// (seconds, radians, metres; an empty y means no measurement that tick).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "recording")]
    csv: Option<PathBuf>,
    /// Identify from a session recording (`--record` of play, train or hardware): its
    /// commands and measured positions. Varied commands (you playing) identify better than a
    /// controller's.
    #[arg(long, value_name = "FILE")]
    recording: Option<PathBuf>,
    /// Ticks the data's measurements are known to lag their positions (default 0: the latency
    /// is identified; give it only if the data's stamps say it). With the simulated board:
    /// its camera's true latency, which the identification is not told.
    #[arg(long)]
    latency: Option<usize>,
    #[cfg(feature = "servo")]
    #[command(flatten)]
    real: RealBoardArgs,
    /// Where to write the identified model (the estimator reads it with --model).
    #[arg(long, value_name = "FILE", default_value = "estimator.ron")]
    out: PathBuf,
    /// Overwrite the output file.
    #[arg(long)]
    force: bool,
}

/// A real board to excite (feature `servo`).
#[cfg(feature = "servo")]
#[derive(Args, Debug)]
struct RealBoardArgs {
    /// Excite a real board instead (or `board-sim`'s), in real time for `--seconds`: its camera
    /// (as `labyrinth hardware --camera`) …
    #[arg(long, value_name = "DEV", requires = "servo", conflicts_with_all = ["csv", "recording"])]
    camera: Option<String>,
    /// … and its servo controller's port (as `labyrinth hardware --servo`).
    #[arg(long, value_name = "PORT", requires = "camera")]
    servo: Option<String>,
    #[arg(long, value_enum, default_value_t = labyrinth::hardware::Protocol::Maestro)]
    protocol: labyrinth::hardware::Protocol,
    /// The real board's calibration file (default: the one `labyrinth calibrate` saves).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
}

pub fn run(args: SysidArgs) -> anyhow::Result<ExitCode> {
    if let Some(seeds) = &args.table {
        return table(&args, seeds);
    }
    if args.out.exists() && !args.force {
        bail!(
            "{} exists; pass --force to overwrite it",
            args.out.display()
        );
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        bail!("--seconds must be positive");
    }
    let level = find_level(&args.level)?;
    let truth = args.board.sim(args.seed, &level);
    let file_latency = args.latency.unwrap_or(0);
    #[cfg(feature = "servo")]
    let real = args.real.camera.is_some();
    #[cfg(not(feature = "servo"))]
    let real = false;
    let (log, from_sim) = match (&args.csv, &args.recording, real) {
        (Some(path), _, _) => (read_csv(path, file_latency)?, false),
        (None, Some(path), _) => (read_session(path, file_latency)?, false),
        (None, None, true) => (excite_real_board(&args, &level)?, false),
        (None, None, false) => {
            let mut sensing = args.board.sensing(args.seed);
            if let Some(latency) = args.latency {
                sensing = sensing.late_by(latency);
            }
            let board = BoardSetup::Simulated {
                sim: truth.clone(),
                sensing,
                mode: SensingMode::Sim,
            };
            let (excite, out) = excitation(&args, &level);
            let shell = Shell::Stepped(labyrinth::LoopConfig::default());
            let mut app = build_excitation(shell, &plate_of(&level), board, excite)
                .context("building the simulated board")?;
            while out.lock().map(|o| o.is_none()).unwrap_or(false) {
                app.step_ticks(250);
            }
            (take(&out)?, true)
        }
    };
    let identified = identify_both(&log)?;
    if from_sim {
        let sensing = args.board.sensing(args.seed);
        let sensing = args.latency.map_or(sensing, |l| sensing.late_by(l));
        println!("{}", sensing.latency_truth_line());
    }
    let truth = from_sim.then(|| truth.drawn(&level));
    for line in identification_report(&log, &identified, truth.as_ref()) {
        println!("{line}");
    }
    let model = estimator_from(&identified);
    labyrinth::ron_file::write_atomic(&args.out, model.to_ron().as_bytes())
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The excitation of `--seed` for `--seconds` at the loop's rate, and where its log will be.
fn excitation(args: &SysidArgs, level: &Level) -> (ExcitePlugin, SharedLog) {
    let loop_hz = labyrinth::LoopConfig::default().rate_hz;
    let excitation = Excitation {
        loop_hz,
        seconds: args.seconds,
        seed: args.seed,
    };
    let out = SharedLog::default();
    let plugin = ExcitePlugin {
        log: ExcitationLog::new(&plate_of(level), &excitation),
        ticks: (args.seconds * loop_hz).round() as usize,
        out: out.clone(),
    };
    (plugin, out)
}

fn take(out: &SharedLog) -> anyhow::Result<SysidLog> {
    out.lock()
        .ok()
        .and_then(|mut o| o.take())
        .context("the excitation ended before its time (interrupted?)")
}

/// The excitation played on a real board (or `board-sim`) in real time, through the camera and
/// the servos as `labyrinth hardware` plays it.
#[cfg(feature = "servo")]
fn excite_real_board(args: &SysidArgs, level: &Level) -> anyhow::Result<SysidLog> {
    use super::devices::{CameraArgs, ServoArgs};
    let real = &args.real;
    let (config, _) = super::hardware::load_config(real.config.clone())?;
    let retry = std::time::Duration::from_secs_f64(config.retry_s);
    labyrinth::hardware::safety::install_panic_hook();
    labyrinth::hardware::safety::install_ctrl_c_handler().map_err(anyhow::Error::msg)?;
    let servo = ServoArgs {
        servo: real.servo.clone().context("--servo")?,
        protocol: real.protocol,
        baud: 115_200,
    };
    let servos = servo.open(config.calibration, retry)?;
    let camera = CameraArgs {
        camera: real.camera.clone().context("--camera")?,
        resolution: None,
        fps: None,
        format: None,
        loop_frames: false,
    };
    let capture = camera.open(retry)?;
    let board = BoardSetup::Real {
        config,
        capture,
        servos,
    };
    let (excite, out) = excitation(args, level);
    eprintln!("exciting the board for {} s", args.seconds);
    let mut app = build_excitation(Shell::RealTime, level, board, excite)?;
    app.run();
    take(&out)
}

#[cfg(not(feature = "servo"))]
fn excite_real_board(_: &SysidArgs, _: &Level) -> anyhow::Result<SysidLog> {
    bail!("built without the `servo` feature: no real board to excite")
}

/// A session recording as identification data: each tick's command and measured position.
fn read_session(path: &std::path::Path, latency: usize) -> anyhow::Result<SysidLog> {
    let rec = labyrinth::record::read_recording(path)?;
    for w in &rec.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    rec.sysid_log(latency)
        .with_context(|| format!("{}: too few ticks to identify from", path.display()))
}

/// `--table SEEDS`: the simulated boards of the seeds identified, against their truth.
fn table(args: &SysidArgs, seeds: &str) -> anyhow::Result<ExitCode> {
    let seeds = labyrinth::eval::parse_seeds(seeds).map_err(anyhow::Error::msg)?;
    let level = find_level(&args.level)?;
    let kind = args.board.board;
    let latency = args.latency;
    let board = |seed: u64| {
        let sensing = kind.sensing(seed);
        let sensing = latency.map_or(sensing, |l| sensing.late_by(l));
        (kind.sim(seed, &level), sensing)
    };
    let rows =
        labyrinth::sim::excitation::identification_table(&level, &board, &seeds, args.seconds)?;
    println!(
        "`labyrinth sysid --table {} --board {} --seconds {}`: identified value (error)",
        args.table.as_deref().unwrap_or_default(),
        match kind {
            labyrinth::sim::BoardKind::Realistic => "realistic",
            labyrinth::sim::BoardKind::Ideal => "ideal",
        },
        args.seconds
    );
    println!();
    for line in labyrinth::sim::excitation::identification_markdown(&rows) {
        println!("{line}");
    }
    Ok(ExitCode::SUCCESS)
}
