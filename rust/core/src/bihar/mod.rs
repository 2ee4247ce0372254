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
use rayon::prelude::*;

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
    check_distinct_elements(elements)?;
    check_scale(vertices)?;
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

/// The widest extent of the vertices that the element geometry holds in double precision: a
/// tet's Gram determinant grows as its edge length to the 6th power, so at 1e100 it overflows
/// and at 1e-100 it vanishes, and every element would be called degenerate.
const SCALE_RANGE: (f64, f64) = (1e-40, 1e40);

/// Finite coordinates whose extent lies in `SCALE_RANGE`, else an error that names the scale.
fn check_scale(vertices: &[[f64; 3]]) -> Result<()> {
    if let Some(v) = vertices.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
        return Err(Error::InvalidMesh(format!("vertex {v} has a non-finite coordinate")));
    }
    let extent = (0..3)
        .map(|k| {
            let (lo, hi) =
                vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[k]), hi.max(p[k])));
            hi - lo
        })
        .fold(0.0, f64::max);
    let (small, large) = SCALE_RANGE;
    if !(small..=large).contains(&extent) {
        return Err(Error::InvalidMesh(format!(
            "the vertices span {extent:.1e}, outside {small:.0e} to {large:.0e}: scale the mesh to a size near 1 \
             (its volumes would overflow or vanish in double precision)"
        )));
    }
    Ok(())
}

/// Every element once: a repeated one counts twice in the system and gives weights without
/// linear precision (|W C0 - V| of 0.68 in a review's case), with no error from the solve.
fn check_distinct_elements(elements: Elements<'_>) -> Result<()> {
    let key = |t: u32| {
        let mut key = [usize::MAX; 4];
        let element = elements.element(t as usize);
        key[..element.len()].copy_from_slice(element);
        key.sort_unstable();
        (key, t)
    };
    // Sorted as a permutation of u32s with the keys recomputed, not as (key, index) pairs: a
    // lattice's millions of tets would otherwise hold 40 bytes each for the check alone.
    let count = u32::try_from(elements.len())
        .map_err(|_| Error::InvalidMesh(format!("{} elements are more than this can take", elements.len())))?;
    let mut order: Vec<u32> = (0..count).collect();
    order.par_sort_unstable_by_key(|&t| key(t));
    match order.windows(2).find(|w| key(w[0]).0 == key(w[1]).0) {
        Some(w) => Err(Error::InvalidMesh(format!(
            "element {} repeats element {} (the same vertices): give each element once",
            w[1], w[0]
        ))),
        None => Ok(()),
    }
}
