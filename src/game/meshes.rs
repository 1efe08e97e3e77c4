//! Meshes of the board, built from the level in the board frame (metres, z up): the playing
//! surface with its holes really open, the hole shafts, and the painted route. Plain geometry;
//! `scene` turns them into entities.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;

use crate::level::Level;
use crate::sim::plate::surface_pieces;

/// Sides of a hole's shaft (the plate's own hole polygon has its own count).
const SHAFT_SIDES: usize = 24;
/// Depth of the plate (the shafts' height), metres.
pub const PLATE_THICKNESS: f32 = 0.008;

fn mesh(positions: Vec<[f32; 3]>, normals: Vec<[f32; 3]>, indices: Vec<u32>) -> Mesh {
    let uvs: Vec<[f32; 2]> = positions.iter().map(|p| [p[0] * 4.0, p[1] * 4.0]).collect();
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
    .with_inserted_attribute(Mesh::ATTRIBUTE_UV_0, uvs)
    .with_inserted_indices(Indices::U32(indices))
}

/// The top of the playing surface at z = 0, with the holes cut out (the same pieces the
/// physics collides with, so what you see is what the ball rolls on).
pub fn surface(level: &Level) -> Mesh {
    let pieces = surface_pieces(level);
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for r in &pieces.rectangles {
        let base = positions.len() as u32;
        for (x, y) in [(r[0], r[1]), (r[2], r[1]), (r[2], r[3]), (r[0], r[3])] {
            positions.push([x as f32, y as f32, 0.0]);
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    let base = positions.len() as u32;
    positions.extend(
        pieces
            .vertices
            .iter()
            .map(|v| [v[0] as f32, v[1] as f32, 0.0]),
    );
    indices.extend(pieces.triangles.iter().flatten().map(|i| base + i));
    let normals = vec![[0.0, 0.0, 1.0]; positions.len()];
    mesh(positions, normals, indices)
}

/// The inner walls of every hole, from the surface down through the plate, facing inward.
pub fn hole_shafts(level: &Level) -> Mesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut indices = Vec::new();
    for hole in &level.holes {
        let (cx, cy, r) = (
            hole.centre[0] as f32,
            hole.centre[1] as f32,
            hole.radius as f32,
        );
        for k in 0..SHAFT_SIDES {
            let a0 = k as f32 / SHAFT_SIDES as f32 * std::f32::consts::TAU;
            let a1 = (k + 1) as f32 / SHAFT_SIDES as f32 * std::f32::consts::TAU;
            let base = positions.len() as u32;
            for (a, z) in [
                (a0, 0.0),
                (a1, 0.0),
                (a1, -PLATE_THICKNESS),
                (a0, -PLATE_THICKNESS),
            ] {
                positions.push([cx + r * a.cos(), cy + r * a.sin(), z]);
                normals.push([-a.cos(), -a.sin(), 0.0]);
            }
            // Seen from inside the shaft.
            indices.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
        }
    }
    mesh(positions, normals, indices)
}

/// The route painted on the surface: a ribbon `width` wide just above z = 0.
pub fn painted_route(path: &[[f64; 2]], width: f32) -> Mesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    let z = 0.0003;
    for seg in path.windows(2) {
        let (a, b) = (
            Vec2::new(seg[0][0] as f32, seg[0][1] as f32),
            Vec2::new(seg[1][0] as f32, seg[1][1] as f32),
        );
        let Some(dir) = (b - a).try_normalize() else {
            continue;
        };
        let side = dir.perp() * (width / 2.0);
        // Each segment a quad, extended by half the width so corners close.
        let (a, b) = (a - dir * width / 2.0, b + dir * width / 2.0);
        let base = positions.len() as u32;
        for p in [a - side, b - side, b + side, a + side] {
            positions.push([p.x, p.y, z]);
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    let normals = vec![[0.0, 0.0, 1.0]; positions.len()];
    mesh(positions, normals, indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(mesh: &Mesh) -> f32 {
        let Some(bevy::mesh::VertexAttributeValues::Float32x3(p)) =
            mesh.attribute(Mesh::ATTRIBUTE_POSITION)
        else {
            panic!("positions");
        };
        let Some(Indices::U32(idx)) = mesh.indices() else {
            panic!("indices");
        };
        idx.chunks(3)
            .map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| Vec3::from(p[i as usize]));
                (b - a).cross(c - a).length() / 2.0
            })
            .sum()
    }

    #[test]
    fn the_surface_has_its_holes_cut_out() {
        let level = crate::level::find_level("brio-easy").unwrap();
        let holes: f64 = level
            .holes
            .iter()
            .map(|h| std::f64::consts::PI * h.radius * h.radius)
            .sum();
        let full = level.surface[0] * level.surface[1];
        let measured = area(&surface(&level)) as f64;
        // The holes are 24-gons, a little smaller than their circles.
        assert!(
            (measured - (full - holes)).abs() < 0.02 * holes,
            "{measured} vs {}",
            full - holes
        );
        assert!(area(&hole_shafts(&level)) > 0.0);
    }
}
