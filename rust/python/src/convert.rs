//! numpy <-> core types. Inputs accept any array-like (lists, float32, int32...), converted
//! once; outputs are float64 and int64 arrays that own their data.

use metahandles::geometry::Vec3;
use ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub type Points<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;
pub type IndexRows<'py> = PyArrayLike2<'py, i64, AllowTypeChange>;
pub type Indices<'py> = PyArrayLike1<'py, i64, AllowTypeChange>;

pub fn points(name: &str, a: &Points<'_>) -> PyResult<Vec<Vec3>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(PyValueError::new_err(format!("{name} must have shape (n, 3), got {:?}", v.shape())));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

pub fn index_rows<const N: usize>(name: &str, a: &IndexRows<'_>) -> PyResult<Vec<[usize; N]>> {
    let v = a.as_array();
    if v.ncols() != N {
        return Err(PyValueError::new_err(format!("{name} must have shape (m, {N}), got {:?}", v.shape())));
    }
    v.rows()
        .into_iter()
        .map(|r| {
            let mut out = [0usize; N];
            for (o, &x) in out.iter_mut().zip(r.iter()) {
                *o = index(name, x)?;
            }
            Ok(out)
        })
        .collect()
}

pub fn indices(name: &str, a: &Indices<'_>) -> PyResult<Vec<usize>> {
    a.as_array().iter().map(|&x| index(name, x)).collect()
}

fn index(name: &str, x: i64) -> PyResult<usize> {
    usize::try_from(x).map_err(|_| PyValueError::new_err(format!("{name} holds a negative index ({x})")))
}

pub fn points_array<'py>(py: Python<'py>, p: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((p.len(), 3), |(i, k)| p[i][k]).into_pyarray(py)
}

pub fn rows_array<'py, const N: usize>(py: Python<'py>, r: &[[usize; N]]) -> Bound<'py, PyArray2<i64>> {
    Array2::from_shape_fn((r.len(), N), |(i, k)| r[i][k] as i64).into_pyarray(py)
}

pub fn indices_array<'py>(py: Python<'py>, r: &[usize]) -> Bound<'py, PyArray1<i64>> {
    Array1::from_iter(r.iter().map(|&i| i as i64)).into_pyarray(py)
}

/// A dict of named counts (a report's fields), as Python ints.
pub fn counts_dict<'py>(py: Python<'py>, counts: &[(&str, usize)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for &(name, count) in counts {
        d.set_item(name, count)?;
    }
    Ok(d)
}
