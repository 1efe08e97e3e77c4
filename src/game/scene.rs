//! The 3D board from the level: a stationary box, the tilting plate (surface with open holes,
//! rim, walls, painted route, markers) and the steel ball. The plate and ball follow the
//! simulation, interpolated between loop ticks so nothing jitters at any frame rate.

use bevy::light::CascadeShadowConfigBuilder;
use bevy::prelude::*;

use super::meshes;
use crate::level::Level;
use crate::level::validate::FRAME_WIDTH;
use crate::schedule::LoopSystems;
use crate::sim::SimBoard;

/// Everything spawned for the current level (despawned when the level changes).
#[derive(Component)]
pub struct LevelScene;

/// The plate, on its gimbal.
#[derive(Component)]
pub struct Plate;

#[derive(Component)]
pub struct Ball;

/// Builds the steel material (replays draw their ghosts with a see-through copy).
pub fn steel(materials: &mut Assets<StandardMaterial>, alpha: f32) -> Handle<StandardMaterial> {
    materials.add(StandardMaterial {
        base_color: Color::srgba(0.82, 0.83, 0.86, alpha),
        metallic: 0.85,
        perceptual_roughness: 0.18,
        reflectance: 0.8,
        alpha_mode: if alpha < 1.0 {
            AlphaMode::Blend
        } else {
            AlphaMode::Opaque
        },
        ..default()
    })
}

/// The board's pose at the last two loop ticks.
#[derive(Resource, Default, Clone, Copy)]
pub struct Poses {
    previous: Pose,
    current: Pose,
}

#[derive(Default, Clone, Copy, PartialEq)]
struct Pose {
    tilt: [f32; 2],
    /// Ball centre in the plate's frame: x, y on the surface, height above it.
    ball: [f32; 3],
}

impl Pose {
    fn lerp(a: Pose, b: Pose, t: f32) -> Pose {
        let l = |x: f32, y: f32| x + (y - x) * t;
        Pose {
            tilt: [l(a.tilt[0], b.tilt[0]), l(a.tilt[1], b.tilt[1])],
            ball: [
                l(a.ball[0], b.ball[0]),
                l(a.ball[1], b.ball[1]),
                l(a.ball[2], b.ball[2]),
            ],
        }
    }
}

/// The stationary box around the plate: the gap between plate frame and box, the box's wall
/// thickness, its floor's height under the surface and its walls' height, metres.
const BOX_GAP: f32 = 0.012;
const BOX_WALL: f32 = 0.015;
const BOX_FLOOR_Z: f32 = -0.04;
const BOX_WALL_HEIGHT: f32 = 0.06;

/// The corners of the box that holds the board, in the world (for the camera to frame it).
pub fn box_corners(level: &Level) -> [Vec3; 8] {
    let margin = FRAME_WIDTH as f32 + BOX_GAP + BOX_WALL;
    let [w, d] = [level.surface[0] as f32, level.surface[1] as f32];
    let (hx, hy) = (w / 2.0 + margin, d / 2.0 + margin);
    let (z0, z1) = (BOX_FLOOR_Z - 0.01, BOX_FLOOR_Z + BOX_WALL_HEIGHT);
    let mut corners = [Vec3::ZERO; 8];
    for (k, c) in corners.iter_mut().enumerate() {
        let board = Vec3::new(
            if k & 1 == 0 { -hx } else { hx },
            if k & 2 == 0 { -hy } else { hy },
            if k & 4 == 0 { z0 } else { z1 },
        );
        *c = board_to_bevy() * board;
    }
    corners
}

/// The board frame (x right, y away from the player, z up) as Bevy's (y up, z toward the
/// viewer): a quarter turn about x.
pub fn board_to_bevy() -> Quat {
    Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)
}

/// The plate's rotation in the board frame for a tilt, as the simulation turns it.
fn plate_rotation(tilt: [f32; 2]) -> Quat {
    Quat::from_rotation_y(tilt[0]) * Quat::from_rotation_x(-tilt[1])
}

/// The plate's pose in the world this frame (the overlay draws with it, not with the previous
/// frame's propagated `GlobalTransform`, which lags a tilting plate at low frame rates).
#[derive(Resource, Default, Clone, Copy)]
pub struct PlateInWorld(pub Transform);

