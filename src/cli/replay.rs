//! `labyrinth replay FILE --summary`: what a recording holds, run by run.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use labyrinth::record::{read_recording, summarise};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Recordings written by `--record`.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print the runs, their times, falls and RMSOE.
    #[arg(long)]
    summary: bool,
}

pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    if !args.summary {
        anyhow::bail!(
            "replaying in a window needs the game window, which this build does not have yet; \
             --summary prints the runs"
        );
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
            .filter(|r| matches!(r.end, Some((labyrinth::eval::Outcome::Finished, _, _))))
            .count();
        let falls: usize = runs.iter().map(|r| r.falls).sum();
        println!("{} runs, {finished} finished, {falls} falls", runs.len());
    }
    Ok(ExitCode::SUCCESS)
}
