//! Low-poly meshes (a table of 28 vertices) cannot carry c control points, which sit on
//! vertices: such meshes are split flat (each triangle into four at its edge midpoints) until
//! they have at least twice as many vertices as control points. The surface does not move.

use crate::mesh::Mesh;
use std::collections::HashMap;

/// The refined mesh and how many times it was split (0: unchanged).
pub fn refine_until(mesh: Mesh, min_vertices: usize) -> (Mesh, usize) {
    let mut mesh = mesh;
    let mut rounds = 0;
    while mesh.vertices.len() < min_vertices && !mesh.faces.is_empty() {
        mesh = split_once(&mesh);
        rounds += 1;
    }
    (mesh, rounds)
}

/// Each triangle into 4 through its edge midpoints (shared midpoints are one vertex).
pub fn split_once(mesh: &Mesh) -> Mesh {
    let mut vertices = mesh.vertices.clone();
    let mut midpoint: HashMap<(usize, usize), usize> = HashMap::new();
    let mut mid = |a: usize, b: usize, vertices: &mut Vec<[f64; 3]>| -> usize {
        *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (vertices[a], vertices[b]);
            vertices.push(std::array::from_fn(|k| (p[k] + q[k]) / 2.0));
            vertices.len() - 1
        })
    };
    let mut faces = Vec::with_capacity(4 * mesh.faces.len());
    for &[a, b, c] in &mesh.faces {
        let (ab, bc, ca) = (mid(a, b, &mut vertices), mid(b, c, &mut vertices), mid(c, a, &mut vertices));
        faces.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    Mesh { vertices, faces }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_until_enough_vertices_keeping_the_surface() {
        // A tetrahedron: 4 vertices, 4 faces; one split gives 4 + 6 edge midpoints, 16 faces.
        let tet = Mesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        let (same, rounds) = refine_until(tet.clone(), 4);
        assert_eq!((same, rounds), (tet.clone(), 0));
        let (once, rounds) = refine_until(tet.clone(), 5);
        assert_eq!((once.vertices.len(), once.faces.len(), rounds), (10, 16, 1));
        let (twice, rounds) = refine_until(tet, 11);
        assert_eq!((twice.vertices.len(), twice.faces.len(), rounds), (34, 64, 2));
        // Same total area (flat split), same orientation (signed volume).
        let volume = |m: &Mesh| -> f64 {
            m.faces
                .iter()
                .map(|f| {
                    let [a, b, c] = f.map(|i| m.vertices[i]);
                    crate::geometry::dot(a, crate::geometry::cross(b, c)) / 6.0
                })
                .sum()
        };
        assert!((volume(&twice) - 1.0 / 6.0).abs() < 1e-15);
    }
}
