//! The core's main job: from a prepared mesh to control points, biharmonic coordinates for every
//! vertex (W), and W interpolated to an area-uniform surface sample (W_pc).

use crate::bihar::{biharmonic_coordinates, Elements};
use crate::embed::lattice::{Lattice, LatticeReport, DEFAULT_RESOLUTION};
use crate::embed::tet::tet_weights;
use crate::geometry::Vec3;
use crate::mesh::Mesh;
use crate::sampling::{farthest_point_sampling, mirror_pair_sampling, sample_surface};
use crate::{Error, Result};
use ndarray::Array2;

pub const DEFAULT_CONTROL_POINTS: usize = 50;
pub const DEFAULT_SAMPLE_POINTS: usize = 4096;

/// Where the weights are computed.
#[derive(Debug, Clone, Copy)]
pub enum Method<'a> {
    /// The volumetric lattice (default): works for any mesh.
    Lattice { resolution: usize },
    /// A tet mesh given by the caller, in the mesh's frame, whose vertices include the mesh's.
    Tet { vertices: &'a [Vec3], tets: &'a [[usize; 4]] },
    /// The triangle mesh itself (no linear precision: deform by displacements, P + W (C - C0)).
    Surface,
}

impl Default for Method<'_> {
    fn default() -> Self {
        Method::Lattice { resolution: DEFAULT_RESOLUTION }
    }
}

#[derive(Debug, Clone)]
pub enum ControlPoints {
    /// This many, by farthest point sampling.
    Count(usize),
    /// This many, by farthest point sampling in mirror pairs about X = 0 (for models with
    /// mirror-symmetric handles).
    MirrorPairs(usize),
    /// These vertices, in this order.
    Vertices(Vec<usize>),
}

impl ControlPoints {
    /// `count` sampled points, in mirror pairs or not.
    pub fn sampled(count: usize, mirror_pairs: bool) -> ControlPoints {
        if mirror_pairs {
            ControlPoints::MirrorPairs(count)
        } else {
            ControlPoints::Count(count)
        }
    }
}

#[derive(Debug, Clone)]
pub struct WeightOptions<'a> {
    pub method: Method<'a>,
    pub control_points: ControlPoints,
    /// Surface samples (p).
    pub points: usize,
    /// Seeds the surface sample.
    pub seed: u64,
}

impl Default for WeightOptions<'_> {
    fn default() -> Self {
        WeightOptions {
            method: Method::default(),
            control_points: ControlPoints::Count(DEFAULT_CONTROL_POINTS),
            points: DEFAULT_SAMPLE_POINTS,
            seed: 0,
        }
    }
}

/// The steps of `compute_weights`, reported as they start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    ControlPoints,
    Embedding,
    Solve,
    Interpolate,
    SurfaceSamples,
}

impl Stage {
    pub fn describe(self) -> &'static str {
        match self {
            Stage::ControlPoints => "placing control points",
            Stage::Embedding => "building the volumetric embedding",
            Stage::Solve => "solving for biharmonic coordinates",
            Stage::Interpolate => "interpolating weights to the vertices",
            Stage::SurfaceSamples => "sampling the surface",
        }
    }
}

pub struct Weights {
    /// Vertex index of each control point (c).
    pub control_points: Vec<usize>,
    /// C0 (c x 3): the control positions the weights reproduce (W C0 = V for lattice and tet).
    pub control_positions: Vec<Vec3>,
    /// W (n x c).
    pub weights: Array2<f64>,
    /// Surface samples (p x 3) and their weights W_pc (p x c).
    pub points: Vec<Vec3>,
    pub point_weights: Array2<f64>,
    /// Set for the lattice method.
    pub lattice: Option<LatticeReport>,
}

pub fn compute_weights(mesh: &Mesh, options: &WeightOptions<'_>) -> Result<Weights> {
    compute_weights_with_progress(mesh, options, &mut |_| {})
}

