//! `eval --table`: the flags checked, the library's table (`labyrinth::eval::table`) made and
//! printed, its files written.

use std::path::Path;
use std::process::ExitCode;

use anyhow::bail;
use labyrinth::control::Signs;
use labyrinth::eval::table::{self, Table};

use super::{EvalArgs, bar};

/// Refuses what is for one scenario and controller.
pub(super) fn refuse_single_flags(args: &EvalArgs) -> anyhow::Result<()> {
    for (flag, given) in [
        ("--load-model", args.load_model.is_some()),
        ("--pretrain", !args.pretrain.is_empty()),
        ("--record", args.record.is_some()),
        ("--follow-sign-map", args.sign_map.signs() == Signs::SignMap),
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
    println!("{}", super::commit_line());
    println!("{}", settings.protocol()?.line());
    let identified = table::identify(&seeds, |level, seed| Ok(settings.estimator(level, seed)?))?;
    for line in identified.lines() {
        println!("{line}");
    }
    let progress = bar(settings.runs * identified.jobs().len());
    progress.set_message("table");
    let made = identified.run(
        |job, model| Ok(args.options(job.scenario, job.controller, job.seed, model)?),
        &|done| progress.set_position(done as u64),
    );
    progress.finish_and_clear();
    let made = made?;
    write_and_print(&made, args.out(), args.save_model.as_deref())?;
    Ok(ExitCode::SUCCESS)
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
