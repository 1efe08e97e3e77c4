//! `eval --table`: the flags checked, the library's table (`labyrinth::eval::table`) made and
//! printed, its files written.

use std::process::ExitCode;

use anyhow::bail;
use labyrinth::control::Signs;
use labyrinth::eval::table;

use super::{EvalArgs, bar};

pub(super) fn table(args: &EvalArgs) -> anyhow::Result<ExitCode> {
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
    let seeds = args.seed_list()?;
    let identified = table::identify(&seeds, |level, seed| {
        Ok(args
            .model
            .estimator(&args.board, level, seed, args.sensing)?)
    })?;
    for line in identified.lines() {
        println!("{line}");
    }
    let progress = bar(args.runs * identified.jobs().len());
    progress.set_message("table");
    let made = identified.run(
        |job, model| Ok(args.options(job.scenario, job.controller, job.seed, model)?),
        &|done| progress.set_position(done as u64),
    );
    progress.finish_and_clear();
    let made = made?;
    made.write(&args.out, args.save_model.as_deref())?;
    print!("{}", made.markdown());
    if let Some(line) = made.write_camera_errors(&args.out)? {
        println!("{line}");
    }
    Ok(ExitCode::SUCCESS)
}
