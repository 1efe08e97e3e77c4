//! Drawn over the board with gizmos, in the plate's frame so they tilt with it: the desired
//! path, the planner's target point, and the ball's recent trail.

use std::collections::VecDeque;

use bevy::prelude::*;

use super::scene::{PlaceBoard, PlateInWorld};
use crate::planning::Planner;
use crate::signals::Target;
use crate::sim::SimBoard;

/// Loop ticks of trail kept (two seconds at 50 Hz).
const TRAIL_TICKS: usize = 100;

#[derive(Resource, Default)]
pub struct Trail(VecDeque<Vec2>);

/// Whether the overlay is drawn (`G` toggles it).
#[derive(Resource)]
pub struct ShowOverlay(pub bool);

pub fn plugin(app: &mut App) {
    app.init_resource::<Trail>()
        .insert_resource(ShowOverlay(true))
        .add_systems(FixedPostUpdate, extend_trail)
        .add_systems(Update, draw.after(PlaceBoard));
}

fn extend_trail(board: Res<SimBoard>, mut trail: ResMut<Trail>) {
    let p = board.0.ball().position;
    let p = Vec2::new(p[0] as f32, p[1] as f32);
    // A ball put back at the start breaks the trail.
    if trail.0.back().is_some_and(|last| last.distance(p) > 0.02) {
        trail.0.clear();
    }
    trail.0.push_back(p);
    while trail.0.len() > TRAIL_TICKS {
        trail.0.pop_front();
    }
}

fn draw(
    mut gizmos: Gizmos,
    keys: Res<ButtonInput<KeyCode>>,
    mut show: ResMut<ShowOverlay>,
    board: Res<SimBoard>,
    (target, trail, plate): (Res<Target>, Res<Trail>, Res<PlateInWorld>),
    planner: Option<Res<Planner>>,
) {
    if keys.just_pressed(KeyCode::KeyG) {
        show.0 = !show.0;
    }
    let plate = plate.0;
    if !show.0 {
        return;
    }
    let lift = 0.0015;
    let on_plate = |p: [f64; 2]| plate.transform_point(Vec3::new(p[0] as f32, p[1] as f32, lift));
    // The route the planner follows (the level's, moved away from holes).
    let path = match &planner {
        Some(planner) => planner.follower.path(),
        None => &board.0.level().path,
    };
    gizmos.linestrip(
        path.iter().map(|p| on_plate(*p)),
        Color::srgba(0.1, 0.9, 0.3, 0.8),
    );
    let up = plate.rotation * Vec3::Z;
    gizmos.sphere(
        Isometry3d::from_translation(on_plate(target.point) + up * 0.004),
        0.003,
        Color::srgb(0.95, 0.15, 0.1),
    );
    let n = trail.0.len().max(1) as f32;
    for (k, pair) in trail.0.iter().collect::<Vec<_>>().windows(2).enumerate() {
        let fade = (k as f32 + 1.0) / n;
        gizmos.line(
            on_plate([pair[0].x as f64, pair[0].y as f64]),
            on_plate([pair[1].x as f64, pair[1].y as f64]),
            Color::srgba(1.0, 0.55, 0.1, fade),
        );
    }
}
