//! Elements (tets or triangles) and the geometry the CR operator needs from each.

use crate::geometry::dot;
use crate::{Error, Result};

/// The elements of a mesh on which biharmonic coordinates are computed.
#[derive(Debug, Clone, Copy)]
pub enum Elements<'a> {
    Tets(&'a [[usize; 4]]),
    Triangles(&'a [[usize; 3]]),
}

impl<'a> Elements<'a> {
    pub fn len(&self) -> usize {
        match self {
            Elements::Tets(t) => t.len(),
            Elements::Triangles(t) => t.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Vertices per element: 4 or 3.
    pub fn arity(&self) -> usize {
        match self {
            Elements::Tets(_) => 4,
            Elements::Triangles(_) => 3,
        }
    }

    pub fn element(&self, i: usize) -> &'a [usize] {
        match self {
            Elements::Tets(t) => &t[i],
            Elements::Triangles(t) => &t[i],
        }
    }

    pub fn flat_indices(&self) -> &'a [usize] {
        match self {
            Elements::Tets(t) => t.as_flattened(),
            Elements::Triangles(t) => t.as_flattened(),
        }
    }

    /// The scale of one element's contribution to a row of K = L P: for the facet opposite
    /// local vertex i, K[e, v_j] += scale * |t| * ∇λ_i·∇λ_j. It follows from libigl's CR
    /// Laplacian (tets: L_ij = -2|t|∇λ_i·∇λ_j, P = incidence/3; triangles: L_ij = 4|t|∇λ_i·∇λ_j,
    /// P = incidence/2) once the row sums are folded in. The scale cancels in W; it is kept so
    /// that A matches libigl's up to the mass normalization.
    pub fn k_scale(&self) -> f64 {
        match self {
            Elements::Tets(_) => 2.0 / 3.0,
            Elements::Triangles(_) => -2.0,
        }
    }
}

/// Measure (volume or area, unsigned) and the Gram matrix g_ij = ∇λ_i·∇λ_j of the barycentric
/// coordinate gradients of one element (only the top-left `arity` x `arity` block is used).
pub struct SimplexGeometry {
    pub measure: f64,
    pub gram: [[f64; 4]; 4],
}

impl SimplexGeometry {
    /// A placeholder for an element whose geometry is an error (no valid element has zero
    /// measure).
    pub const DEGENERATE: SimplexGeometry = SimplexGeometry { measure: 0.0, gram: [[0.0; 4]; 4] };
}

/// The geometry of element `index`, or an error if it is degenerate (zero measure).
pub fn simplex_geometry(vertices: &[[f64; 3]], element: &[usize], index: usize) -> Result<SimplexGeometry> {
    let x0 = vertices[element[0]];
    let d = element.len() - 1; // edges from x0: 3 for tets, 2 for triangles
    let mut edges = [[0.0; 3]; 3];
    for (k, e) in edges.iter_mut().enumerate().take(d) {
        let x = vertices[element[k + 1]];
        *e = [x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]];
    }
    // G = EᵀE (d x d); the gradients of λ_1..λ_d have Gram matrix G⁻¹, and ∇λ_0 = -Σ ∇λ_k.
    let mut g = [[0.0; 3]; 3];
    for a in 0..d {
        for b in 0..d {
            g[a][b] = dot(edges[a], edges[b]);
        }
    }
    let (inv, det) = match invert_spd(&g, d) {
        Some(r) => r,
        None => return Err(degenerate(index, d)),
    };
    // det(EᵀE) = (d! * measure)²
    let measure = det.sqrt() / if d == 3 { 6.0 } else { 2.0 };
    let scale: f64 = edges.iter().take(d).map(|e| dot(*e, *e)).sum::<f64>() / d as f64;
    let reference = if d == 3 { scale * scale.sqrt() } else { scale }; // scale^(d/2)
    if !(measure > 1e-14 * reference) {
        return Err(degenerate(index, d));
    }
    let mut gram = [[0.0; 4]; 4];
    for a in 0..d {
        for b in 0..d {
            gram[a + 1][b + 1] = inv[a][b];
        }
    }
    for a in 1..=d {
        let s: f64 = (1..=d).map(|b| gram[a][b]).sum();
        gram[a][0] = -s;
        gram[0][a] = -s;
    }
    gram[0][0] = -(1..=d).map(|a| gram[a][0]).sum::<f64>();
    Ok(SimplexGeometry { measure, gram })
}

fn degenerate(index: usize, d: usize) -> Error {
    let what = if d == 3 { "tetrahedron" } else { "triangle" };
    Error::InvalidMesh(format!("{what} {index} is degenerate (zero {})", if d == 3 { "volume" } else { "area" }))
}

/// Inverse and determinant of a symmetric positive definite 2x2 or 3x3 matrix (cofactors).
fn invert_spd(m: &[[f64; 3]; 3], d: usize) -> Option<([[f64; 3]; 3], f64)> {
    let mut inv = [[0.0; 3]; 3];
    let det;
    if d == 2 {
        det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if !(det > 0.0) {
            return None;
        }
        inv[0][0] = m[1][1] / det;
        inv[1][1] = m[0][0] / det;
        inv[0][1] = -m[0][1] / det;
        inv[1][0] = -m[1][0] / det;
    } else {
        let c = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
        let cof = [
            [c(1, 2, 1, 2), -c(1, 2, 0, 2), c(1, 2, 0, 1)],
            [-c(0, 2, 1, 2), c(0, 2, 0, 2), -c(0, 2, 0, 1)],
            [c(0, 1, 1, 2), -c(0, 1, 0, 2), c(0, 1, 0, 1)],
        ];
        det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
        if !(det > 0.0) {
            return None;
        }
        for a in 0..3 {
            for b in 0..3 {
                inv[a][b] = cof[b][a] / det;
            }
        }
    }
    Some((inv, det))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_tet_geometry() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let g = simplex_geometry(&v, &[0, 1, 2, 3], 0).unwrap();
        assert!((g.measure - 1.0 / 6.0).abs() < 1e-15);
        // λ1 = x, λ2 = y, λ3 = z, λ0 = 1 - x - y - z
        let expect = [[3.0, -1.0, -1.0, -1.0], [-1.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 1.0]];
        for a in 0..4 {
            for b in 0..4 {
                assert!((g.gram[a][b] - expect[a][b]).abs() < 1e-14, "{a} {b}");
            }
        }
    }

    #[test]
    fn triangle_geometry_in_3d() {
        let v = [[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [0.0, 2.0, 1.0]];
        let g = simplex_geometry(&v, &[0, 1, 2], 0).unwrap();
        assert!((g.measure - 2.0).abs() < 1e-14);
        assert!((g.gram[1][1] - 0.25).abs() < 1e-15);
        assert!((g.gram[0][0] - 0.5).abs() < 1e-15);
    }

    #[test]
    fn degenerate_elements_are_errors() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert!(simplex_geometry(&v, &[0, 1, 2], 3).is_err());
        assert!(simplex_geometry(&v, &[0, 1, 2, 3], 4).is_err());
    }
}
