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
    // Work on the vertices the tets use, so unreferenced ones cannot make the system singular.
    let mut compact = vec![usize::MAX; tet_vertices.len()];
    let mut used = Vec::new();
    for &v in tets.as_flattened() {
        if compact[v] == usize::MAX {
            compact[v] = used.len();
            used.push(v);
        }
    }
    // Tet generators number vertices in insertion order, scattered in space; numbered along a
    // space-filling curve instead, neighbours sit close in memory while the system is built.
    spatial_sort(&mut used, tet_vertices);
    for (k, &v) in used.iter().enumerate() {
        compact[v] = k;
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
                Error::InvalidArgument(format!(
                    "control point vertex {v} is out of range ({} vertices)",
                    vertices.len()
                ))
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

/// Orders vertices along a Morton (Z-order) curve of their positions, ties by index.
fn spatial_sort(vertices: &mut [usize], positions: &[Vec3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in vertices.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(positions[v][k]);
            hi[k] = hi[k].max(positions[v][k]);
        }
    }
    let cells = (1u64 << 21) as f64;
    let code = |p: Vec3| -> u64 {
        let mut c = 0u64;
        for k in 0..3 {
            let q = ((p[k] - lo[k]) / (hi[k] - lo[k]).max(f64::MIN_POSITIVE) * cells).clamp(0.0, cells - 1.0) as u64;
            c |= spread_bits(q) << k;
        }
        c
    };
    vertices.sort_by_cached_key(|&v| (code(positions[v]), v));
}

/// The low 21 bits of x, moved to every third bit.
fn spread_bits(x: u64) -> u64 {
    let mut x = x & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}
