//! Levels: the labyrinth's geometry and task, read from `levels/*.ron`.

pub mod format;
pub mod geometry;
mod imperfections;
mod load;
mod locate;
mod plugin;
pub mod validate;
pub mod walls;

pub use format::{
    Bump, Effect, Goal, Hole, Level, Perturbation, Region, ServoAxis, Unevenness, Vec2, Wall, Wave,
    perturbed,
};
pub use imperfections::Imperfections;
pub use load::{LevelError, Location, Problem, level_files, load_level, parse_level};
pub use plugin::{ActiveLevel, LevelAsset, LevelPlugin};
pub use validate::validate;
pub use walls::{BALL_RADIUS_M, WallMap};

use std::path::PathBuf;
use std::sync::OnceLock;

/// The folder the command line chose (`--levels-dir`), for every lookup by name.
static CHOSEN_DIR: OnceLock<PathBuf> = OnceLock::new();

/// Makes `dir` the levels folder for the rest of the process (the first choice holds).
pub fn choose_levels_dir(dir: PathBuf) {
    let _ = CHOSEN_DIR.set(dir);
}

/// The folder that holds the level files: the one chosen with [`choose_levels_dir`], else
/// `$LABYRINTH_LEVELS`, else `./levels` when it exists, else the `levels/` this binary was
/// built with.
pub fn default_levels_dir() -> PathBuf {
    if let Some(dir) = CHOSEN_DIR.get() {
        return dir.clone();
    }
    if let Some(dir) = std::env::var_os("LABYRINTH_LEVELS") {
        return PathBuf::from(dir);
    }
    let local = PathBuf::from("levels");
    if local.is_dir() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("levels")
}

/// Finds a level by name (`brio-easy`) in the levels folder, or loads it as a path.
pub fn find_level(name_or_path: &str) -> Result<Level, LevelError> {
    let as_path = PathBuf::from(name_or_path);
    if as_path.extension().is_some_and(|e| e == "ron") || as_path.is_file() {
        return load_level(&as_path);
    }
    load_level(&default_levels_dir().join(format!("{name_or_path}.ron")))
}
