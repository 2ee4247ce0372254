//! Pull for Python (metahandles::fit::pull): slider values that bring vertices of a linear rig
//! to target positions, for scripts outside Blender and for the extension's Pull tool.

use crate::errors::to_py;
use metahandles::fit::pull::{floor_targets, DragStart, Rig, Target};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike1, PyArrayLike2, PyArrayLike3, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

type Floats1<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;
type Floats2<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;
type Floats3<'py> = PyArrayLike3<'py, f64, AllowTypeChange>;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(drag_start, m)?)?;
    m.add_function(wrap_pyfunction!(pull, m)?)?;
    Ok(())
}

/// What a drag needs of the whole rig at `values`, found once: the floor contacts (vertices
/// within 1 % of the height above the lowest point that some slider moves up or down), their
/// heights, and the shape's diagonal. Pass it to `pull` as `start` while the drag lasts.
#[pyfunction]
fn drag_start<'py>(
    py: Python<'py>,
    basis: Floats2<'py>,
    offsets: Floats3<'py>,
    ranges: Floats2<'py>,
    values: Floats1<'py>,
) -> PyResult<Bound<'py, PyDict>> {
    let (basis, offsets, ranges) = (basis.as_array(), offsets.as_array(), ranges.as_array());
    let rig = Rig::new(basis, offsets, ranges).map_err(to_py)?;
    let values = values.as_array().to_vec();
    let start = py.detach(|| rig.drag_start(&values)).map_err(to_py)?;
    let d = PyDict::new(py);
    let vertices: Vec<i64> = start.floor.iter().map(|t| t.vertex as i64).collect();
    let heights: Vec<f64> = start.floor.iter().map(|t| t.position[2]).collect();
    d.set_item("floor_vertices", vertices.into_pyarray(py))?;
    d.set_item("floor_heights", heights.into_pyarray(py))?;
    d.set_item("diagonal", start.diagonal)?;
    Ok(d)
}

/// Slider values within the hard limits that bring `vertices` (t,) of the rig closest to
/// `targets` (t, 3), each weighted by `weights` ((t,) or (t, 3) per axis; default 1), with a
/// small pull towards the current `values` (k,) and a penalty for leaving the plausible
/// `ranges` (k, 2); the floor contacts keep their height. The rig is `basis` (n, 3) and
/// `offsets` (k, n, 3) per unit value. `start` is `drag_start`'s dict (default: found here,
/// reading the whole rig); the solve itself reads only the rows of the vertices it pulls.
#[pyfunction]
#[pyo3(signature = (basis, offsets, ranges, values, vertices, targets, weights=None, *, start=None))]
#[allow(clippy::too_many_arguments)]
fn pull<'py>(
    py: Python<'py>,
    basis: Floats2<'py>,
    offsets: Floats3<'py>,
    ranges: Floats2<'py>,
    values: Floats1<'py>,
    vertices: crate::convert::Indices<'py>,
    targets: Floats2<'py>,
    weights: Option<PyArrayLikeDyn<'py, f64, AllowTypeChange>>,
    start: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (basis, offsets, ranges) = (basis.as_array(), offsets.as_array(), ranges.as_array());
    let rig = Rig::new(basis, offsets, ranges).map_err(to_py)?;
    let values = values.as_array().to_vec();
    let vertices = crate::convert::indices("vertices", &vertices)?;
    let positions = crate::convert::points("targets", &targets)?;
    if positions.len() != vertices.len() {
        return Err(PyValueError::new_err(format!(
            "{} vertices but {} targets: give one target per vertex",
            vertices.len(),
            positions.len()
        )));
    }
    let axis_weights = axis_weights(weights, vertices.len())?;
    let targets: Vec<Target> = (0..vertices.len())
        .map(|i| Target { vertex: vertices[i], position: positions[i], weight: axis_weights[i] })
        .collect();
    let start = match start {
        Some(d) => given_start(&d)?,
        None => py.detach(|| rig.drag_start(&values)).map_err(to_py)?,
    };
    let pulled = py.detach(|| rig.pull(&values, &targets, &start)).map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("values", pulled.values.into_pyarray(py))?;
    d.set_item("past_soft", pulled.past_soft.into_pyarray(py))?;
    d.set_item("distances", pulled.distances.into_pyarray(py))?;
    d.set_item("floor_contacts", start.floor.len())?;
    Ok(d)
}

/// Per-target weights as one per axis: none (1), one per target, or three per target.
fn axis_weights(weights: Option<PyArrayLikeDyn<'_, f64, AllowTypeChange>>, t: usize) -> PyResult<Vec<[f64; 3]>> {
    let Some(w) = weights else { return Ok(vec![[1.0; 3]; t]) };
    let w = w.as_array();
    match w.shape() {
        [n] if *n == t => Ok(w.iter().map(|&x| [x; 3]).collect()),
        [n, 3] if *n == t => Ok(w.outer_iter().map(|r| [r[0], r[1], r[2]]).collect()),
        shape => Err(PyValueError::new_err(format!("weights must be ({t},) or ({t}, 3), not {shape:?}"))),
    }
}

/// `drag_start`'s dict back into the core's form.
fn given_start(d: &Bound<'_, PyDict>) -> PyResult<DragStart> {
    let item = |k: &str| {
        d.get_item(k)?.ok_or_else(|| PyValueError::new_err(format!("start has no {k:?}: pass drag_start's dict")))
    };
    let vertices: Vec<i64> = item("floor_vertices")?.extract()?;
    let heights: Vec<f64> = item("floor_heights")?.extract()?;
    let diagonal: f64 = item("diagonal")?.extract()?;
    if vertices.len() != heights.len() || !(diagonal.is_finite() && diagonal > 0.0) {
        return Err(PyValueError::new_err(
            "start's floor vertices, heights and diagonal do not fit: pass drag_start's dict",
        ));
    }
    let contacts = vertices
        .iter()
        .zip(&heights)
        .map(|(&v, &z)| {
            let vertex = usize::try_from(v).map_err(|_| PyValueError::new_err(format!("start holds vertex {v}")))?;
            Ok((vertex, z))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let floor = floor_targets(&contacts);
    Ok(DragStart { floor, diagonal })
}
