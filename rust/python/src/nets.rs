//! The networks from Python: model files, meta-handles of a prepared shape, fitting a source to
//! a target. Arrays are converted once, the work runs with the GIL released.

use crate::convert::{points, points_array, Points};
use crate::errors::to_py;
use metahandles::nets::infer::{FitResult, HandlesResult};
use metahandles::nets::io::model_file;
use metahandles::nets::io::torch_import::import_checkpoint as import;
use metahandles::nets::{GeneratorConfig, Model as CoreModel, ModelMetadata, ShapeInput};
use ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::path::PathBuf;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(load_model, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_models, m)?)?;
    m.add_function(wrap_pyfunction!(model_metadata, m)?)?;
    m.add_function(wrap_pyfunction!(global_handles, m)?)?;
    m.add_function(wrap_pyfunction!(init_model, m)?)?;
    m.add_function(wrap_pyfunction!(import_checkpoint, m)?)?;
    Ok(())
}

type Weights<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;

/// A loaded model: MetaHandleNet + DeformNet in eval mode, and the file's shape prior (None
/// for fresh or imported models).
#[pyclass(frozen, module = "metahandles")]
pub struct Model {
    pub(crate) inner: CoreModel,
}

/// A shape's arrays, owned, so the GIL can be released while the networks run.
struct Shape {
    points: Vec<[f64; 3]>,
    weights: Array2<f64>,
    controls: Vec<[f64; 3]>,
    floor: Option<Array2<f64>>,
}

impl Shape {
    fn new(p: &Points<'_>, w: &Weights<'_>, c: &Points<'_>, floor: Option<Weights<'_>>) -> PyResult<Shape> {
        Ok(Shape {
            points: points("points", p)?,
            weights: w.as_array().to_owned(),
            controls: points("control_positions", c)?,
            floor: floor.map(|f| f.as_array().to_owned()),
        })
    }

    fn input(&self) -> ShapeInput<'_> {
        let input = ShapeInput {
            points: &self.points,
            point_weights: self.weights.view(),
            control_positions: &self.controls,
            floor_weights: None,
        };
        match &self.floor {
            Some(f) => input.with_floor(f.view()),
            None => input,
        }
    }
}

fn handles_dict<'py>(py: Python<'py>, h: HandlesResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("handles", h.handles.into_pyarray(py))?;
    d.set_item("ranges", h.ranges.into_pyarray(py))?;
    Ok(d)
}

type FitFn = fn(&CoreModel, ShapeInput<'_>, &[[f64; 3]]) -> metahandles::Result<FitResult>;

impl Model {
    /// One of the core's fits on a (source, target) pair, the GIL released, as a dict.
    fn fit_pair<'py>(
        &self,
        py: Python<'py>,
        p: [Points<'py>; 3],
        w: Weights<'py>,
        floor: Option<Weights<'py>>,
        how: FitFn,
    ) -> PyResult<Bound<'py, PyDict>> {
        let [points, controls, target] = p;
        let s = Shape::new(&points, &w, &controls, floor)?;
        let t = crate::convert::points("target_points", &target)?;
        let f = py.detach(|| how(&self.inner, s.input(), &t)).map_err(to_py)?;
        fit_dict(py, f)
    }
}

