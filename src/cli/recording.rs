//! What `train`, `eval` and `replay` share about recordings: the header of a new one, and
//! reading recordings to teach a learner from.

use std::path::{Path, PathBuf};

use labyrinth::LoopConfig;
use labyrinth::control::Learner;
use labyrinth::control::learner::HORIZON_TICKS;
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
    RecordingWriter::create(path, &header, force)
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
    let n = pretrain(learner, &recordings, HORIZON_TICKS);
    eprintln!(
        "pretrained on {n} transitions from {} recording(s)",
        recordings.len()
    );
    Ok(n)
}
