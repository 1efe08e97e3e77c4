//! `labyrinth levels` and `labyrinth levels check`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};
use labyrinth::level::{LevelError, level_files, load_level};

#[derive(Args, Debug, Default)]
pub struct LevelsArgs {
    #[command(subcommand)]
    pub action: Option<LevelsAction>,
}

#[derive(Subcommand, Debug)]
pub enum LevelsAction {
    /// Validate level files (all in the levels folder when none are named).
    /// Exits 0 when all are valid, 1 otherwise, printing one line per problem.
    Check { files: Vec<PathBuf> },
}

pub fn run(args: LevelsArgs, dir: &Path) -> anyhow::Result<ExitCode> {
    match args.action {
        None => list(dir),
        Some(LevelsAction::Check { files }) => check(files, dir),
    }
}

fn list(dir: &Path) -> anyhow::Result<ExitCode> {
    let files = level_files(dir).with_context(|| format!("cannot list {}", dir.display()))?;
    let mut code = ExitCode::SUCCESS;
    for file in files {
        let stem = file.file_stem().unwrap_or_default().to_string_lossy();
        match load_level(&file) {
            Ok(level) => println!("{stem:<18} {}", level.summary()),
            Err(e) => {
                println!(
                    "{stem:<18} INVALID (run `labyrinth levels check {}`)",
                    file.display()
                );
                log_problems(&e);
                code = ExitCode::FAILURE;
            }
        }
    }
    Ok(code)
}

fn check(files: Vec<PathBuf>, dir: &Path) -> anyhow::Result<ExitCode> {
    let files = if files.is_empty() {
        level_files(dir).with_context(|| format!("cannot list {}", dir.display()))?
    } else {
        files
    };
    let mut bad = 0;
    for file in &files {
        match load_level(file) {
            Ok(_) => {}
            Err(e) => {
                bad += 1;
                println!("{e}");
            }
        }
    }
    if bad == 0 {
        println!("{} level file(s) valid", files.len());
        Ok(ExitCode::SUCCESS)
    } else {
        println!("{bad} of {} level file(s) invalid", files.len());
        Ok(ExitCode::FAILURE)
    }
}

fn log_problems(e: &LevelError) {
    for line in e.to_string().lines() {
        eprintln!("  {line}");
    }
}
