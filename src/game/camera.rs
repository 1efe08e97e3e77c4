//! A camera that orbits the board (right mouse button or middle button drag), zooms (wheel),
//! and returns to the player's view (`C` or `Home`). It draws into the part of the window the
//! panels leave, and stands back just far enough to show the whole board there.

use bevy::camera::visibility::RenderLayers;
use bevy::camera::{CameraOutputMode, Viewport};
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::render::render_resource::BlendState;
use bevy::window::PrimaryWindow;
use bevy_egui::{EguiGlobalSettings, PrimaryEguiContext};

use crate::sim::SimBoard;

/// Where the camera looks from, around the board's centre.
#[derive(Component, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// About the vertical, radians; 0 is the player's side.
    pub yaw: f32,
    /// Above the board's plane, radians.
    pub pitch: f32,
    /// Distance relative to the one that just frames the board (1: the board fills the view).
    pub zoom: f32,
}

impl Orbit {
    /// Standing at the board, looking down at it.
    pub const PLAYER: Orbit = Orbit {
        yaw: 0.0,
        pitch: 1.0,
        zoom: 1.0,
    };

    fn eye_direction(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    fn transform(&self, distance: f32) -> Transform {
        Transform::from_translation(self.eye_direction() * distance).looking_at(Vec3::ZERO, Vec3::Y)
    }
}

/// Vertical field of view of the camera, radians.
const FOV: f32 = 0.75;
/// Share of the view (in normalised device coordinates) the board may fill.
const FILL: f32 = 0.94;

/// The part of the primary window the 3D view may use, in logical pixels; the panels set it
/// each frame (`None`: the whole window).
#[derive(Resource, Default, Debug, Clone, Copy, PartialEq)]
pub struct ViewArea(pub Option<Rect>);

pub fn plugin(app: &mut App) {
    // The panels get a camera of their own, over the whole window; the 3D camera's viewport is
    // then only the part they leave.
    app.world_mut()
        .resource_mut::<EguiGlobalSettings>()
        .auto_create_primary_context = false;
    app.init_resource::<ViewArea>()
        .add_systems(Startup, spawn_camera)
        .add_systems(Update, (orbit, frame_board).chain());
}

/// The distance from the centre at which every one of `corners` is inside the view, for a
/// camera looking at the centre from `direction` with vertical field of view `fov` and
/// `aspect` = width / height.
pub fn framing_distance(corners: &[Vec3], direction: Vec3, fov: f32, aspect: f32) -> f32 {
    let inside = |distance: f32| {
        let view = Transform::from_translation(direction * distance)
            .looking_at(Vec3::ZERO, Vec3::Y)
            .to_matrix()
            .inverse();
        let projection = Mat4::perspective_rh(fov, aspect, 0.01, 100.0);
        corners.iter().all(|&c| {
            let v = view.transform_point3(c);
            let p = projection.project_point3(v);
            v.z < 0.0 && p.x.abs() <= FILL && p.y.abs() <= FILL
        })
    };
    let (mut near, mut far) = (0.02f32, 20.0f32);
    if !inside(far) {
        return far;
    }
    for _ in 0..40 {
        let mid = 0.5 * (near + far);
        if inside(mid) {
            far = mid;
        } else {
            near = mid;
        }
    }
    far
}

fn spawn_camera(mut commands: Commands) {
    commands.spawn((
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: FOV,
            near: 0.01,
            ..default()
        }),
        Orbit::PLAYER,
        Orbit::PLAYER.transform(0.5),
    ));
    commands.spawn((
        PrimaryEguiContext,
        Camera2d,
        RenderLayers::none(),
        Camera {
            order: 1,
            output_mode: CameraOutputMode::Write {
                blend_state: Some(BlendState::ALPHA_BLENDING),
                clear_color: ClearColorConfig::None,
            },
            clear_color: ClearColorConfig::Custom(Color::NONE),
            ..default()
        },
    ));
}

fn orbit(
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    over_ui: Res<super::panel::PointerOverUi>,
    mut cameras: Query<&mut Orbit>,
) {
    for mut orbit in &mut cameras {
        if keys.just_pressed(KeyCode::KeyC) || keys.just_pressed(KeyCode::Home) {
            *orbit = Orbit::PLAYER;
        }
        if buttons.pressed(MouseButton::Right) || buttons.pressed(MouseButton::Middle) {
            orbit.yaw -= motion.delta.x * 0.005;
            orbit.pitch = (orbit.pitch + motion.delta.y * 0.005).clamp(0.15, 1.55);
        }
        if !over_ui.0 && scroll.delta.y != 0.0 {
            orbit.zoom = (orbit.zoom * (1.0 - 0.1 * scroll.delta.y)).clamp(0.3, 4.0);
        }
    }
}

/// Puts the camera's viewport where the panels leave room and frames the board in it.
fn frame_board(
    area: Res<ViewArea>,
    board: Res<SimBoard>,
    windows: Query<&Window, With<PrimaryWindow>>,
    mut cameras: Query<(&Orbit, &mut Camera, &mut Transform), Without<PrimaryEguiContext>>,
) {
    let Ok(window) = windows.single() else {
        return;
    };
    let scale = window.scale_factor();
    let full = Vec2::new(
        window.physical_width() as f32,
        window.physical_height() as f32,
    );
    if full.x < 1.0 || full.y < 1.0 {
        return;
    }
    let (min, max) = match area.0 {
        Some(rect) => (
            (rect.min * scale).max(Vec2::ZERO),
            (rect.max * scale).min(full),
        ),
        None => (Vec2::ZERO, full),
    };
    let size = (max - min).max(Vec2::ONE);
    let viewport = Viewport {
        physical_position: min.as_uvec2(),
        physical_size: size.as_uvec2().max(UVec2::ONE),
        ..default()
    };
    let corners = super::scene::box_corners(board.0.level());
    for (orbit, mut camera, mut transform) in &mut cameras {
        let distance = framing_distance(&corners, orbit.eye_direction(), FOV, size.x / size.y);
        let wanted = orbit.transform(distance * orbit.zoom);
        if *transform != wanted {
            *transform = wanted;
        }
        let same = camera.viewport.as_ref().is_some_and(|v| {
            v.physical_position == viewport.physical_position
                && v.physical_size == viewport.physical_size
        });
        if !same {
            camera.viewport = Some(viewport.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_narrower_view_stands_further_back_and_every_corner_fits() {
        let corners = [
            Vec3::new(-0.2, 0.0, -0.15),
            Vec3::new(0.2, 0.0, -0.15),
            Vec3::new(-0.2, 0.0, 0.15),
            Vec3::new(0.2, 0.0, 0.15),
        ];
        let dir = Orbit::PLAYER.eye_direction();
        let wide = framing_distance(&corners, dir, FOV, 16.0 / 9.0);
        let narrow = framing_distance(&corners, dir, FOV, 0.8);
        assert!(narrow > wide * 1.2, "{narrow} vs {wide}");
        // Just framed: a little closer and a corner leaves the view.
        for (d, aspect) in [(wide, 16.0 / 9.0), (narrow, 0.8)] {
            let view = Transform::from_translation(dir * d * 0.97)
                .looking_at(Vec3::ZERO, Vec3::Y)
                .to_matrix()
                .inverse();
            let p = Mat4::perspective_rh(FOV, aspect, 0.01, 100.0);
            let worst = corners
                .iter()
                .map(|&c| {
                    let q = p.project_point3(view.transform_point3(c));
                    q.x.abs().max(q.y.abs())
                })
                .fold(0.0f32, f32::max);
            assert!(worst > FILL, "{worst}");
        }
    }
}
