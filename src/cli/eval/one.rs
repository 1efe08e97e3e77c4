//! `eval --scenario S --controller C` on one seed: its runs, the PID's level beside a
//! learner's, the figures, the learner saved.

use std::path::Path;

use labyrinth::control::{Policy, Signs};
use labyrinth::eval::plots::evaluation_figures;
use labyrinth::eval::{Evaluation, Scenario, evaluate};

use super::super::recording;
use super::super::train::Controller;
use super::{EvalArgs, bar, write_runs};

/// One evaluation on the board of `seed`, its runs and figures written to `out`.
pub(super) fn one_seed(
    args: &EvalArgs,
    scenario: Scenario,
    controller: Controller,
    seed: u64,
    out: &Path,
) -> anyhow::Result<Evaluation> {
    let level = scenario.level(seed)?;
    let (model, line) = args.settings.estimator(&level, seed)?;
    println!("{line}");
    let options = args.options(scenario, controller, seed, &model)?;
    let learner = recording::learner_from_flags(
        recording::LearnerFlags {
            mapping: controller.mapping(),
            config: options.protocol.learner,
            signs: options.signs,
            load_model: args.load_model.as_deref(),
            save_model: args.save_model.is_some(),
            pretrain: &args.pretrain,
            pretrain_force: args.pretrain_force,
        },
        &level,
    )?;
    let policy = args.settings.sign_map.policy(controller, learner)?;
    let record = match &args.record {
        Some(path) => Some(recording::start(
            path,
            &level,
            scenario.name(),
            &format!("{:?}", options.sensing).to_lowercase(),
            controller.name(),
            args.force,
        )?),
        None => None,
    };
    let progress = bar(options.runs);
    progress.set_message(format!("scenario {} {controller}", scenario.name()));
    // A learner's curve is drawn against the PID's level, played on the other core meanwhile.
    let (result, pid, follows) = std::thread::scope(|scope| {
        let pid = policy.learner().is_some().then(|| {
            let alone = Policy::Traditional(options.signs);
            scope.spawn(|| evaluate(scenario, alone, &options, None, &|_| {}))
        });
        let follows = policy.signs() == Signs::SignMap;
        let result = evaluate(scenario, policy, &options, record, &|done| {
            progress.set_position(done as u64)
        });
        let pid = pid.map(|h| h.join().expect("the PID's evaluation does not panic"));
        (result, pid, follows)
    });
    progress.finish_and_clear();
    let result = result?;
    let pid = pid.transpose()?.map(|p| p.summary());
    // A PID that does not finish has no level to draw.
    let pid_level = pid.filter(|p| !p.dnf()).map(|p| p.mean_mm);
    write_runs(&out.join("runs.csv"), &result)?;
    let follows = if follows {
        " following the sign map"
    } else {
        ""
    };
    let title = format!("scenario {}, {controller}{follows}", scenario.name());
    evaluation_figures(out, &title, &result, pid_level)?;
    if let (Some(path), Some(learner)) = (&args.save_model, &result.learner) {
        learner.save(path)?;
        println!("saved the learner to {}", path.display());
    }
    println!(
        "wrote runs.csv, learning_curve.png, trajectories.png to {}",
        out.display()
    );
    if let (Some(path), Some(rows)) = (&args.record, result.recorded_rows) {
        println!("recorded {rows} ticks to {}", path.display());
    }
    if let Some(e) = result.camera_error.as_ref().and_then(|log| log.summary()) {
        println!("{e}");
    }
    if let Some(p) = pid {
        println!(
            "PID over the same runs: {:.2} mm, finished {}/{}",
            p.mean_mm, p.finished, p.of
        );
    }
    let s = result.summary();
    println!(
        "RMSOE runs {}-{}: {:.2} ({:.2}) mm, finished {}/{}; all {} runs {:.2} mm",
        s.first, s.last, s.mean_mm, s.sd_mm, s.finished, s.of, s.of, s.all_mean_mm
    );
    Ok(result)
}
