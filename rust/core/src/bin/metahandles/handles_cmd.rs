//! `metahandles handles MESH --model FILE -o OUT.npz`: the weights file's arrays plus the
//! mesh's meta-handles (m x c x 3) and their ranges (m x 2, columns L and R).

use crate::npz::Npz;
use crate::progress::StageSpinner;
use crate::weights_cmd::add_weights;
use metahandles::embed::lattice::DEFAULT_RESOLUTION;
use metahandles::mesh::{self, PreparedMesh};
use metahandles::nets::infer::HandlesResult;
use metahandles::nets::{Model, ShapeInput};
use metahandles::rigid_parts::RigidParts;
use metahandles::weights::{compute_weights_with_progress, ControlPoints, Method, WeightOptions, Weights};
use metahandles::{Error, Result};
use ndarray::Array3;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where the shipped chair model lives (relative to the repository root or the extension).
pub const DEFAULT_MODEL: &str = "addon/models/chair.safetensors";

#[derive(clap::Args)]
pub struct Args {
    /// Input mesh (.obj, .off, .ply, .stl, .gltf, .glb).
    mesh: PathBuf,
    #[command(flatten)]
    common: Common,
    /// Output .npz.
    #[arg(short, long)]
    output: PathBuf,
}

/// What `handles` and `fit` share: the model and how the weights are computed.
#[derive(clap::Args)]
pub struct Common {
    /// Model file (.safetensors).
    #[arg(long, default_value = DEFAULT_MODEL)]
    pub model: PathBuf,
    /// Lattice cells along the longest side of the bounding box.
    #[arg(long, default_value_t = DEFAULT_RESOLUTION)]
    pub resolution: usize,
    /// Seed of the surface sample.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep parts rigid: each edge-connected part of the mesh moves by an affine map of itself
    /// (its handle fields projected onto them; the rig stays linear).
    #[arg(long)]
    pub rigid_parts: bool,
}

impl Common {
    pub fn load_model(&self) -> Result<Model> {
        if !self.model.exists() {
            let hint = if self.model == Path::new(DEFAULT_MODEL) {
                " (no model ships yet: train one, or pass --model FILE)"
            } else {
                ""
            };
            return Err(Error::InvalidArgument(format!("model file {} does not exist{hint}", self.model.display())));
        }
        Model::load(&self.model)
    }

    /// Weights with the model's control point and sample counts.
    pub fn weights(&self, model: &Model, prepared: &PreparedMesh, label: &Path) -> Result<Weights> {
        let options = WeightOptions {
            method: Method::Lattice { resolution: self.resolution },
            control_points: if model.generator.meta.layout().mirror {
                ControlPoints::MirrorPairs(model.metadata.control_points)
            } else {
                ControlPoints::Count(model.metadata.control_points)
            },
            points: model.metadata.points,
            seed: self.seed,
        };
        let spinner = StageSpinner::new(&label.display().to_string());
        let result = compute_weights_with_progress(&prepared.mesh, &options, &mut |s| spinner.stage(s));
        spinner.finish();
        result
    }
}

pub fn shape(w: &Weights) -> ShapeInput<'_> {
    ShapeInput { points: &w.points, point_weights: w.point_weights.view(), control_positions: &w.control_positions }
}

/// Each handle's vertex field W M_j (m x n x 3, normalized frame, welded vertex order), with
/// every part kept rigid.
fn rigid_vertex_offsets(prepared: &PreparedMesh, weights: &Weights, h: &HandlesResult) -> Result<Array3<f64>> {
    let parts = RigidParts::new(&prepared.mesh.vertices, &prepared.mesh.faces)?;
    let (m, c, _) = h.handles.dim();
    let n = prepared.mesh.vertices.len();
    let mut out = Array3::zeros((m, n, 3));
    for j in 0..m {
        let mut field: Vec<[f64; 3]> = weights
            .weights
            .rows()
            .into_iter()
            .map(|w| std::array::from_fn(|d| (0..c).map(|k| w[k] * h.handles[[j, k, d]]).sum()))
            .collect();
        parts.project(&mut field)?;
        for (i, v) in field.iter().enumerate() {
            for d in 0..3 {
                out[[j, i, d]] = v[d];
            }
        }
    }
    Ok(out)
}

pub fn add_handles(npz: &mut Npz, h: &HandlesResult) -> Result<()> {
    npz.add("handles", &h.handles)?;
    npz.add("ranges", &h.ranges)
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let model = args.common.load_model()?;
    let prepared = mesh::load(&args.mesh)?;
    let weights = args.common.weights(&model, &prepared, &args.mesh)?;
    let handles = model.predict_handles(shape(&weights))?;
    let mut npz = Npz::create(&args.output)?;
    add_weights(&mut npz, &prepared, &weights)?;
    add_handles(&mut npz, &handles)?;
    if args.common.rigid_parts {
        npz.add("vertex_offsets", &rigid_vertex_offsets(&prepared, &weights, &handles)?)?;
    }
    npz.finish()?;
    eprintln!(
        "wrote {}: {} meta-handles over {} control points, {:.2} s",
        args.output.display(),
        handles.handles.dim().0,
        weights.control_points.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
