//! `labyrinth sysid`: identify the estimator's model from an excitation run of the simulated
//! board, or from a recording of the real one.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use labyrinth::estimation::{AxisLog, AxisModel, SysidLog, estimator_from, identify_both};
use labyrinth::level::find_level;
use labyrinth::sim::excitation::excitation_run;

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
    /// Ticks between a position and its measurement in the data (default: 1 for files; the
    /// simulated board's camera's for an excitation run).
    #[arg(long)]
    latency: Option<usize>,
    /// Where to write the identified model (the estimator reads it with --model).
    #[arg(long, value_name = "FILE", default_value = "estimator.ron")]
    out: PathBuf,
    /// Overwrite the output file.
    #[arg(long)]
    force: bool,
}

pub fn run(args: SysidArgs) -> anyhow::Result<ExitCode> {
    if args.out.exists() && !args.force {
        bail!(
            "{} exists; pass --force to overwrite it",
            args.out.display()
        );
    }
    let level = find_level(&args.level)?;
    let truth = args.board.sim(args.seed, &level);
    let file_latency = args.latency.unwrap_or(1);
    let (log, from_sim) = match (&args.csv, &args.recording) {
        (Some(path), _) => (read_csv(path, file_latency)?, false),
        (None, Some(path)) => (read_session(path, file_latency)?, false),
        (None, None) => {
            let mut sensing = args.board.sensing(args.seed);
            if let Some(latency) = args.latency {
                sensing.latency_ticks = latency;
            }
            (
                excitation_run(
                    &level,
                    truth.clone(),
                    sensing,
                    50.0,
                    args.seconds,
                    args.seed,
                )
                .context("excitation run")?,
                true,
            )
        }
    };
    let (outer, inner) = identify_both(&log)?;
    let servo = truth.servo;
    println!(
        "{} ticks at {:.0} Hz, latency {} ticks",
        log.outer.u.len(),
        1.0 / log.period_s,
        log.latency_ticks
    );
    println!(
        "{:<22} {:>10} {:>10} {:>10} {:>8} {:>8}",
        "parameter", "true", "outer", "inner", "err out", "err in"
    );
    let tau = |m: &AxisModel| m.a / m.bk;
    let rows: [(&str, f64, f64, f64); 6] = [
        (
            "servo lag a/bK (s)",
            servo.a / (servo.b * servo.k),
            tau(&outer.model),
            tau(&inner.model),
        ),
        ("a (1/s)", servo.a, outer.model.a, inner.model.a),
        (
            "bK (1/s²)",
            servo.b * servo.k,
            outer.model.bk,
            inner.model.bk,
        ),
        ("K₂", servo.k2, outer.model.k2, inner.model.k2),
        (
            "backlash (rad)",
            truth.imperfections.backlash_rad,
            outer.model.backlash_rad,
            inner.model.backlash_rad,
        ),
        ("d (1/s)", 0.0, outer.model.d, inner.model.d),
    ];
    for (name, t, o, i) in rows {
        if from_sim && t != 0.0 {
            println!(
                "{name:<22} {t:>10.4} {o:>10.4} {i:>10.4} {:>7.1}% {:>7.1}%",
                100.0 * (o - t) / t,
                100.0 * (i - t) / t
            );
        } else if from_sim {
            println!(
                "{name:<22} {t:>10.4} {o:>10.4} {i:>10.4} {:>8} {:>8}",
                "(abs)", "(abs)"
            );
        } else {
            println!("{name:<22} {:>10} {o:>10.4} {i:>10.4}", "-");
        }
    }
    // The delay has no single true value on the realistic board (pulse phase, exposure).
    println!(
        "{:<22} {:>10} {:>10.4} {:>10.4}",
        "input delay (s)", "-", outer.model.input_delay_s, inner.model.input_delay_s
    );
    println!(
        "{:<22} {:>10.4} {:>10.4} {:>10.4}   (5/7·g, fixed by physics)",
        "c (m/s² per rad)", outer.model.c, outer.model.c, inner.model.c
    );
    println!(
        "(d is viscous damping; the simulated board has none, only Coulomb rolling resistance, which d absorbs)"
    );
    println!(
        "RMS one-step prediction error: outer {:.3} mm, inner {:.3} mm",
        outer.rms_prediction_error * 1e3,
        inner.rms_prediction_error * 1e3
    );
    let model = estimator_from(&outer, &inner, log.latency_ticks);
    labyrinth::ron_file::write_atomic(&args.out, model.to_ron().as_bytes())
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// A session recording as identification data: each tick's command and measured position.
fn read_session(path: &Path, latency: usize) -> anyhow::Result<SysidLog> {
    let rec = labyrinth::record::read_recording(path)?;
    for w in &rec.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    if rec.records.len() < 2 || rec.header.loop_hz <= 0.0 {
        bail!("{}: too few ticks to identify from", path.display());
    }
    let mut log = SysidLog {
        period_s: 1.0 / rec.header.loop_hz,
        latency_ticks: latency,
        outer: AxisLog::default(),
        inner: AxisLog::default(),
    };
    for r in &rec.records {
        for (i, axis) in [&mut log.outer, &mut log.inner].into_iter().enumerate() {
            axis.u.push(if r.u[i].is_finite() { r.u[i] } else { 0.0 });
            axis.y
                .push(r.measured.map(|m| m[i]).filter(|v| v.is_finite()));
        }
    }
    Ok(log)
}

fn read_csv(path: &Path, latency: usize) -> anyhow::Result<SysidLog> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut log = SysidLog {
        period_s: 0.0,
        latency_ticks: latency,
        outer: AxisLog::default(),
        inner: AxisLog::default(),
    };
    let mut times = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if line.trim().is_empty()
            || line.starts_with('#')
            || (i == 0 && fields[0].parse::<f64>().is_err())
        {
            continue;
        }
        if fields.len() != 5 {
            bail!(
                "{}:{}: expected 5 columns (t,u_outer,u_inner,y_outer,y_inner), got {}",
                path.display(),
                i + 1,
                fields.len()
            );
        }
        let number = |k: usize| -> anyhow::Result<f64> {
            fields[k]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| {
                    format!(
                        "{}:{}: column {}: {:?} is not a finite number",
                        path.display(),
                        i + 1,
                        k + 1,
                        fields[k]
                    )
                })
        };
        let optional = |k: usize| -> anyhow::Result<Option<f64>> {
            if fields[k].is_empty() {
                Ok(None)
            } else {
                number(k).map(Some)
            }
        };
        times.push(number(0)?);
        log.outer.u.push(number(1)?);
        log.inner.u.push(number(2)?);
        log.outer.y.push(optional(3)?);
        log.inner.y.push(optional(4)?);
    }
    if times.len() < 2 {
        bail!("{}: no data rows", path.display());
    }
    log.period_s = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    if log.period_s <= 0.0 {
        bail!("{}: time must increase", path.display());
    }
    Ok(log)
}
