//! `metahandles handles MESH [--model chair] -o OUT.npz`: the weights file's arrays plus the
//! mesh's meta-handles (m x c x 3) and their ranges (m x 2, columns L and R), and the global
//! handles, all in the file's frame.

use crate::frame_args::{FrameArgs, Judge};
use crate::npz::Npz;
use crate::progress::StageSpinner;
use crate::weights_cmd::add_weights;
use metahandles::embed::lattice::DEFAULT_RESOLUTION;
use metahandles::fit;
use metahandles::mesh::{self, PreparedMesh};
use metahandles::nets::infer::HandlesResult;
use metahandles::nets::{Model, ShapeInput};
use metahandles::orient::{apply, Frame};
use metahandles::rigid_parts::RigidParts;
use metahandles::weights::{compute_weights_with_progress, Method, WeightOptions, Weights};
use metahandles::Result;
use ndarray::Array3;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    #[arg(help = format!("Input mesh ({})", metahandles::mesh::Format::extensions()))]
    mesh: PathBuf,
    #[command(flatten)]
    common: Common,
    /// Output .npz.
    #[arg(short, long)]
    output: PathBuf,
}

/// What `handles` and `fit` share: the model, the mesh's frame and how the weights are computed.
#[derive(clap::Args)]
pub struct Common {
    #[command(flatten)]
    pub frame: FrameArgs,
    /// A shipped model by name (chair, table) or a model file (.safetensors).
    #[arg(long, default_value = "chair")]
    pub model: String,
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
        Model::load_named(&self.model)
    }

    /// Loads a mesh, finds its frame (printed; auto by the model's shape prior) and turns it
    /// into the models' frame.
    pub fn load_turned(&self, path: &Path, model: &Model) -> Result<(PreparedMesh, Frame)> {
        let mut prepared = mesh::load(path)?;
        let frame = self.turn(path, &mut prepared, model)?;
        Ok((prepared, frame))
    }

    /// Finds a loaded mesh's frame (printed) and turns it into the models' frame.
    pub fn turn(&self, path: &Path, prepared: &mut PreparedMesh, model: &Model) -> Result<Frame> {
        let judge = Judge { prior: model.prior.as_ref(), category: &model.metadata.category };
        let frame = self.frame.resolve(path, &prepared.mesh, &judge)?;
        apply::mesh_to_model(&mut prepared.mesh, frame);
        Ok(frame)
    }

    /// Weights with the model's control point count and `points` surface samples (at least
    /// the model's: the networks read the first ones).
    pub fn weights(&self, model: &Model, prepared: &PreparedMesh, label: &Path, points: usize) -> Result<Weights> {
        let options = WeightOptions {
            method: Method::Lattice { resolution: self.resolution },
            control_points: model.control_point_placement(),
            points: points.max(model.metadata.points),
            seed: self.seed,
        };
        let spinner = StageSpinner::new(&label.display().to_string());
        let result = compute_weights_with_progress(&prepared.mesh, &options, &mut |s| spinner.stage(s));
        spinner.finish();
        result
    }
}

/// The weight rows of the mesh's floor contacts (`floor::floor_rows`; the mesh in the models'
/// frame), which a model whose handles keep the floor keeps on it.
pub fn floor_weights(prepared: &PreparedMesh, w: &Weights) -> ndarray::Array2<f64> {
    w.weights.select(ndarray::Axis(0), &metahandles::floor::floor_rows(&prepared.mesh.vertices))
}

pub fn shape(w: &Weights) -> ShapeInput<'_> {
    ShapeInput {
        points: &w.points,
        point_weights: w.point_weights.view(),
        control_positions: &w.control_positions,
        floor_weights: None,
    }
}

/// The learned handles and ranges, and the global handles (`fit::GLOBAL_NAMES`, in that order)
/// over the same control points. `w` is in the models' frame (the global handles are built
/// there: up is Z, the floor is the lowest sample); every direction is written in the file's.
pub fn add_handles(npz: &mut Npz, h: &HandlesResult, w: &Weights, frame: Frame) -> Result<()> {
    let mut handles = h.handles.clone();
    apply::handles_to_file(&mut handles, frame);
    npz.add("handles", &handles)?;
    npz.add("ranges", &h.ranges)?;
    let (center, floor) = fit::center_and_floor(&w.points);
    let mut globals = fit::global_handles(&w.control_positions, center, floor);
    apply::handles_to_file(&mut globals.handles, frame);
    npz.add("global_handles", &globals.handles)?;
    npz.add("global_ranges", &globals.ranges)
}

/// Each handle's vertex field W M_j (m x n x 3, normalized, welded vertex order) with every
/// part kept rigid, its directions in the file's frame.
fn rigid_vertex_offsets(
    prepared: &PreparedMesh,
    weights: &Weights,
    h: &HandlesResult,
    frame: Frame,
) -> Result<Array3<f64>> {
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
            let v = frame.to_file(*v);
            for d in 0..3 {
                out[[j, i, d]] = v[d];
            }
        }
    }
    Ok(out)
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let model = args.common.load_model()?;
    let (mut prepared, frame) = args.common.load_turned(&args.mesh, &model)?;
    let mut weights = args.common.weights(&model, &prepared, &args.mesh, model.metadata.points)?;
    let floor = floor_weights(&prepared, &weights);
    let handles = model.predict_handles(shape(&weights).with_floor(floor.view()))?;
    let mut npz = Npz::create(&args.output)?;
    add_handles(&mut npz, &handles, &weights, frame)?;
    if args.common.rigid_parts {
        npz.add("vertex_offsets", &rigid_vertex_offsets(&prepared, &weights, &handles, frame)?)?;
    }
    // Everything written is in the file's frame.
    apply::mesh_to_file(&mut prepared.mesh, frame);
    apply::weights_to_file(&mut weights, frame);
    add_weights(&mut npz, &prepared, &weights, frame)?;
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
