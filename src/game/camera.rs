//! A camera that orbits the board (right mouse button or middle button drag), zooms (wheel),
//! and returns to the player's view (`C` or `Home`).

use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;

/// Where the camera looks from, around the board's centre.
#[derive(Component, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// About the vertical, radians; 0 is the player's side.
    pub yaw: f32,
    /// Above the board's plane, radians.
    pub pitch: f32,
    pub distance: f32,
}

impl Orbit {
    /// Standing at the board, looking down at it.
    pub const PLAYER: Orbit = Orbit {
        yaw: 0.0,
        pitch: 1.0,
        distance: 0.48,
    };

    fn transform(&self) -> Transform {
        let eye = Vec3::new(
            self.distance * self.pitch.cos() * self.yaw.sin(),
            self.distance * self.pitch.sin(),
            self.distance * self.pitch.cos() * self.yaw.cos(),
        );
        // Look a little toward the player so the panel at the right does not hide the board.
        Transform::from_translation(eye).looking_at(Vec3::new(0.04, 0.0, 0.0), Vec3::Y)
    }
}

pub fn plugin(app: &mut App) {
    app.add_systems(Startup, spawn_camera)
        .add_systems(Update, orbit);
}

fn spawn_camera(mut commands: Commands) {
    commands.spawn((
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: 0.75,
            near: 0.01,
            ..default()
        }),
        Orbit::PLAYER,
        Orbit::PLAYER.transform(),
    ));
}

fn orbit(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    over_ui: Res<super::panel::PointerOverUi>,
    mut cameras: Query<(&mut Orbit, &mut Transform)>,
) {
    for (mut orbit, mut transform) in &mut cameras {
        let before = *orbit;
        if keys.just_pressed(KeyCode::KeyC) || keys.just_pressed(KeyCode::Home) {
            *orbit = Orbit::PLAYER;
        }
        if buttons.pressed(MouseButton::Right) || buttons.pressed(MouseButton::Middle) {
            orbit.yaw -= motion.delta.x * 0.005;
            orbit.pitch = (orbit.pitch + motion.delta.y * 0.005).clamp(0.15, 1.55);
        }
        if !over_ui.0 && scroll.delta.y != 0.0 {
            orbit.distance = (orbit.distance * (1.0 - 0.1 * scroll.delta.y)).clamp(0.15, 2.0);
        }
        if *orbit != before {
            *transform = orbit.transform();
        }
    }
}
