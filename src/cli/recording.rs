//! What `train`, `eval` and `play` share about learners and recordings: the learner the flags
//! ask for, the header of a new recording, and reading recordings to teach a learner from.

use std::path::{Path, PathBuf};

use labyrinth::LoopConfig;
use labyrinth::control::{Learner, LearnerConfig, Mapping, Signs};
use labyrinth::level::Level;
use labyrinth::record::{
    Header, Recording, RecordingWriter, check_compatible, level_hash, pretrain, read_recording,
};

/// A new recording of a session on `level`.
pub fn start(
    path: &Path,
    level: &Level,
    scenario: &str,
    sensing: &str,
    controller: &str,
    force: bool,
) -> anyhow::Result<RecordingWriter> {
    let header = Header::for_session(level, scenario, sensing, controller);
    Ok(RecordingWriter::create(path, &header, force)?)
}

/// Reads `paths` and teaches `learner` from them. A recording of another level or loop rate is
/// refused unless `force`; skipped rows are reported on stderr.
pub fn teach(
    learner: &mut Learner,
    paths: &[PathBuf],
    level: &Level,
    force: bool,
) -> anyhow::Result<usize> {
    let hash = level_hash(level);
    let loop_hz = LoopConfig::default().rate_hz;
    let mut recordings: Vec<Recording> = Vec::new();
    for path in paths {
        let rec = read_recording(path)?;
        for w in &rec.warnings {
            eprintln!("warning: {}: {w}", path.display());
        }
        if let Err(why) = check_compatible(&rec.header, &level.name, &hash, loop_hz) {
            if !force {
                anyhow::bail!(
                    "{}: not used for pretraining: {why} (--pretrain-force uses it anyway)",
                    path.display()
                );
            }
            eprintln!("warning: {}: used although {why}", path.display());
        }
        recordings.push(rec);
    }
    let horizon = learner.config.horizon_ticks;
    let n = pretrain(learner, &recordings, horizon);
    eprintln!(
        "pretrained on {n} transitions from {} recording(s)",
        recordings.len()
    );
    Ok(n)
}

/// The learner flags of `train` and `hardware` (`eval` has its own, with `--table` in mind).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct LearnerArgs {
    /// Start from a learner saved by `--save-model`.
    #[arg(long, value_name = "FILE")]
    pub load_model: Option<PathBuf>,
    /// Save the learner after the last run.
    #[arg(long, value_name = "FILE")]
    pub save_model: Option<PathBuf>,
    /// Teach the learner from these recordings first (demonstrations, earlier sessions).
    #[arg(long, value_name = "FILE", num_args = 1..)]
    pub pretrain: Vec<PathBuf>,
    /// Use recordings of another level or loop rate for pretraining.
    #[arg(long)]
    pub pretrain_force: bool,
}

impl LearnerArgs {
    /// The learner these flags ask for; a fresh one set up as `config`, following the map as
    /// `signs` says.
    pub fn learner(
        &self,
        mapping: Option<Mapping>,
        level: &Level,
        config: LearnerConfig,
        signs: Signs,
    ) -> anyhow::Result<Option<Learner>> {
        learner_from_flags(
            LearnerFlags {
                mapping,
                config,
                signs,
                load_model: self.load_model.as_deref(),
                save_model: self.save_model.is_some(),
                pretrain: &self.pretrain,
                pretrain_force: self.pretrain_force,
            },
            level,
        )
    }
}

/// The learner flags of `eval` (and, through `LearnerArgs`, of `train` and `hardware`).
pub struct LearnerFlags<'a> {
    /// The controller's mapping; `None` for the PID alone.
    pub mapping: Option<Mapping>,
    /// A fresh learner's set-up, and whether it follows the estimator's sign map (a loaded
    /// one keeps what it learned with).
    pub config: LearnerConfig,
    pub signs: Signs,
    pub load_model: Option<&'a Path>,
    pub save_model: bool,
    pub pretrain: &'a [PathBuf],
    pub pretrain_force: bool,
}

/// The learner a command starts with: none for the PID alone (flags that need a learner are
/// refused), else loaded or fresh, then taught from the `--pretrain` recordings.
pub fn learner_from_flags(flags: LearnerFlags, level: &Level) -> anyhow::Result<Option<Learner>> {
    let Some(mapping) = flags.mapping else {
        for (flag, given) in [
            ("--load-model", flags.load_model.is_some()),
            ("--save-model", flags.save_model),
            ("--pretrain", !flags.pretrain.is_empty()),
        ] {
            if given {
                anyhow::bail!("{flag} needs a learning controller (lwpr2 or lwpr4)");
            }
        }
        return Ok(None);
    };
    let mut learner = match flags.load_model {
        Some(path) => Learner::load(path, mapping)?,
        None => Learner::with_config(mapping, flags.config).with_signs(flags.signs),
    };
    if !flags.pretrain.is_empty() {
        teach(&mut learner, flags.pretrain, level, flags.pretrain_force)?;
    }
    Ok(Some(learner))
}

/// Records every tick of a headless session into `path` (at most `runs` runs).
pub fn record_session(
    app: &mut bevy::prelude::App,
    path: &Path,
    level: &Level,
    scenario: &str,
    controller: &str,
    force: bool,
    runs: usize,
) -> anyhow::Result<()> {
    let writer = start(path, level, scenario, "sim", controller, force)?;
    app.add_plugins(labyrinth::record::RecordPlugin::new(writer));
    app.world_mut()
        .resource_mut::<labyrinth::record::Recorder>()
        .max_runs = Some(runs as u32);
    Ok(())
}

/// Ends a headless session: closes its recording and saves the learner where asked.
pub fn end_session(app: &mut bevy::prelude::App, save_model: Option<&Path>) -> anyhow::Result<()> {
    if let Some(recorder) = app
        .world_mut()
        .remove_resource::<labyrinth::record::Recorder>()
    {
        let path = recorder.writer.path().to_path_buf();
        let rows = recorder.writer.finish()?;
        eprintln!("recorded {rows} ticks to {}", path.display());
    }
    if let Some(path) = save_model
        && let Some(learner) = &app
            .world()
            .resource::<labyrinth::learning::Learning>()
            .learner
    {
        learner.save(path)?;
        eprintln!("saved the learner to {}", path.display());
    }
    Ok(())
}