pub fn compute_weights_with_progress(
    mesh: &Mesh,
    options: &WeightOptions<'_>,
    on_stage: &mut dyn FnMut(Stage),
) -> Result<Weights> {
    if mesh.faces.is_empty() {
        return Err(Error::InvalidMesh(format!(
            "the mesh has no faces ({} loose vertices): meta-handles need a surface",
            mesh.vertices.len()
        )));
    }
    check_mesh(mesh)?;
    check_sizes(mesh, options)?;
    on_stage(Stage::ControlPoints);
    let control_points = match &options.control_points {
        ControlPoints::Count(c) => farthest_point_sampling(&mesh.vertices, &mesh.faces, *c)?,
        ControlPoints::MirrorPairs(c) => mirror_pair_sampling(&mesh.vertices, &mesh.faces, *c)?,
        ControlPoints::Vertices(v) => checked_control_vertices(v, mesh.vertices.len())?,
    };
    let (weights, control_positions, lattice) = match options.method {
        Method::Lattice { resolution } => {
            on_stage(Stage::Embedding);
            let lattice = Lattice::build(&mesh.vertices, &mesh.faces, &control_points, resolution)?;
            on_stage(Stage::Solve);
            let w_nodes = biharmonic_coordinates(&lattice.nodes, Elements::Tets(&lattice.tets), &lattice.handles)?;
            on_stage(Stage::Interpolate);
            let w = lattice.interpolate(&w_nodes, &mesh.vertices);
            let c0 = lattice.handles.iter().map(|&h| lattice.nodes[h]).collect();
            (w, c0, Some(lattice.report))
        }
        Method::Tet { vertices, tets } => {
            on_stage(Stage::Solve);
            let t = tet_weights(&mesh.vertices, vertices, tets, &control_points)?;
            (t.weights, t.control_positions, None)
        }
        Method::Surface => {
            if let Some(v) = loose_vertex(mesh) {
                return Err(Error::InvalidMesh(format!(
                    "vertex {v} is on no face: the surface method needs every vertex on the \
                     surface (the lattice method handles loose vertices)"
                )));
            }
            on_stage(Stage::Solve);
            let w = biharmonic_coordinates(&mesh.vertices, Elements::Triangles(&mesh.faces), &control_points)?;
            let c0 = control_points.iter().map(|&v| mesh.vertices[v]).collect();
            (w, c0, None)
        }
    };
    on_stage(Stage::SurfaceSamples);
    let samples = sample_surface(&mesh.vertices, &mesh.faces, options.points, options.seed)?;
    let point_weights = samples.interpolate(&mesh.faces, &weights);
    crate::finite::check("the weights", &weights)?;
    crate::finite::check("the surface samples' weights", &point_weights)?;
    crate::finite::check_points("the control positions", &control_positions)?;
    crate::finite::check_points("the surface samples", &samples.points)?;
    Ok(Weights { control_points, control_positions, weights, points: samples.points, point_weights, lattice })
}

/// The counts asked for, bounded, and W (n x c) and W_pc (p x c) within free memory.
fn check_sizes(mesh: &Mesh, options: &WeightOptions<'_>) -> Result<()> {
    use crate::limits::{check_count, check_free_memory, MAX_CONTROL_POINTS, MAX_POINTS};
    check_count("points", options.points, MAX_POINTS)?;
    let c = match &options.control_points {
        ControlPoints::Count(c) | ControlPoints::MirrorPairs(c) => *c,
        ControlPoints::Vertices(v) => v.len(),
    };
    check_count("control points", c, MAX_CONTROL_POINTS)?;
    let (n, p) = (mesh.vertices.len() as u64, options.points as u64);
    check_free_memory(
        &format!("weights for {n} vertices and {p} points over {c} control points"),
        (n + p) * c as u64 * 8 * 2,
        "use fewer control points or points",
    )
}

/// Meshes from `mesh::prepare` pass; arrays handed in directly (Python, Blender) are checked.
fn check_mesh(mesh: &Mesh) -> Result<()> {
    let n = mesh.vertices.len();
    if let Some(i) = mesh.vertices.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(Error::InvalidMesh(format!("vertex {i} has a non-finite coordinate")));
    }
    if let Some((f, v)) = mesh.faces.iter().enumerate().find_map(|(f, t)| t.iter().find(|&&v| v >= n).map(|&v| (f, v)))
    {
        return Err(Error::InvalidMesh(format!("face {f} uses vertex {v}, out of range ({n} vertices)")));
    }
    Ok(())
}

fn checked_control_vertices(v: &[usize], n: usize) -> Result<Vec<usize>> {
    let mut seen = std::collections::HashSet::new();
    for (j, &x) in v.iter().enumerate() {
        if x >= n {
            return Err(Error::InvalidArgument(format!(
                "control point {j} is vertex {x}, out of range ({n} vertices)"
            )));
        }
        if !seen.insert(x) {
            return Err(Error::InvalidArgument(format!("vertex {x} is given as a control point twice")));
        }
    }
    Ok(v.to_vec())
}

fn loose_vertex(mesh: &Mesh) -> Option<usize> {
    let mut used = vec![false; mesh.vertices.len()];
    for &v in mesh.faces.as_flattened() {
        used[v] = true;
    }
    used.iter().position(|u| !u)
}