fn fit_dict(py: Python<'_>, f: FitResult) -> PyResult<Bound<'_, PyDict>> {
    let d = handles_dict(py, HandlesResult { handles: f.handles, ranges: f.ranges })?;
    d.set_item("coefficients", f.coefficients.into_pyarray(py))?;
    d.set_item("global_coefficients", f.global_coefficients.into_pyarray(py))?;
    d.set_item("distance_before", f.distance_before)?;
    d.set_item("distance_after", f.distance_after)?;
    d.set_item("deformed_controls", points_array(py, &f.deformed_controls))?;
    d.set_item("deformed_points", points_array(py, &f.deformed_points))?;
    Ok(d)
}

#[pymethods]
impl Model {
    /// The model file's metadata: strings, with the counts as ints.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metadata_dict(py, &self.inner.metadata)
    }

    /// Whether the model's handles are mirror-symmetric, so that its shapes' control points
    /// should come in mirror pairs (`compute_weights(..., mirror_pairs=True)`).
    #[getter]
    fn mirror_pairs(&self) -> bool {
        self.inner.generator.meta.layout().mirror
    }

    /// Meta-handles (m, c, 3) and ranges (m, 2: L, R) of a shape: surface points (p, 3), their
    /// weights (p, c), control positions (c, 3), in the normalized frame. `floor_weights` (f, c):
    /// the weight rows of the mesh's floor contacts (`floor_rows`), which a model whose handles
    /// keep the floor (`keeps_floor`) then keeps exactly; without them, those among the points.
    #[pyo3(signature = (points, point_weights, control_positions, floor_weights=None))]
    fn predict_handles<'py>(
        &self,
        py: Python<'py>,
        points: Points<'py>,
        point_weights: Weights<'py>,
        control_positions: Points<'py>,
        floor_weights: Option<Weights<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = Shape::new(&points, &point_weights, &control_positions, floor_weights)?;
        let h = py.detach(|| self.inner.predict_handles(s.input())).map_err(to_py)?;
        handles_dict(py, h)
    }

    /// Fits the source shape to the target's surface points (q, 3): the coefficients of the
    /// learned handles (m,) and of the global handles (3,: wider, deeper, taller) that
    /// minimize the symmetric Chamfer distance inside the sliders' hard limits, the source's
    /// handles and ranges, its deformed control points and surface points, and the Chamfer
    /// distance before and after (`distance_before`, `distance_after`; normalized frame).
    /// Handles named "unused" stay at 0. The networks read the first `metadata["points"]`
    /// samples; the fit uses them all. `floor_weights` as for `predict_handles`.
    #[pyo3(signature = (points, point_weights, control_positions, target_points, floor_weights=None))]
    fn fit<'py>(
        &self,
        py: Python<'py>,
        points: Points<'py>,
        point_weights: Weights<'py>,
        control_positions: Points<'py>,
        target_points: Points<'py>,
        floor_weights: Option<Weights<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.fit_pair(py, [points, control_positions, target_points], point_weights, floor_weights, CoreModel::fit)
    }

    /// Per handle, whether it gets a slider (every handle not named "unused"): the rule the
    /// core's fit and eval follow, for the extension to follow too.
    #[getter]
    fn sliders(&self) -> Vec<bool> {
        self.inner.metadata.sliders()
    }

    /// Whether the model's handles keep the floor contacts on the floor by construction.
    #[getter]
    fn keeps_floor(&self) -> bool {
        self.inner.generator.meta.layout().floor
    }

    /// DeformNet's one-pass coefficients for the same pair (the paper's target-driven
    /// deformation, learned handles only), in the same dict as `fit`.
    #[pyo3(signature = (points, point_weights, control_positions, target_points, floor_weights=None))]
    fn predict_fit<'py>(
        &self,
        py: Python<'py>,
        points: Points<'py>,
        point_weights: Weights<'py>,
        control_positions: Points<'py>,
        target_points: Points<'py>,
        floor_weights: Option<Weights<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = [points, control_positions, target_points];
        self.fit_pair(py, p, point_weights, floor_weights, CoreModel::predict_fit)
    }

    /// Write the model (.safetensors) with its shape prior; `metadata` updates the text fields
    /// (category, training_data, training_command, metrics, created; other keys are kept as
    /// extra).
    #[pyo3(signature = (path, metadata=None))]
    fn save(&self, py: Python<'_>, path: PathBuf, metadata: Option<HashMap<String, String>>) -> PyResult<()> {
        let mut meta = self.inner.metadata.clone();
        for (k, v) in metadata.unwrap_or_default() {
            match k.as_str() {
                "category" => meta.category = v,
                "training_data" => meta.training_data = v,
                "training_command" => meta.training_command = v,
                "metrics" => meta.metrics = v,
                "created" => meta.created = v,
                "format" | "format_version" | "control_points" | "handles" | "points" | "frame" | "range_scale" => {
                    return Err(PyValueError::new_err(format!("metadata {k:?} is set by the model, not by save()")))
                }
                _ => {
                    meta.extra.insert(k, v);
                }
            }
        }
        let m = &self.inner;
        py.detach(|| metahandles::files::write(&path, &model_file::encode(&m.generator, &meta, m.prior.as_ref())?))
            .map_err(to_py)
    }

    /// Whether the model file carries a shape prior (auto frames by the model's judgment).
    #[getter]
    fn has_shape_prior(&self) -> bool {
        self.inner.prior.is_some()
    }

    fn __repr__(&self) -> String {
        let m = &self.inner.metadata;
        format!("<metahandles.Model {:?}: {} handles, {} control points>", m.category, m.handles, m.control_points)
    }
}

