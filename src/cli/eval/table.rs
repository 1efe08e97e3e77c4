//! `eval --table`: every scenario × controller over the seeds, on all cores, pooled into the
//! paper's table and `table.csv`.

use std::fmt::Write as _;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, bail};
use labyrinth::control::Learner;
use labyrinth::eval::{EvalOptions, Evaluation, Scenario, evaluate, pooled};
use labyrinth::level::{Level, find_level};
use labyrinth::vision::CameraErrorLog;

use super::super::train::Controller;
use super::{EvalArgs, bar, cell, write_runs};

pub(super) fn table(args: &EvalArgs) -> anyhow::Result<ExitCode> {
    for (flag, given) in [
        ("--load-model", args.load_model.is_some()),
        ("--pretrain", !args.pretrain.is_empty()),
        ("--record", args.record.is_some()),
        ("--follow-sign-map", args.sign_map.follow_sign_map),
    ] {
        if given {
            bail!("{flag} is for one scenario and controller, not --table");
        }
    }
    let seeds = args.seed_list()?;
    let controllers = [
        Controller::Pid,
        Controller::Lqr,
        Controller::Lwpr2,
        Controller::Lwpr4,
    ];
    // One identification per board and seed, on all cores: levels that differ only in their
    // perturbations (and name) are one board, identified without its perturbations anyway.
    let board_of = |level: &Level| Level {
        name: String::new(),
        description: String::new(),
        perturbations: Vec::new(),
        ..level.clone()
    };
    let mut boards: Vec<Level> = Vec::new();
    let mut board_index = Vec::new();
    for s in Scenario::ALL {
        let board = board_of(&find_level(s.level_name())?);
        let k = match boards.iter().position(|b| *b == board) {
            Some(k) => k,
            None => {
                boards.push(board);
                boards.len() - 1
            }
        };
        board_index.push(k);
    }
    let pairs: Vec<(usize, u64)> = (0..boards.len())
        .flat_map(|b| seeds.iter().map(move |s| (b, *s)))
        .collect();
    let identified = in_parallel(pairs.len(), |k| {
        let (board, seed) = pairs[k];
        args.model
            .estimator(&args.board, &boards[board], seed, args.sensing)
    })?;
    let model_of = |s: Scenario, seed: u64| {
        let board = board_index[Scenario::ALL.iter().position(|x| *x == s).expect("listed")];
        let k = pairs
            .iter()
            .position(|p| *p == (board, seed))
            .expect("identified above");
        &identified[k]
    };
    for s in Scenario::ALL {
        for &seed in &seeds {
            println!("{}, seed {seed}: {}", s.level_name(), model_of(s, seed).1);
        }
    }
    let model_of = |s: Scenario, seed: u64| &model_of(s, seed).0;
    let mut jobs: Vec<(Scenario, Controller, u64)> = Vec::new();
    for s in Scenario::ALL {
        for c in controllers {
            for seed in &seeds {
                jobs.push((s, c, *seed));
            }
        }
    }
    let options: Vec<EvalOptions> = jobs
        .iter()
        .map(|(s, c, seed)| args.options(*s, *c, *seed, model_of(*s, *seed)))
        .collect::<anyhow::Result<_>>()?;
    let done: Vec<AtomicUsize> = jobs.iter().map(|_| AtomicUsize::new(0)).collect();
    let progress = bar(args.runs * jobs.len());
    progress.set_message("table");
    let results = in_parallel(jobs.len(), |k| {
        let (s, c, _) = jobs[k];
        let options = &options[k];
        let learner = c.mapping().map(Learner::new);
        evaluate(s, learner, options, None, &|n| {
            done[k].store(n, Ordering::Relaxed);
            let total: usize = done.iter().map(|d| d.load(Ordering::Relaxed)).sum();
            progress.set_position(total as u64);
        })
    });
    progress.finish_and_clear();
    let results = results?;
    if let Some(dir) = &args.save_model {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let several = seeds.len() > 1;
    let mut csv = String::from("scenario,controller,seed,rmsoe_mean_mm,rmsoe_sd_mm,finished,of\n");
    println!("| scenario | PID | LQR | LWPR-2 | LWPR-4 |\n|---|---|---|---|---|");
    for s in Scenario::ALL {
        let mut cells = Vec::new();
        for c in controllers {
            let mine: Vec<&Evaluation> = jobs
                .iter()
                .zip(&results)
                .filter(|((js, jc, _), _)| *js == s && *jc == c)
                .map(|(_, r)| r)
                .collect();
            cells.push(cell(&pooled(&mine)));
            for ((_, _, seed), r) in jobs
                .iter()
                .zip(&results)
                .filter(|((js, jc, _), _)| *js == s && *jc == c)
            {
                let stem = if several {
                    format!("{}_{c:?}_seed{seed}", s.name()).to_lowercase()
                } else {
                    format!("{}_{c:?}", s.name()).to_lowercase()
                };
                write_runs(&args.out.join(format!("runs_{stem}.csv")), r)?;
                if let (Some(dir), Some(learner)) = (&args.save_model, &r.learner) {
                    learner.save(&dir.join(format!("model_{stem}.ron")))?;
                }
                let m = r.summary();
                writeln!(
                    csv,
                    "{},{c:?},{seed},{:.3},{:.3},{},{}",
                    s.name(),
                    m.mean_mm,
                    m.sd_mm,
                    m.finished,
                    m.of
                )?;
            }
        }
        println!("| {} | {} |", s.name(), cells.join(" | "));
    }
    labyrinth::ron_file::write_atomic(&args.out.join("table.csv"), csv.as_bytes())
        .with_context(|| format!("writing {}", args.out.join("table.csv").display()))?;
    camera_errors(&args.out, &jobs, &results)?;
    Ok(ExitCode::SUCCESS)
}

/// With vision sensing, each cell's camera error against the ball the camera drew in
/// `DIR/camera_error.csv`, and all cells pooled on one line, so that the sensor the table was
/// measured through can be checked as `eval --scenario` checks it.
fn camera_errors(
    out: &std::path::Path,
    jobs: &[(Scenario, Controller, u64)],
    results: &[Evaluation],
) -> anyhow::Result<()> {
    let mut csv = String::from(
        "scenario,controller,seed,frames,detected,false,bias_x_mm,bias_y_mm,sd_x_mm,sd_y_mm,\
         rms_x_mm,rms_y_mm\n",
    );
    let mut all = CameraErrorLog::default();
    let mut cells = 0;
    for ((s, c, seed), r) in jobs.iter().zip(results) {
        let Some(log) = &r.camera_error else { continue };
        all.merge(log);
        cells += 1;
        let (frames, detected, outliers, [bx, by], [sx, sy], [rx, ry]) = match log.summary() {
            Some(e) => (
                e.frames, e.detected, e.outliers, e.bias_mm, e.sd_mm, e.rms_mm,
            ),
            None => (0, 0, 0, [f64::NAN; 2], [f64::NAN; 2], [f64::NAN; 2]),
        };
        writeln!(
            csv,
            "{},{c:?},{seed},{frames},{detected},{outliers},{bx:.4},{by:.4},{sx:.4},{sy:.4},\
             {rx:.4},{ry:.4}",
            s.name()
        )?;
    }
    if cells == 0 {
        return Ok(());
    }
    let path = out.join("camera_error.csv");
    labyrinth::ron_file::write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    match all.summary() {
        Some(e) => println!("{cells} cells pooled: {e}; each in {}", path.display()),
        None => println!(
            "{cells} cells: the camera detected no ball; see {}",
            path.display()
        ),
    }
    Ok(())
}

/// Runs `job(0..n)` on all cores; the results in order, or the first error.
fn in_parallel<T: Send>(
    n: usize,
    job: impl Fn(usize) -> anyhow::Result<T> + Sync,
) -> anyhow::Result<Vec<T>> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(n.max(1));
    let next = AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<anyhow::Result<T>>>> =
        std::sync::Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= n {
                        break;
                    }
                    let r = job(k);
                    results.lock().expect("no worker panicked")[k] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}
