//! "Keep parts rigid": each edge-connected part of a mesh moves by an affine map of itself. A
//! displacement field D (one 3-vector per vertex) is replaced, part by part, by its
//! least-squares projection onto the part's affine displacements {x -> A x + t}:
//! D_P <- 1 mean(D_P)^T + X_P (X_P^T X_P)^+ X_P^T D_P, with X_P the part's vertices about their
//! centroid. The projection is linear in D, so a rig built from projected handle fields stays
//! linear (sum_i a_i P(D_i) = P(sum_i a_i D_i): shape keys stay exact), and a part that is
//! straight (a leg, a rail, a flat seat) stays straight under every slider. A flat or thin part
//! is projected onto the affine maps its vertices determine (the pseudo-inverse drops the
//! directions it does not span), so a part of one, two or three vertices moves as it did.

use crate::geometry::Vec3;
use crate::mesh::components::edge_components;
use crate::{Error, Result};
use faer::{Mat, Side};

/// Eigenvalues of a part's scatter matrix below this share of the largest are dropped.
const RANK_TOLERANCE: f64 = 1e-10;

/// The parts of a mesh and, per part, what its projection needs.
pub struct RigidParts {
    /// Vertices of each part (loose vertices are parts of their own).
    parts: Vec<Vec<usize>>,
    /// Per part: centroid and (X^T X)^+ (3 x 3).
    centroid: Vec<Vec3>,
    inverse: Vec<[[f64; 3]; 3]>,
    vertices: Vec<Vec3>,
}

impl RigidParts {
    pub fn new(vertices: &[Vec3], faces: &[[usize; 3]]) -> Result<RigidParts> {
        let n = vertices.len();
        if let Some(f) = faces.iter().find(|f| f.iter().any(|&v| v >= n)) {
            return Err(Error::InvalidMesh(format!("face {f:?} uses a vertex out of range ({n} vertices)")));
        }
        if !vertices.iter().flatten().all(|x| x.is_finite()) {
            return Err(Error::InvalidMesh("a vertex has a non-finite coordinate".into()));
        }
        let (of_vertex, count) = edge_components(n, faces);
        let mut parts: Vec<Vec<usize>> = vec![Vec::new(); count];
        for (v, &part) in of_vertex.iter().enumerate() {
            parts[part].push(v);
        }
        let mut centroid = Vec::with_capacity(parts.len());
        let mut inverse = Vec::with_capacity(parts.len());
        for part in &parts {
            let c: Vec3 =
                std::array::from_fn(|a| part.iter().map(|&v| vertices[v][a]).sum::<f64>() / part.len() as f64);
            let mut scatter = [[0.0; 3]; 3];
            for &v in part {
                let x: Vec3 = std::array::from_fn(|a| vertices[v][a] - c[a]);
                for i in 0..3 {
                    for j in 0..3 {
                        scatter[i][j] += x[i] * x[j];
                    }
                }
            }
            centroid.push(c);
            inverse.push(pseudo_inverse(&scatter)?);
        }
        Ok(RigidParts { parts, centroid, inverse, vertices: vertices.to_vec() })
    }

    pub fn part_count(&self) -> usize {
        self.parts.len()
    }

    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// Projects one displacement field (one row per vertex) in place.
    pub fn project(&self, field: &mut [Vec3]) -> Result<()> {
        if field.len() != self.vertices.len() {
            return Err(Error::InvalidArgument(format!(
                "a field of {} rows for a mesh of {} vertices",
                field.len(),
                self.vertices.len()
            )));
        }
        for ((part, c), inv) in self.parts.iter().zip(&self.centroid).zip(&self.inverse) {
            let k = part.len() as f64;
            let mean: Vec3 = std::array::from_fn(|a| part.iter().map(|&v| field[v][a]).sum::<f64>() / k);
            // X^T D (3 x 3): rows are position axes, columns displacement axes
            let mut xtd = [[0.0; 3]; 3];
            for &v in part {
                let x: Vec3 = std::array::from_fn(|a| self.vertices[v][a] - c[a]);
                for i in 0..3 {
                    for j in 0..3 {
                        xtd[i][j] += x[i] * field[v][j];
                    }
                }
            }
            let b: [[f64; 3]; 3] =
                std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|l| inv[i][l] * xtd[l][j]).sum()));
            for &v in part {
                let x: Vec3 = std::array::from_fn(|a| self.vertices[v][a] - c[a]);
                field[v] = std::array::from_fn(|j| mean[j] + (0..3).map(|i| x[i] * b[i][j]).sum::<f64>());
            }
        }
        Ok(())
    }
}

