//! `labyrinth replay FILE…`: a recording in the window (further files as ghosts), or with
//! `--summary` what it holds, run by run.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use labyrinth::record::{read_recording, summarise};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Recordings written by `--record`.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print the runs, their times, falls and RMSOE instead of opening the window.
    #[arg(long)]
    summary: bool,
    /// Start this many seconds into the recording.
    #[arg(long, default_value_t = 0.0)]
    at: f64,
    /// Open paused at `--at` (Space plays).
    #[arg(long)]
    paused: bool,
    /// Save a screenshot (PNG) after `--frames` frames and exit.
    #[arg(long, value_name = "FILE.png")]
    screenshot: Option<PathBuf>,
    #[arg(long, default_value_t = 120)]
    frames: u32,
}

pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    if !args.summary {
        return window(args);
    }
    for path in &args.files {
        let rec = read_recording(path)?;
        for w in &rec.warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
        let h = &rec.header;
        println!(
            "{}: {} on {} ({}), scenario {}, {} sensing, {} Hz, {}, {} ticks",
            path.display(),
            h.controller,
            h.level,
            h.level_hash,
            h.scenario,
            h.sensing,
            h.loop_hz,
            h.date,
            rec.records.len()
        );
        println!("run,direction,seconds,outcome,rmsoe_mm,falls,actors");
        let runs = summarise(&rec.records);
        for r in &runs {
            let (outcome, rmsoe) = match r.end {
                Some((o, rmsoe, _)) => (format!("{o:?}"), format!("{rmsoe:.3}")),
                None => ("unfinished".to_string(), String::new()),
            };
            let actors: Vec<String> = r
                .actors
                .iter()
                .map(|(a, share)| format!("{a} {:.0}%", share * 100.0))
                .collect();
            println!(
                "{},{:?},{:.2},{outcome},{rmsoe},{},{}",
                r.run + 1,
                r.direction,
                r.ticks as f64 / h.loop_hz,
                r.falls,
                actors.join(" ")
            );
        }
        let finished = runs
            .iter()
            .filter(|r| matches!(r.end, Some((labyrinth::runs::Outcome::Finished, _, _))))
            .count();
        let falls: usize = runs.iter().map(|r| r.falls).sum();
        println!("{} runs, {finished} finished, {falls} falls", runs.len());
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "render")]
fn window(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    super::require_display("the replay window", Some("--summary"))?;
    let mut recordings = Vec::new();
    for path in &args.files {
        let rec = read_recording(path)?;
        for w in &rec.warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
        recordings.push(rec);
    }
    let first = &recordings[0].header;
    let level = labyrinth::level::find_level(&first.level)?;
    if labyrinth::record::level_hash(&level) != first.level_hash {
        eprintln!(
            "warning: the level {} has changed since it was recorded; showing it as it is now",
            first.level
        );
    }
    for (path, rec) in args.files.iter().zip(&recordings).skip(1) {
        if rec.header.level != first.level {
            anyhow::bail!(
                "{}: recorded on {}, not on {} like the first recording",
                path.display(),
                rec.header.level,
                first.level
            );
        }
    }
    labyrinth::game::replay::run(labyrinth::game::replay::ReplayOptions {
        level,
        recordings,
        size: (1280, 800),
        screenshot: args.screenshot.map(|p| (p, args.frames)),
        start_s: args.at.max(0.0),
        paused: args.paused,
    })?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(not(feature = "render"))]
fn window(_: ReplayArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!(
        "this labyrinth was built without the `render` feature, so it has no window; \
         --summary prints the runs"
    )
}
