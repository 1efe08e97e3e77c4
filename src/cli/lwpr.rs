//! `labyrinth lwpr train` and `labyrinth lwpr predict`: LWPR on your own CSV data.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use labyrinth::learning::lwpr::tasks::SplitMix64;
use labyrinth::learning::lwpr::{Lwpr, Params};
use labyrinth::table::read_table;

#[derive(Args, Debug)]
pub struct LwprArgs {
    #[command(subcommand)]
    pub action: LwprAction,
}

#[derive(Subcommand, Debug)]
pub enum LwprAction {
    /// Train a model on a CSV file: N input columns, then the output columns (header optional).
    Train {
        #[arg(long, value_name = "FILE.csv")]
        data: PathBuf,
        /// Number of input columns; the remaining columns are outputs.
        #[arg(long, value_name = "N")]
        inputs: usize,
        /// Passes over the data.
        #[arg(long, default_value_t = 10)]
        epochs: usize,
        /// Shuffle the rows anew each epoch with this seed (default: file order).
        #[arg(long, value_name = "S")]
        shuffle_seed: Option<u64>,
        /// Set a parameter by its reference name, e.g. --set init_D=25 --set meta=1
        /// (init_D, init_alpha, w_gen, w_prune, diag_only, meta, meta_rate, penalty,
        /// init_lambda, final_lambda, tau_lambda, init_S2, add_threshold, update_D, norm_in,
        /// norm_out, kernel). Vectors are comma-separated.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Where to write the model.
        #[arg(long, value_name = "MODEL")]
        save: PathBuf,
        /// Overwrite MODEL if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Predict every row of a CSV file (its first N columns are the inputs); prints one line
    /// per row. When the rows also hold the outputs, the nMSE goes to stderr.
    Predict {
        #[arg(long, value_name = "MODEL")]
        model: PathBuf,
        #[arg(long, value_name = "FILE.csv")]
        data: PathBuf,
        /// Activation below which a receptive field is ignored.
        #[arg(long, default_value_t = 0.001)]
        cutoff: f64,
        /// Also print a confidence bound after each prediction.
        #[arg(long)]
        conf: bool,
    },
}

pub fn run(args: LwprArgs) -> anyhow::Result<ExitCode> {
    match args.action {
        LwprAction::Train {
            data,
            inputs,
            epochs,
            shuffle_seed,
            set,
            save,
            force,
        } => train(data, inputs, epochs, shuffle_seed, set, save, force),
        LwprAction::Predict {
            model,
            data,
            cutoff,
            conf,
        } => predict(model, data, cutoff, conf),
    }
}

fn train(
    data: PathBuf,
    inputs: usize,
    epochs: usize,
    shuffle_seed: Option<u64>,
    set: Vec<String>,
    save: PathBuf,
    force: bool,
) -> anyhow::Result<ExitCode> {
    if save.exists() && !force {
        bail!("{} exists; pass --force to overwrite it", save.display());
    }
    let table = read_table(&data)?;
    let width = table.width();
    if inputs == 0 || inputs >= width {
        bail!(
            "{}: {width} columns cannot hold {inputs} inputs and at least one output",
            data.display()
        );
    }
    let mut params = Params::new(inputs, width - inputs);
    for item in &set {
        let (key, value) = item
            .split_once('=')
            .with_context(|| format!("--set {item}: expected KEY=VALUE"))?;
        params
            .set(key.trim(), value)
            .with_context(|| format!("--set {item}"))?;
    }
    let mut model = Lwpr::with_params(params)?;
    let mut rng = shuffle_seed.map(SplitMix64::new);
    let n = table.rows.len();
    for _ in 0..epochs {
        let order: Vec<usize> = match rng.as_mut() {
            Some(r) => r.permutation(n),
            None => (0..n).collect(),
        };
        for i in order {
            let row = &table.rows[i];
            model.update(&row[..inputs], &row[inputs..])?;
        }
    }
    let nmse = nmse(&model, &table.rows, inputs, 0.001)?;
    model.save(&save)?;
    for (k, v) in nmse.iter().enumerate() {
        println!(
            "output {k}: training nMSE {v:.6}, {} receptive fields",
            model.num_rfs()[k]
        );
    }
    println!("saved {} ({} updates)", save.display(), model.n_data());
    Ok(ExitCode::SUCCESS)
}

fn predict(model: PathBuf, data: PathBuf, cutoff: f64, conf: bool) -> anyhow::Result<ExitCode> {
    let model = Lwpr::load(&model)?;
    let table = read_table(&data)?;
    let (n_in, n_out) = (model.n_in(), model.n_out());
    let width = table.width();
    if width != n_in && width != n_in + n_out {
        bail!(
            "{}: rows have {width} columns; the model takes {n_in} inputs (optionally followed by {n_out} outputs)",
            data.display()
        );
    }
    for row in &table.rows {
        let p = model.predict_conf(&row[..n_in], cutoff)?;
        let mut fields: Vec<String> = p.y.iter().map(|v| v.to_string()).collect();
        if conf {
            fields.extend(p.conf.iter().map(|v| v.to_string()));
        }
        println!("{}", fields.join(","));
    }
    if width == n_in + n_out {
        for (k, v) in nmse(&model, &table.rows, n_in, cutoff)?.iter().enumerate() {
            eprintln!("output {k}: nMSE {v:.6}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Mean squared error over the variance of the targets, per output.
fn nmse(model: &Lwpr, rows: &[Vec<f64>], n_in: usize, cutoff: f64) -> anyhow::Result<Vec<f64>> {
    let n_out = model.n_out();
    let (mut se, mut sum, mut sum2) = (vec![0.0; n_out], vec![0.0; n_out], vec![0.0; n_out]);
    for row in rows {
        let y = model.predict(&row[..n_in], cutoff)?;
        for k in 0..n_out {
            let t = row[n_in + k];
            se[k] += (y[k] - t) * (y[k] - t);
            sum[k] += t;
            sum2[k] += t * t;
        }
    }
    let n = rows.len() as f64;
    Ok((0..n_out)
        .map(|k| {
            let var = sum2[k] / n - (sum[k] / n).powi(2);
            if var > 0.0 {
                se[k] / n / var
            } else {
                se[k] / n
            }
        })
        .collect())
}