/// A shipped model by name (`shipped_models()`: "chair", "table") or a model file
/// (.safetensors) by path, checking its metadata and every tensor.
#[pyfunction]
fn load_model(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
    let name = path.to_string_lossy().into_owned();
    let inner = py.detach(|| CoreModel::load_named(&name)).map_err(to_py)?;
    Ok(Model { inner })
}

/// A model file's metadata (a shipped model's name or a path) from its header alone, checked as
/// `load_model` checks it: strings, with the counts as ints. Cheap: no tensor is read.
#[pyfunction]
fn model_metadata(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let name = path.to_string_lossy().into_owned();
    let m = py.detach(|| metahandles::nets::io::shipped::read_metadata(&name)).map_err(to_py)?;
    metadata_dict(py, &m)
}

fn metadata_dict<'py>(py: Python<'py>, m: &ModelMetadata) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in m.to_map() {
        d.set_item(k, v)?;
    }
    d.set_item("control_points", m.control_points)?;
    d.set_item("handles", m.handles)?;
    d.set_item("points", m.points)?;
    d.set_item("format_version", metahandles::nets::FORMAT_VERSION)?;
    Ok(d)
}

/// The names of the models built into the module.
#[pyfunction]
fn shipped_models() -> Vec<&'static str> {
    metahandles::nets::io::shipped::names()
}

/// The global handles of a shape (wider, deeper, taller, lift): offsets of its control
/// positions (4, c, 3) per unit coefficient, affine maps that the weights reproduce exactly,
/// their soft ranges (4, 2) and names. Width and depth stretch about the middle of `points`,
/// height about their lowest point, so what stands on the floor stays on it.
#[pyfunction]
fn global_handles<'py>(
    py: Python<'py>,
    points: Points<'py>,
    control_positions: Points<'py>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = crate::convert::points("points", &points)?;
    let c = crate::convert::points("control_positions", &control_positions)?;
    let (center, floor) = metahandles::fit::center_and_floor(&p);
    let g = metahandles::fit::global_handles(&c, center, floor);
    let d = PyDict::new(py);
    d.set_item("handles", g.handles.into_pyarray(py))?;
    d.set_item("ranges", g.ranges.into_pyarray(py))?;
    d.set_item("names", metahandles::fit::GLOBAL_NAMES.to_vec())?;
    Ok(d)
}

/// Fresh, untrained weights (PyTorch's default initialisation), seeded.
#[pyfunction]
#[pyo3(signature = (seed=0, control_points=50, handles=15, points=4096, category="untrained"))]
fn init_model(seed: u64, control_points: usize, handles: usize, points: usize, category: &str) -> PyResult<Model> {
    let meta = ModelMetadata { points, category: category.into(), ..Default::default() };
    let inner = CoreModel::init(GeneratorConfig { control_points, handles }, seed, meta).map_err(to_py)?;
    Ok(Model { inner })
}

/// The authors' PyTorch checkpoint (e.g. chair_15.pth), parsed without executing pickled code.
#[pyfunction]
#[pyo3(signature = (path, control_points=50, category="chair"))]
fn import_checkpoint(py: Python<'_>, path: PathBuf, control_points: usize, category: &str) -> PyResult<Model> {
    let meta = ModelMetadata { control_points, category: category.into(), ..Default::default() };
    Ok(Model { inner: py.detach(|| import(&path, meta)).map_err(to_py)? })
}
