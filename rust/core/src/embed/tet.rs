//! The `tet` method: biharmonic coordinates on a tet mesh the caller made (e.g. fTetWild), whose
//! vertices include the surface's. This is the authors' pipeline and the parity path with libigl.

use crate::bihar::{biharmonic_coordinates, Elements};
use crate::geometry::{cross, dot, sub, Vec3};
use crate::{Error, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use ndarray::Array2;

/// Surface vertices must coincide with tet vertices up to this distance (the mesh is
/// normalized into the unit sphere; fTetWild's surface output matches to ~1e-16).
pub const SNAP_TOLERANCE: f64 = 1e-6;

pub struct TetWeights {
    /// n x c, one row per surface vertex.
    pub weights: Array2<f64>,
    pub control_positions: Vec<Vec3>,
    /// The tet vertex each surface vertex coincides with.
    pub tet_vertex_of: Vec<usize>,
}

pub fn tet_weights(
    vertices: &[Vec3],
    tet_vertices: &[Vec3],
    tets: &[[usize; 4]],
    control_vertices: &[usize],
) -> Result<TetWeights> {
    if tets.is_empty() {
        return Err(Error::InvalidMesh("the tet mesh has no tetrahedra".into()));
    }
    if let Some(t) = tets.iter().position(|t| t.iter().any(|&v| v >= tet_vertices.len())) {
        return Err(Error::InvalidMesh(format!(
            "tet {t} uses a vertex out of range ({} tet vertices)",
            tet_vertices.len()
        )));
    }
    // Work on the vertices the tets use, in their order, so unreferenced ones cannot make the
    // system singular.
    let mut compact = vec![usize::MAX; tet_vertices.len()];
    let mut used = Vec::new();
    for &v in tets.as_flattened() {
        if compact[v] == usize::MAX {
            compact[v] = used.len();
            used.push(v);
        }
    }
    let points: Vec<Vec3> = used.iter().map(|&v| tet_vertices[v]).collect();
    let elements: Vec<[usize; 4]> = tets.iter().map(|t| orient_positive(&points, t.map(|v| compact[v]))).collect();

    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points)
        .map_err(|e| Error::InvalidMesh(format!("cannot index the tet vertices: {e:?}")))?;
    let mut tet_vertex_of = Vec::with_capacity(vertices.len());
    for (i, x) in vertices.iter().enumerate() {
        let nearest = tree.query(x).nearest_one::<SquaredEuclidean<f64>>().execute();
        let d = nearest.distance.sqrt();
        if !(d <= SNAP_TOLERANCE) {
            return Err(Error::InvalidMesh(format!(
                "surface vertex {i} is {d:.3e} away from the nearest tet vertex: the tet mesh must \
                 contain the surface's vertices (use fTetWild's surface output, x.mesh__sf.obj, as the mesh)"
            )));
        }
        tet_vertex_of.push(nearest.item as usize);
    }
    let handles: Vec<usize> = control_vertices
        .iter()
        .map(|&v| {
            tet_vertex_of.get(v).copied().ok_or_else(|| {
                Error::InvalidArgument(format!("control point vertex {v} is out of range ({} vertices)", vertices.len()))
            })
        })
        .collect::<Result<_>>()?;
    let w = biharmonic_coordinates(&points, Elements::Tets(&elements), &handles)?;
    let weights = w.select(ndarray::Axis(0), &tet_vertex_of);
    let control_positions = handles.iter().map(|&h| points[h]).collect();
    let tet_vertex_of = tet_vertex_of.iter().map(|&k| used[k]).collect();
    Ok(TetWeights { weights, control_positions, tet_vertex_of })
}

/// libigl's CR mass uses the signed volume -(a-d)·((b-d)×(c-d))/6 and needs it positive.
pub fn orient_positive(points: &[Vec3], t: [usize; 4]) -> [usize; 4] {
    let [a, b, c, d] = t.map(|i| points[i]);
    if -dot(sub(a, d), cross(sub(b, d), sub(c, d))) < 0.0 {
        [t[1], t[0], t[2], t[3]]
    } else {
        t
    }
}
