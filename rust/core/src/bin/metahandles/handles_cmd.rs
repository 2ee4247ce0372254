//! `metahandles handles MESH --model FILE -o OUT.npz`: the weights file's arrays plus the
//! mesh's meta-handles (m x c x 3) and their ranges (m x 2, columns L and R).

use crate::npz::Npz;
use crate::progress::StageSpinner;
use crate::weights_cmd::add_weights;
use metahandles::embed::lattice::DEFAULT_RESOLUTION;
use metahandles::mesh::{self, PreparedMesh};
use metahandles::nets::infer::HandlesResult;
use metahandles::nets::{Model, ShapeInput};
use metahandles::weights::{compute_weights_with_progress, ControlPoints, Method, WeightOptions, Weights};
use metahandles::{Error, Result};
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