/// Placing the plate and ball each frame (the overlay runs after it).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct PlaceBoard;

/// The scene, following the simulation.
pub fn plugin(app: &mut App) {
    app.add_plugins(drawn_board)
        .add_systems(FixedUpdate, capture_pose.in_set(LoopSystems::Record));
}

/// The scene, drawn from whatever sets [`Poses`] (the simulation, or a replay).
pub fn drawn_board(app: &mut App) {
    app.init_resource::<Poses>()
        .init_resource::<PlateInWorld>()
        .add_systems(Startup, (spawn_lights, spawn_level))
        .add_systems(Update, place_plate_and_ball.in_set(PlaceBoard));
}

impl Poses {
    /// Holds one pose (a replay sets it every frame; nothing to interpolate).
    pub fn hold(&mut self, tilt: [f32; 2], ball: [f32; 3]) {
        let pose = Pose { tilt, ball };
        self.previous = pose;
        self.current = pose;
    }
}

fn spawn_lights(mut commands: Commands) {
    commands.insert_resource(GlobalAmbientLight {
        color: Color::srgb(0.95, 0.93, 0.9),
        brightness: 120.0,
        ..default()
    });
    commands.spawn((
        DirectionalLight {
            illuminance: 12_000.0,
            shadow_maps_enabled: true,
            // The defaults suit metre-sized scenes; walls here are 6 mm high.
            shadow_depth_bias: 0.0004,
            shadow_normal_bias: 0.6,
            ..default()
        },
        // A small scene: one cascade over a metre keeps the shadow map sharp.
        CascadeShadowConfigBuilder {
            num_cascades: 1,
            minimum_distance: 0.05,
            maximum_distance: 1.5,
            ..default()
        }
        .build(),
        Transform::from_xyz(-0.3, 0.8, 0.4).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    // A point light above the player's shoulder gives the steel ball its highlight.
    commands.spawn((
        PointLight {
            intensity: 60_000.0,
            range: 3.0,
            shadow_maps_enabled: false,
            ..default()
        },
        Transform::from_xyz(0.15, 0.45, 0.35),
    ));
}

/// Spawns the scene of the level the simulation runs.
pub fn spawn_level(
    mut commands: Commands,
    board: Res<SimBoard>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let sim = &board.0;
    spawn_board(
        &mut commands,
        sim.level(),
        sim.config().ball_radius as f32,
        sim.config().rim_height as f32,
        &mut meshes,
        &mut materials,
    );
}

/// The board's materials.
struct Look {
    plate_wood: Handle<StandardMaterial>,
    frame_wood: Handle<StandardMaterial>,
    wall_wood: Handle<StandardMaterial>,
    dark: Handle<StandardMaterial>,
    paint: Handle<StandardMaterial>,
    steel: Handle<StandardMaterial>,
}

impl Look {
    fn new(materials: &mut Assets<StandardMaterial>) -> Look {
        let wood = |m: &mut Assets<StandardMaterial>, r: f32, g: f32, b: f32| {
            m.add(StandardMaterial {
                base_color: Color::srgb(r, g, b),
                perceptual_roughness: 0.75,
                ..default()
            })
        };
        Look {
            plate_wood: wood(materials, 0.78, 0.55, 0.32),
            frame_wood: wood(materials, 0.50, 0.30, 0.15),
            wall_wood: wood(materials, 0.66, 0.44, 0.24),
            dark: materials.add(StandardMaterial {
                base_color: Color::srgb(0.05, 0.04, 0.03),
                perceptual_roughness: 1.0,
                ..default()
            }),
            paint: materials.add(StandardMaterial {
                base_color: Color::srgb(0.15, 0.10, 0.06),
                perceptual_roughness: 0.9,
                ..default()
            }),
            steel: steel(materials, 1.0),
        }
    }
}

fn spawn_board(
    commands: &mut Commands,
    level: &Level,
    ball_radius: f32,
    rim_height: f32,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
) {
    let look = Look::new(materials);
    let root = commands
        .spawn((
            LevelScene,
            Transform::from_rotation(board_to_bevy()),
            Visibility::default(),
        ))
        .id();
    commands
        .entity(root)
        .with_children(|c| spawn_box(c, level, meshes, &look));
    // The plate, pivoting about the surface's centre.
    let plate = commands
        .spawn((Plate, Transform::default(), Visibility::default()))
        .id();
    commands.entity(root).add_child(plate);
    let rim_z = rim_height.min(0.012);
    commands.entity(plate).with_children(|c| {
        spawn_plate(c, level, rim_z, meshes, &look);
        spawn_markers(c, level, rim_z, meshes, materials);
        c.spawn((
            Ball,
            Mesh3d(meshes.add(Sphere::new(ball_radius).mesh().uv(48, 24))),
            MeshMaterial3d(look.steel.clone()),
            Transform::from_xyz(level.start[0] as f32, level.start[1] as f32, ball_radius),
        ));
    });
}

/// The stationary box: a dark floor under the plate (seen through the holes) and its walls.
fn spawn_box(c: &mut ChildSpawnerCommands, level: &Level, meshes: &mut Assets<Mesh>, look: &Look) {
    let [w, d] = [level.surface[0] as f32, level.surface[1] as f32];
    let pivot = Vec3::new(w / 2.0, d / 2.0, 0.0);
    let fw = FRAME_WIDTH as f32;
    let (gap, box_wall, floor_z, h) = (BOX_GAP, BOX_WALL, BOX_FLOOR_Z, BOX_WALL_HEIGHT);
    let (bw, bd) = (w + 2.0 * (fw + gap), d + 2.0 * (fw + gap));
    let mut cuboid = |size: Vec3, centre: Vec3, material: Handle<StandardMaterial>| {
        (
            Mesh3d(meshes.add(Cuboid::from_size(size))),
            MeshMaterial3d(material),
            Transform::from_translation(centre - pivot),
        )
    };
    c.spawn(cuboid(
        Vec3::new(bw + 2.0 * box_wall, bd + 2.0 * box_wall, 0.01),
        Vec3::new(w / 2.0, d / 2.0, floor_z - 0.005),
        look.dark.clone(),
    ));
    let z = floor_z + h / 2.0;
    for (size, centre) in [
        (
            Vec3::new(box_wall, bd + 2.0 * box_wall, h),
            Vec3::new(-fw - gap - box_wall / 2.0, d / 2.0, z),
        ),
        (
            Vec3::new(box_wall, bd + 2.0 * box_wall, h),
            Vec3::new(w + fw + gap + box_wall / 2.0, d / 2.0, z),
        ),
        (
            Vec3::new(bw, box_wall, h),
            Vec3::new(w / 2.0, -fw - gap - box_wall / 2.0, z),
        ),
        (
            Vec3::new(bw, box_wall, h),
            Vec3::new(w / 2.0, d + fw + gap + box_wall / 2.0, z),
        ),
    ] {
        c.spawn(cuboid(size, centre, look.frame_wood.clone()));
    }
}

/// The plate's surface with its holes and painted route, its raised rim and its walls.
fn spawn_plate(
    c: &mut ChildSpawnerCommands,
    level: &Level,
    rim_z: f32,
    meshes: &mut Assets<Mesh>,
    look: &Look,
) {
    let [w, d] = [level.surface[0] as f32, level.surface[1] as f32];
    let fw = FRAME_WIDTH as f32;
    let t = meshes::PLATE_THICKNESS;
    c.spawn((
        Mesh3d(meshes.add(meshes::surface(level))),
        MeshMaterial3d(look.plate_wood.clone()),
        Transform::default(),
    ));
    // An empty mesh upsets the renderer's allocator: a board without holes has no shafts.
    if !level.holes.is_empty() {
        c.spawn((
            Mesh3d(meshes.add(meshes::hole_shafts(level))),
            MeshMaterial3d(look.dark.clone()),
            Transform::default(),
        ));
    }
    c.spawn((
        Mesh3d(meshes.add(meshes::painted_route(&level.path, 0.003))),
        MeshMaterial3d(look.paint.clone()),
        Transform::default(),
    ));
    // The rim: the plate's border, raised, where the markers sit.
    let rim_h = rim_z + t;
    let zc = (rim_z - t) / 2.0;
    for (size, centre) in [
        (
            Vec3::new(fw, d + 2.0 * fw, rim_h),
            Vec3::new(-fw / 2.0, d / 2.0, zc),
        ),
        (
            Vec3::new(fw, d + 2.0 * fw, rim_h),
            Vec3::new(w + fw / 2.0, d / 2.0, zc),
        ),
        (Vec3::new(w, fw, rim_h), Vec3::new(w / 2.0, -fw / 2.0, zc)),
        (
            Vec3::new(w, fw, rim_h),
            Vec3::new(w / 2.0, d + fw / 2.0, zc),
        ),
    ] {
        c.spawn((
            Mesh3d(meshes.add(Cuboid::from_size(size))),
            MeshMaterial3d(look.frame_wood.clone()),
            Transform::from_translation(centre),
        ));
    }
    for wall in &level.walls {
        let (a, b) = (
            Vec2::new(wall.from[0] as f32, wall.from[1] as f32),
            Vec2::new(wall.to[0] as f32, wall.to[1] as f32),
        );
        let len = (b - a).length() + wall.thickness as f32;
        let mid = (a + b) / 2.0;
        let angle = (b - a).y.atan2((b - a).x);
        let h = wall.height as f32;
        c.spawn((
            Mesh3d(meshes.add(Cuboid::new(len, wall.thickness as f32, h))),
            MeshMaterial3d(look.wall_wood.clone()),
            Transform::from_xyz(mid.x, mid.y, h / 2.0).with_rotation(Quat::from_rotation_z(angle)),
        ));
    }
}

/// The four coloured markers, on the plate or lying on the rim's top.
fn spawn_markers(
    c: &mut ChildSpawnerCommands,
    level: &Level,
    rim_z: f32,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
) {
    let colours = [
        Color::srgb(0.85, 0.1, 0.1),
        Color::srgb(0.1, 0.7, 0.15),
        Color::srgb(0.1, 0.25, 0.9),
        Color::srgb(0.95, 0.85, 0.1),
    ];
    for (m, colour) in level.markers.iter().zip(colours) {
        let on_rim = m[0] < 0.0 || m[1] < 0.0 || m[0] > level.surface[0] || m[1] > level.surface[1];
        // Thin, lying on the rim's top (where the vision expects the markers' plane).
        let z = if on_rim { rim_z } else { 0.0 } + 0.0002;
        c.spawn((
            Mesh3d(meshes.add(Cylinder::new(0.006, 0.0004))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: colour,
                perceptual_roughness: 0.6,
                ..default()
            })),
            // Cylinders stand along y; the board's up is z.
            Transform::from_xyz(m[0] as f32, m[1] as f32, z)
                .with_rotation(Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
        ));
    }
}

fn capture_pose(board: Res<SimBoard>, mut poses: ResMut<Poses>) {
    let sim = &board.0;
    let tilt = sim.tilt();
    let ball = sim.ball();
    let now = Pose {
        tilt: [tilt[0] as f32, tilt[1] as f32],
        ball: [
            ball.position[0] as f32,
            ball.position[1] as f32,
            ball.height as f32,
        ],
    };
    // A ball put back at the start of a run jumps: do not draw it sweeping across the board.
    let jump = Vec3::from(now.ball).distance(Vec3::from(poses.current.ball)) > 0.02;
    poses.previous = if jump { now } else { poses.current };
    poses.current = now;
}

fn place_plate_and_ball(
    poses: Res<Poses>,
    fixed: Res<Time<Fixed>>,
    board: Res<SimBoard>,
    mut plate: Query<&mut Transform, (With<Plate>, Without<Ball>)>,
    mut ball: Query<&mut Transform, (With<Ball>, Without<Plate>)>,
    mut in_world: ResMut<PlateInWorld>,
) {
    let pose = Pose::lerp(poses.previous, poses.current, fixed.overstep_fraction());
    let level = board.0.level();
    let pivot = Vec3::new(
        level.surface[0] as f32 / 2.0,
        level.surface[1] as f32 / 2.0,
        0.0,
    );
    let rot = plate_rotation(pose.tilt);
    let local = Transform {
        translation: -(rot * pivot),
        rotation: rot,
        scale: Vec3::ONE,
    };
    for mut t in &mut plate {
        *t = local;
    }
    in_world.0 = Transform::from_rotation(board_to_bevy()) * local;
    for mut t in &mut ball {
        t.translation = Vec3::from(pose.ball);
    }
}
