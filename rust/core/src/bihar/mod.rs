//! Biharmonic coordinates, libigl's formulation (`igl::biharmonic_coordinates`, k = 2): the
//! Crouzeix-Raviart version libigl actually compiles (docs/weights.md).
//!
//! For a tet (or triangle) mesh and one vertex per handle, W (n x c) minimizes
//! tr(Wᵀ A W) with A = Kᵀ M⁻¹ K, K = L P (CR Laplacian times the facet-averaging operator),
//! M⁻¹ zero on boundary facets, and W fixed to the identity on the handle rows.
//!
//! - `simplices`: per-element geometry (measure, barycentric gradients).
//! - `operator`: unique facets, the rows k_e of K and the CR masses, and the assembly of A.
//! - `wellposed`: the connected pieces of the mesh and the check that each is pinned down.
//! - `ordering`: a nested dissection order that keeps the Cholesky factor sparse.
//! - `solve`: the reduced system A_uu W_u = -A_ub, factored once with faer's sparse Cholesky.

mod operator;
mod ordering;
mod simplices;
mod solve;
mod wellposed;

pub use simplices::Elements;
pub use wellposed::{face_connected_components, Components};

use crate::{Error, Result};
use ndarray::Array2;

/// W (n x c) for point handles: `handles[j]` is the vertex whose row of W is the j-th unit row.
///
/// Every vertex must be used by some element, handles must be distinct, and every connected
/// piece of the mesh (elements joined through shared facets) must hold enough affinely
/// independent handles to determine its weights; otherwise this returns an error naming the
/// piece instead of solving a singular system.
pub fn biharmonic_coordinates(vertices: &[[f64; 3]], elements: Elements<'_>, handles: &[usize]) -> Result<Array2<f64>> {
    check_inputs(vertices, elements, handles)?;
    let op = operator::CrOperator::new(vertices, elements)?;
    wellposed::check(vertices, elements, &op, handles)?;
    solve::solve(&op, vertices, handles)
}

fn check_inputs(vertices: &[[f64; 3]], elements: Elements<'_>, handles: &[usize]) -> Result<()> {
    let n = vertices.len();
    if elements.is_empty() {
        return Err(Error::InvalidMesh("no elements to compute weights on".into()));
    }
    if handles.is_empty() {
        return Err(Error::InvalidArgument("at least one control point is needed".into()));
    }
    let mut used = vec![false; n];
    for &v in elements.flat_indices() {
        match used.get_mut(v) {
            Some(u) => *u = true,
            None => return Err(Error::InvalidMesh(format!("element index {v} is out of range ({n} vertices)"))),
        }
    }
    if let Some(v) = used.iter().position(|u| !u) {
        return Err(Error::InvalidMesh(format!("vertex {v} is used by no element")));
    }
    let mut seen = vec![false; n];
    for (j, &h) in handles.iter().enumerate() {
        let slot = seen.get_mut(h).ok_or_else(|| {
            Error::InvalidArgument(format!("control point {j} is vertex {h}, out of range ({n} vertices)"))
        })?;
        if *slot {
            return Err(Error::InvalidArgument(format!("vertex {h} is given as a control point twice")));
        }
        *slot = true;
    }
    Ok(())
}
