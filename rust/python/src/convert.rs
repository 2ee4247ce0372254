//! numpy <-> core types. Inputs accept any array-like (lists, float32, int32...), converted
//! once; outputs are float64 and int64 arrays that own their data.

use metahandles::geometry::Vec3;
use metahandles::mesh::Mesh;
use ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::conversion::FromPyObjectOwned;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub type Points<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;

/// An index array as numpy casts it to int64, with what the cast hid: numpy truncates floats
/// (a face [0.5, 1, 2] became [0, 1, 2]) and wraps unsigned values past int64 (2^64-1 became
/// -1). `problem` says so, and the functions that take the indices report it with their name.
pub struct IndexArray<'py, A> {
    array: A,
    problem: Option<String>,
    marker: std::marker::PhantomData<&'py ()>,
}

pub type IndexRows<'py> = IndexArray<'py, PyArrayLike2<'py, i64, AllowTypeChange>>;
pub type Indices<'py> = IndexArray<'py, PyArrayLike1<'py, i64, AllowTypeChange>>;

impl<'a, 'py, A: FromPyObjectOwned<'py>> FromPyObject<'a, 'py> for IndexArray<'py, A> {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let array: A = obj.extract().map_err(Into::into)?;
        Ok(IndexArray { array, problem: cast_problem(&obj)?, marker: std::marker::PhantomData })
    }
}

impl<A> IndexArray<'_, A> {
    pub fn array(&self) -> &A {
        &self.array
    }

    fn checked(&self, name: &str) -> PyResult<&A> {
        match &self.problem {
            Some(problem) => Err(PyValueError::new_err(format!("{name} {problem}"))),
            None => Ok(&self.array),
        }
    }
}

/// What casting `obj` to int64 would change: a value that is not a whole number, or an unsigned
/// one past int64. None for integer arrays within int64 (and for anything numpy cannot read as
/// numbers, whose error the cast itself gives).
fn cast_problem(obj: &Borrowed<'_, '_, PyAny>) -> PyResult<Option<String>> {
    let numpy = obj.py().import("numpy")?;
    let Ok(values) = numpy.call_method1("asarray", (obj,)) else { return Ok(None) };
    let kind: String = values.getattr("dtype")?.getattr("kind")?.extract()?;
    let flat = values.call_method0("ravel")?;
    match kind.as_str() {
        "f" => {
            let floats: Vec<f64> = flat.call_method0("tolist")?.extract()?;
            Ok(floats
                .into_iter()
                .find(|x| x.fract() != 0.0 || !x.is_finite())
                .map(|x| format!("holds {x}, not a whole number: indices must be integers (give an integer array)")))
        }
        "u" => {
            let largest: u64 = if flat.len()? == 0 { 0 } else { flat.call_method0("max")?.extract()? };
            Ok((largest > i64::MAX as u64).then(|| format!("holds index {largest}, larger than any array can have")))
        }
        _ => Ok(None),
    }
}

pub fn points(name: &str, a: &Points<'_>) -> PyResult<Vec<Vec3>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(PyValueError::new_err(format!("{name} must have shape (n, 3), got {:?}", v.shape())));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

pub fn index_rows<const N: usize>(name: &str, a: &IndexRows<'_>) -> PyResult<Vec<[usize; N]>> {
    let v = a.checked(name)?.as_array();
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

/// A triangle mesh's `vertices` (n, 3) and `faces` (m, 3), every face index below n.
pub fn triangle_mesh(vertices: &Points<'_>, faces: &IndexRows<'_>) -> PyResult<Mesh> {
    let mesh = Mesh { vertices: points("vertices", vertices)?, faces: index_rows::<3>("faces", faces)? };
    let n = mesh.vertices.len();
    match mesh.faces.iter().flatten().find(|&&v| v >= n) {
        Some(v) => Err(PyValueError::new_err(format!("faces use vertex {v} but there are only {n} vertices"))),
        None => Ok(mesh),
    }
}

pub fn indices(name: &str, a: &Indices<'_>) -> PyResult<Vec<usize>> {
    a.checked(name)?.as_array().iter().map(|&x| index(name, x)).collect()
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

/// A report of counts (a struct of usize fields) as a dict of Python ints, one key per field, so
/// the dict cannot fall out of step with the struct.
pub fn counts_dict<'py>(py: Python<'py>, report: &impl serde::Serialize) -> PyResult<Bound<'py, PyDict>> {
    let fields = match serde_json::to_value(report) {
        Ok(serde_json::Value::Object(fields)) => fields,
        _ => return Err(PyValueError::new_err("a report did not serialize to named fields")),
    };
    let d = PyDict::new(py);
    for (name, count) in fields {
        d.set_item(name, count.as_u64())?;
    }
    Ok(d)
}
