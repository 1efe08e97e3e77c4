//! Race mode in the window, as `labyrinth race` plays it headless: the planner's top speed
//! rises after a finished run and falls after a failed one, the best time is on the panel, and
//! the best run rides along as a see-through ghost ball.

use bevy::prelude::*;

use super::scene::{self, Plate};
use crate::planning::{Planner, Race, TopSpeed};
use crate::runs::{RunLog, RunProtocol};
use crate::schedule::LoopConfig;
use crate::schedule::LoopSystems;
use crate::sim::SimBoard;

/// Whether the session races, and how the race stands.
#[derive(Resource)]
pub struct RaceMode {
    pub on: bool,
    pub race: Race,
    /// Runs of the log already counted.
    seen: usize,
    /// The level the race is on (a new level starts a new race).
    level: String,
    /// The planner's top speed before the race, restored when it ends.
    speed_before: f64,
}

impl RaceMode {
    fn off() -> RaceMode {
        RaceMode {
            on: false,
            race: Race::new(TopSpeed::starting_at(0.06)),
            seen: 0,
            level: String::new(),
            speed_before: 0.06,
        }
    }
}

/// Starts (from the planner's current top speed) or ends a race.
pub fn set_race(on: bool, mode: &mut RaceMode, planner: &mut Planner, log: &RunLog) {
    if on == mode.on {
        return;
    }
    let speed = &mut planner.follower.config.speed;
    if on {
        mode.speed_before = *speed;
        mode.race = Race::new(TopSpeed::starting_at(*speed));
        mode.seen = log.runs.len();
    } else {
        *speed = mode.speed_before;
    }
    mode.on = on;
}

/// The ghost ball of the best run.
#[derive(Component)]
struct Ghost;

/// Race mode, off until the panel (or `play --race`) starts it.
pub fn plugin(app: &mut App) {
    app.insert_resource(RaceMode::off())
        .add_systems(FixedUpdate, follow_runs.in_set(LoopSystems::Record))
        .add_systems(
            Update,
            (spawn_ghost, show_ghost).chain().after(scene::PlaceBoard),
        );
}

/// Starts the session racing.
pub fn start_racing(app: &mut App) {
    app.add_systems(
        Startup,
        |mut mode: ResMut<RaceMode>, mut planner: ResMut<Planner>, log: Res<RunLog>| {
            set_race(true, &mut mode, &mut planner, &log);
        },
    );
}

fn follow_runs(
    log: Res<RunLog>,
    board: Res<SimBoard>,
    config: Res<LoopConfig>,
    mut mode: ResMut<RaceMode>,
    mut planner: ResMut<Planner>,
) {
    let mode = &mut *mode;
    let level = &board.0.level().name;
    // A level switch clears the log: the race starts again there.
    if mode.level != *level || log.runs.len() < mode.seen {
        mode.level.clone_from(level);
        mode.seen = log.runs.len();
        mode.race = Race::new(TopSpeed::starting_at(planner.follower.config.speed));
    }
    for run in &log.runs[mode.seen..] {
        if mode.on {
            planner.follower.config.speed = mode.race.after_run(
                run.score.outcome.into(),
                run.score.duration_s,
                run.direction,
                &run.truth,
                config.period_s(),
            );
        }
    }
    mode.seen = log.runs.len();
}

/// The ghost, spawned with the plate (and gone with it when the level changes).
fn spawn_ghost(
    mut commands: Commands,
    board: Res<SimBoard>,
    plate: Query<Entity, With<Plate>>,
    ghost: Query<(), With<Ghost>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    if !ghost.is_empty() {
        return;
    }
    if let Ok(plate) = plate.single() {
        let radius = board.0.config().ball_radius as f32;
        commands.entity(plate).with_child((
            Ghost,
            Mesh3d(meshes.add(Sphere::new(radius).mesh().uv(32, 16))),
            // Light and see-through, unlit: a see-through steel ball (metal shows mostly what it
            // reflects) all but vanishes on the wood.
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: Color::srgba(0.55, 0.8, 1.0, 0.6),
                unlit: true,
                alpha_mode: AlphaMode::Blend,
                ..default()
            })),
            Transform::default(),
            Visibility::Hidden,
        ));
    }
}

/// The ghost where the best run's ball was as long into its run as this run is.
fn show_ghost(
    mode: Res<RaceMode>,
    protocol: Res<RunProtocol>,
    planner: Res<Planner>,
    board: Res<SimBoard>,
    mut ghost: Query<(&mut Transform, &mut Visibility), With<Ghost>>,
) {
    let Ok((mut transform, mut visibility)) = ghost.single_mut() else {
        return;
    };
    let at = mode
        .race
        .best
        .as_ref()
        .filter(|b| mode.on && b.direction == planner.direction)
        .and_then(|b| b.position_at(protocol.elapsed_s()));
    *visibility = match at {
        Some(p) => {
            let radius = board.0.config().ball_radius as f32;
            transform.translation = Vec3::new(p[0], p[1], radius);
            Visibility::Inherited
        }
        None => Visibility::Hidden,
    };
}