/// Pseudo-inverse of a symmetric positive semi-definite 3 x 3 matrix.
fn pseudo_inverse(s: &[[f64; 3]; 3]) -> Result<[[f64; 3]; 3]> {
    let m = Mat::<f64>::from_fn(3, 3, |i, j| s[i][j]);
    let eig = m.self_adjoint_eigen(Side::Lower).map_err(|e| Error::InvalidMesh(format!("a part's shape: {e:?}")))?;
    let (u, values) = (eig.U(), eig.S().column_vector());
    let largest = (0..3).map(|i| values[i].abs()).fold(0.0, f64::max);
    let mut out = [[0.0; 3]; 3];
    for l in 0..3 {
        let lambda = values[l];
        if largest == 0.0 || lambda <= RANK_TOLERANCE * largest {
            continue;
        }
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] += u[(i, l)] * u[(j, l)] / lambda;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two separate boxes' corners (8 vertices each, 12 triangles each), the second shifted.
    fn two_boxes() -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let mut v = Vec::new();
        let mut f = Vec::new();
        for (b, shift) in [0.0, 3.0].iter().enumerate() {
            for i in 0..8 {
                v.push([(i & 1) as f64 + shift, ((i >> 1) & 1) as f64 * 0.5, ((i >> 2) & 1) as f64 * 2.0]);
            }
            let o = 8 * b;
            for q in [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]] {
                f.push([o + q[0], o + q[1], o + q[2]]);
                f.push([o + q[0], o + q[2], o + q[3]]);
            }
        }
        (v, f)
    }

    #[test]
    fn affine_fields_pass_unchanged_and_bends_become_affine() {
        let (v, f) = two_boxes();
        let parts = RigidParts::new(&v, &f).unwrap();
        assert_eq!(parts.part_count(), 2);
        // an affine field on each part (different maps): unchanged
        let affine: Vec<Vec3> = v
            .iter()
            .enumerate()
            .map(|(i, p)| if i < 8 { [0.1 * p[2], 0.0, 0.3] } else { [0.0, -0.2 * p[0], 0.05 * p[2]] })
            .collect();
        let mut d = affine.clone();
        parts.project(&mut d).unwrap();
        for (a, b) in d.iter().zip(&affine) {
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12), "{a:?} {b:?}");
        }
        // a twist (x moves with y z: not affine on a box's corners) is replaced by an affine
        // field: projecting again changes nothing, and the residual is least-squares
        let bend: Vec<Vec3> = v.iter().map(|p| [0.1 * p[1] * p[2], 0.0, 0.0]).collect();
        let mut once = bend.clone();
        parts.project(&mut once).unwrap();
        let mut twice = once.clone();
        parts.project(&mut twice).unwrap();
        for (a, b) in once.iter().zip(&twice) {
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12));
        }
        let moved: f64 = once.iter().zip(&bend).map(|(a, b)| (a[0] - b[0]).abs()).sum();
        assert!(moved > 0.1, "the bend is not affine, so it changes");
        // the residual is orthogonal to the affine fields (least squares): to translations, say
        let residual: f64 = once.iter().zip(&bend).take(8).map(|(a, b)| b[0] - a[0]).sum();
        assert!(residual.abs() < 1e-12);
    }

    #[test]
    fn projection_is_linear_so_a_rig_stays_exact() {
        let (v, f) = two_boxes();
        let parts = RigidParts::new(&v, &f).unwrap();
        let d1: Vec<Vec3> = v.iter().map(|p| [p[2].sin(), p[0] * p[1], 0.2]).collect();
        let d2: Vec<Vec3> = v.iter().map(|p| [0.0, p[2] * p[2], -p[0]]).collect();
        let mut sum: Vec<Vec3> =
            d1.iter().zip(&d2).map(|(a, b)| std::array::from_fn(|k| 0.7 * a[k] - 1.3 * b[k])).collect();
        let (mut p1, mut p2) = (d1.clone(), d2.clone());
        parts.project(&mut p1).unwrap();
        parts.project(&mut p2).unwrap();
        parts.project(&mut sum).unwrap();
        for i in 0..v.len() {
            for k in 0..3 {
                assert!((sum[i][k] - (0.7 * p1[i][k] - 1.3 * p2[i][k])).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn flat_and_tiny_parts_and_bad_input() {
        // a single triangle (flat) and a loose vertex: any field on them is affine on them
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 5.0, 5.0]];
        let f = vec![[0, 1, 2]];
        let parts = RigidParts::new(&v, &f).unwrap();
        assert_eq!(parts.part_count(), 2);
        let field = vec![[0.1, 0.2, 0.3], [-0.4, 0.0, 0.9], [0.0, 0.5, -0.2], [1.0, 1.0, 1.0]];
        let mut d = field.clone();
        parts.project(&mut d).unwrap();
        for (a, b) in d.iter().zip(&field) {
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12), "{a:?} {b:?}");
        }
        assert!(parts.project(&mut d[..2]).is_err());
        assert!(RigidParts::new(&v, &[[0, 1, 7]]).is_err());
        assert!(RigidParts::new(&[[f64::NAN, 0.0, 0.0]], &[]).is_err());
    }
}
