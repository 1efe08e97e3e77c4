//! The rapier world of one board: gravity and contact settings for a 6 mm steel ball, the
//! kinematic plate with its surface pieces (real holes), the walls and rim as one compound
//! collider, and the ball.

use bevy_rapier3d::rapier::prelude::*;

use super::board::{GRAVITY, SimError};
use super::config::SimConfig;
use super::plate::surface_pieces;
use crate::level::Level;

/// The world and the handles the board steps and reads.
pub(super) struct Bodies {
    pub world: PhysicsWorld,
    pub plate: RigidBodyHandle,
    pub surfaces: Vec<ColliderHandle>,
    pub ball: RigidBodyHandle,
    pub ball_mass: f64,
}

/// Builds the world of `level` with `config`'s physical settings.
pub(super) fn build_world(level: &Level, config: &SimConfig) -> Result<Bodies, SimError> {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -GRAVITY as f32);
    world.integration_parameters.dt = (1.0 / config.physics_hz) as f32;
    // Rapier's tolerances scale with its length unit; a 6 mm ball needs centimetres.
    world.integration_parameters.length_unit = 0.01;
    // Rapier's default 30 Hz contact spring lets a resting ball sink g/ω² ≈ 0.3 mm; a steel
    // ball on wood sinks microns.
    let stiff = SpringCoefficients::new(200.0, 10.0);
    world.integration_parameters.contact_softness = stiff;
    world.integration_parameters.static_contact_softness = stiff;
    world.integration_parameters.num_solver_iterations = config.solver_iterations.max(1);

    let plate = world.insert_body(RigidBodyBuilder::kinematic_position_based());
    let surfaces = insert_surfaces(&mut world, plate, level, config)?;
    // Walls and rim as one compound collider: one broad-phase entry however many walls.
    let shapes = wall_shapes(level, config);
    let walls = ColliderBuilder::compound(shapes)
        .friction(config.wall_friction as f32)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .restitution(config.wall_restitution as f32)
        .restitution_combine_rule(CoefficientCombineRule::Min);
    world.insert_collider(walls, Some(plate));

    let r = config.ball_radius;
    let ball = world.insert_body(
        RigidBodyBuilder::dynamic()
            .ccd_enabled(true)
            .can_sleep(false),
    );
    world.insert_collider(
        ColliderBuilder::ball(r as f32)
            .density(config.ball_density as f32)
            .friction(config.friction as f32)
            .restitution(config.wall_restitution as f32),
        Some(ball),
    );
    let ball_mass = world.bodies[ball].mass() as f64;
    Ok(Bodies {
        world,
        plate,
        surfaces,
        ball,
        ball_mass,
    })
}

/// The playing surface's colliders on `plate`: its rectangles as one compound, the pieces
/// around the holes as one triangle mesh.
fn insert_surfaces(
    world: &mut PhysicsWorld,
    plate: RigidBodyHandle,
    level: &Level,
    config: &SimConfig,
) -> Result<Vec<ColliderHandle>, SimError> {
    let pieces = surface_pieces(level);
    let slab = 0.002;
    let mut surfaces = Vec::new();
    if !pieces.rectangles.is_empty() {
        let boxes: Vec<(Pose, SharedShape)> = pieces
            .rectangles
            .iter()
            .map(|r| {
                let centre = Vector::new(
                    ((r[0] + r[2]) / 2.0) as f32,
                    ((r[1] + r[3]) / 2.0) as f32,
                    -slab / 2.0,
                );
                (
                    Pose::from_translation(centre),
                    SharedShape::cuboid(
                        ((r[2] - r[0]) / 2.0) as f32,
                        ((r[3] - r[1]) / 2.0) as f32,
                        slab / 2.0,
                    ),
                )
            })
            .collect();
        let builder = ColliderBuilder::compound(boxes)
            .friction(config.friction as f32)
            .restitution(0.0);
        surfaces.push(world.insert_collider(builder, Some(plate)));
    }
    if !pieces.triangles.is_empty() {
        let vertices: Vec<Vector> = pieces
            .vertices
            .iter()
            .map(|v| Vector::new(v[0] as f32, v[1] as f32, 0.0))
            .collect();
        let builder = ColliderBuilder::trimesh_with_flags(
            vertices,
            pieces.triangles,
            TriMeshFlags::FIX_INTERNAL_EDGES,
        )
        .map_err(|e| SimError::Mesh(format!("{e:?}")))?
        .friction(config.friction as f32)
        .restitution(0.0);
        surfaces.push(world.insert_collider(builder, Some(plate)));
    }
    Ok(surfaces)
}

/// The walls and the rim around the surface, as the shapes of one compound collider.
fn wall_shapes(level: &Level, config: &SimConfig) -> Vec<(Pose, SharedShape)> {
    let mut shapes: Vec<(Pose, SharedShape)> = Vec::new();
    for wall in &level.walls {
        let (dx, dy) = (wall.to[0] - wall.from[0], wall.to[1] - wall.from[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let centre = Vector::new(
            ((wall.from[0] + wall.to[0]) / 2.0) as f32,
            ((wall.from[1] + wall.to[1]) / 2.0) as f32,
            (wall.height / 2.0) as f32,
        );
        let pose = Pose::from_parts(centre, Rotation::from_rotation_z(dy.atan2(dx) as f32));
        shapes.push((
            pose,
            SharedShape::cuboid(
                (len / 2.0) as f32,
                (wall.thickness / 2.0) as f32,
                (wall.height / 2.0) as f32,
            ),
        ));
    }
    let [w, d] = level.surface;
    let (t, h) = (0.01, config.rim_height);
    for (cx, cy, hx, hy) in [
        (w / 2.0, -t / 2.0, w / 2.0 + t, t / 2.0),
        (w / 2.0, d + t / 2.0, w / 2.0 + t, t / 2.0),
        (-t / 2.0, d / 2.0, t / 2.0, d / 2.0 + t),
        (w + t / 2.0, d / 2.0, t / 2.0, d / 2.0 + t),
    ] {
        let pose = Pose::from_translation(Vector::new(cx as f32, cy as f32, (h / 2.0) as f32));
        shapes.push((
            pose,
            SharedShape::cuboid(hx as f32, hy as f32, (h / 2.0) as f32),
        ));
    }
    shapes
}
