//! `eval --table`: the flags checked, the library's table (`labyrinth::eval::table`) made and
//! printed, its files written.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, bail};
use labyrinth::control::Signs;
use labyrinth::eval::report;
use labyrinth::eval::table::{self, Table};
use labyrinth::ron_file::write_atomic;

use super::{EvalArgs, bar};

/// Refuses what is for one scenario and controller.
pub(super) fn refuse_single_flags(args: &EvalArgs) -> anyhow::Result<()> {
    for (flag, given) in [
        ("--load-model", args.load_model.is_some()),
        ("--pretrain", !args.pretrain.is_empty()),
        ("--record", args.record.is_some()),
        ("--teacher", args.settings.teacher.is_some()),
    ] {
        if given {
            bail!("{flag} is for one scenario and controller, not --table");
        }
    }
    Ok(())
}

pub(super) fn table(args: &EvalArgs) -> anyhow::Result<ExitCode> {
    refuse_single_flags(args)?;
    let seeds = args.seed_list()?;
    let settings = &args.settings;
    let commit = super::commit_line();
    if args.report.is_some() {
        if !commit.ends_with("(clean)") {
            bail!(
                "--report writes the results page only from a clean checkout, so that its commit \
                 says what made it: {commit}"
            );
        }
        if settings.sign_map.follow_sign_map {
            bail!(
                "--report plays the table both without and with the sign map; drop --follow-sign-map"
            );
        }
    }
    println!("{commit}");
    println!("{}", settings.protocol()?.line());
    let started = std::time::Instant::now();
    let identified = table::identify(&seeds, |level, seed| Ok(settings.estimator(level, seed)?))?;
    for line in identified.lines() {
        println!("{line}");
    }
    let play = |signs: Signs, message: &str| -> anyhow::Result<Table> {
        let progress = bar(settings.runs * identified.jobs().len());
        progress.set_message(message.to_string());
        let made = identified.run(
            |job, model| {
                let mut options = settings.options(
                    job.scenario,
                    job.controller,
                    job.seed,
                    model,
                    false,
                    Some(job.taught),
                )?;
                options.signs = signs;
                Ok(options)
            },
            &|done| progress.set_position(done as u64),
        );
        progress.finish_and_clear();
        Ok(made?)
    };
    let Some(page_path) = &args.report else {
        let made = play(settings.sign_map.signs(), "table")?;
        write_and_print(&made, args.out(), args.save_model.as_deref())?;
        return Ok(ExitCode::SUCCESS);
    };
    let mut tables = Vec::new();
    for (signs, folder) in [(Signs::Paper, "map-off"), (Signs::SignMap, "map-on")] {
        let made = play(signs, folder)?;
        let out = args.out().join(folder);
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        println!("{folder}:");
        write_and_print(
            &made,
            &out,
            args.save_model
                .as_deref()
                .map(|d| d.join(folder))
                .as_deref(),
        )?;
        tables.push(made);
    }
    let provenance = report::Provenance {
        command: command_line(),
        commit,
        protocol: settings.protocol()?.line(),
        machine: machine(),
        wall_s: started.elapsed().as_secs_f64(),
        seeds: labyrinth::eval::seeds_text(&seeds),
        runs: settings.runs,
    };
    let text = report::page(&provenance, &tables[0], &tables[1]);
    write_atomic(page_path, text.as_bytes())
        .with_context(|| format!("writing {}", page_path.display()))?;
    println!("wrote the results page to {}", page_path.display());
    Ok(ExitCode::SUCCESS)
}

/// The command as typed, the program named `labyrinth`.
fn command_line() -> String {
    let words: Vec<String> = std::env::args().skip(1).collect();
    let quoted =
        shlex::try_join(words.iter().map(String::as_str)).unwrap_or_else(|_| words.join(" "));
    format!("labyrinth {quoted}")
}

/// The cores and system a page was made on.
fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .map_or(String::new(), |m| format!(", {m}"));
    format!(
        "{cores} cores{model}, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

/// The table's files written into `out` (and its learners into `save_model`), its Markdown and
/// the camera's error printed: the same for `--table` and `--merge`.
pub(super) fn write_and_print(
    made: &Table,
    out: &Path,
    save_model: Option<&Path>,
) -> anyhow::Result<()> {
    made.write(out, save_model)?;
    print!("{}", made.markdown());
    if let Some(line) = made.write_camera_errors(out)? {
        println!("{line}");
    }
    Ok(())
}
