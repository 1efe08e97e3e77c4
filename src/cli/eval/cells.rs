//! `eval --table --plan FILE`, `eval --cell LINE` and `eval --merge DIR…`: the table's cells
//! written one a line, one played, and the played ones pooled into the table.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, anyhow, bail};
use clap::{Parser, ValueEnum};
use labyrinth::eval::cells::{self, CellResult};
use labyrinth::eval::table::{self, TableJob};
use labyrinth::eval::{Scenario, Taught, parse_seeds, seeds_text};
use labyrinth::level::find_level;
use labyrinth::ron_file::write_atomic;

use super::super::train::Controller;
use super::table::{refuse_single_flags, write_and_print};
use super::{EvalArgs, Settings, bar};

/// One line of a plan: a table's job and the settings all its jobs share.
#[derive(Parser, Debug)]
#[command(name = "eval --cell", no_binary_name = true)]
struct CellLine {
    #[arg(long, value_enum)]
    scenario: Scenario,
    #[arg(long, value_enum)]
    controller: Controller,
    /// Who teaches the row's first runs.
    #[arg(long, value_enum, default_value_t = Taught::None)]
    row_teacher: Taught,
    #[arg(long)]
    seed: u64,
    /// The table's seeds, in its order.
    #[arg(long, value_name = "LIST")]
    table_seeds: String,
    #[command(flatten)]
    settings: Settings,
}

fn name(value: impl ValueEnum) -> String {
    value
        .to_possible_value()
        .expect("no value is hidden")
        .get_name()
        .to_string()
}

impl Settings {
    /// The flags that play these settings, every one written out (a plan outlives defaults).
    fn line(&self) -> anyhow::Result<String> {
        let mut words = vec![
            "--runs".to_string(),
            self.runs.to_string(),
            "--board".into(),
            name(self.board.board),
            "--sensing".into(),
            name(self.sensing),
        ];
        if self.sign_map.follow_sign_map {
            words.push("--follow-sign-map".into());
        }
        if let Some(n) = self.teacher_runs {
            words.extend(["--teacher-runs".into(), n.to_string()]);
        }
        if let Some(path) = &self.protocol {
            words.extend(["--protocol".into(), absolute(path, "--protocol")?]);
        }
        if let Some(e) = self.explore {
            words.extend(["--explore".into(), e.to_string()]);
        }
        if let Some(path) = &self.model.model {
            words.extend(["--model".into(), absolute(path, "--model")?]);
        }
        shlex::try_join(words.iter().map(String::as_str))
            .map_err(|e| anyhow!("the settings cannot be written as one line: {e}"))
    }
}

/// `path` made absolute: the cells are played from wherever the scheduler starts them.
fn absolute(path: &Path, flag: &str) -> anyhow::Result<String> {
    let path = std::fs::canonicalize(path).with_context(|| format!("{flag} {}", path.display()))?;
    path.to_str()
        .map(str::to_string)
        .ok_or_else(|| anyhow!("{flag} {}: not a UTF-8 path", path.display()))
}

/// Writes every job of the table the flags describe to `path`, one line each.
pub(super) fn plan(args: &EvalArgs, path: &Path) -> anyhow::Result<ExitCode> {
    refuse_single_flags(args)?;
    if args.save_model.is_some() {
        bail!("--save-model is given to each `eval --cell`, not to --plan");
    }
    let seeds = args.seed_list()?;
    let (list, settings) = (seeds_text(&seeds), args.settings.line()?);
    let jobs = table::jobs(&seeds);
    // Refused now rather than by every cell.
    args.settings.options(
        jobs[0].scenario,
        jobs[0].controller,
        seeds[0],
        &Default::default(),
        false,
        None,
    )?;
    let mut text = String::new();
    for j in &jobs {
        text += &format!(
            "--scenario {} --controller {} --row-teacher {} --seed {} --table-seeds {list} \
             {settings}\n",
            j.scenario.name(),
            name(j.controller),
            name(j.taught),
            j.seed
        );
    }
    write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    println!(
        "wrote the table's {} cells to {}, one a line: play each with \
         `labyrinth eval --cell LINE --out DIR`, then pool them with \
         `labyrinth eval --merge DIR... --out OUT`",
        jobs.len(),
        path.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Plays one plan line; its result goes to `--out` for `--merge`.
pub(super) fn cell(args: &EvalArgs, line: &str) -> anyhow::Result<ExitCode> {
    let words =
        shlex::split(line).ok_or_else(|| anyhow!("--cell: a quote in the line does not close"))?;
    let cell = CellLine::try_parse_from(words).map_err(|e| {
        anyhow!(
            "--cell: not a line of a plan (`eval --table --plan FILE` writes them): {}",
            e.render().to_string().trim_start_matches("error: ")
        )
    })?;
    let seeds = parse_seeds(&cell.table_seeds).map_err(|e| anyhow!("--table-seeds: {e}"))?;
    if !seeds.contains(&cell.seed) {
        bail!(
            "--cell: seed {} is not one of the table's ({})",
            cell.seed,
            cell.table_seeds
        );
    }
    let job = TableJob {
        scenario: cell.scenario,
        taught: cell.row_teacher,
        controller: cell.controller,
        seed: cell.seed,
    };
    let s = &cell.settings;
    // The board the table identifies for this scenario and seed, identified alike.
    let board = table::bare_board(&find_level(job.scenario.level_name())?);
    let (model, identification) = s.estimator(&board, job.seed)?;
    println!(
        "{}, seed {}: {identification}",
        job.scenario.board_name(),
        job.seed
    );
    let options = s.options(
        job.scenario,
        job.controller,
        job.seed,
        &model,
        false,
        Some(job.taught),
    )?;
    let progress = bar(options.runs);
    progress.set_message(format!(
        "scenario {} {} seed {}",
        job.scenario.name(),
        job.controller,
        job.seed
    ));
    let played = table::play(&job, &options, &|done| progress.set_position(done as u64));
    progress.finish_and_clear();
    let played = played?;
    let result = CellResult {
        protocol: s.protocol()?.line(),
        learned_from: job
            .controller
            .mapping()
            .map(|_| table::learned_from(&options.traditional)),
        ..CellResult::new(job, &seeds, &s.line()?, &identification, &played)
    };
    let path = result.save(args.out())?;
    if let (Some(dir), Some(learner)) = (&args.save_model, &played.learner) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let model = dir.join(format!("model_{}.ron", job.stem(seeds.len() > 1)));
        learner.save(&model)?;
        println!("saved the learner to {}", model.display());
    }
    let m = played.summary();
    println!(
        "RMSOE runs {}-{}: {:.2} ({:.2}) mm, finished {}/{}; all {} runs {:.2} mm; wrote {}",
        m.first,
        m.last,
        m.mean_mm,
        m.sd_mm,
        m.finished,
        m.of,
        m.of,
        m.all_mean_mm,
        path.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Pools the cells in the `--merge` folders into the table in `--out`.
pub(super) fn merge(args: &EvalArgs) -> anyhow::Result<ExitCode> {
    let files = cells::cell_files(&args.merge)?;
    let merged = cells::merge(&files, args.partial)?;
    println!(
        "merged {} cells played with `{}`",
        files.len(),
        merged.settings
    );
    println!("{}", merged.protocol);
    for line in &merged.lines {
        println!("{line}");
    }
    write_and_print(&merged.table, args.out(), None)?;
    Ok(ExitCode::SUCCESS)
}
