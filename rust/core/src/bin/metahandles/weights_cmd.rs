//! `metahandles weights MESH -o OUT.npz`: the public interface scripts rely on.

use crate::frame_args::{FrameArgs, Judge};
use crate::npz::Npz;
use crate::progress::StageSpinner;
use clap::ValueEnum;
use metahandles::embed::lattice::DEFAULT_RESOLUTION;
use metahandles::mesh::{self, PreparedMesh, TetMesh};
use metahandles::nets::Model;
use metahandles::orient::{apply, Frame};
use metahandles::weights::{
    compute_weights_with_progress, ControlPoints, Method, WeightOptions, Weights, DEFAULT_CONTROL_POINTS,
    DEFAULT_SAMPLE_POINTS,
};
use metahandles::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Clone, Copy, ValueEnum)]
pub enum MethodName {
    Lattice,
    Tet,
    Surface,
}

#[derive(clap::Args)]
pub struct Args {
    #[arg(help = format!("Input mesh ({})", metahandles::mesh::Format::extensions()))]
    mesh: PathBuf,
    /// Output .npz.
    #[arg(short, long)]
    output: PathBuf,
    #[arg(long, value_enum, default_value = "lattice")]
    method: MethodName,
    /// Tet mesh (MEDIT .mesh, e.g. fTetWild's output) for --method tet, in MESH's frame, whose
    /// vertices include MESH's.
    #[arg(long)]
    tet: Option<PathBuf>,
    /// Number of control points (farthest point sampling over the mesh's edges).
    #[arg(long, default_value_t = DEFAULT_CONTROL_POINTS)]
    control_points: usize,
    /// Place the control points in mirror pairs about X = 0 (for models with mirror-symmetric handles).
    #[arg(long)]
    mirror_pairs: bool,
    /// Lattice cells along the longest side of the bounding box (--method lattice).
    #[arg(long, default_value_t = DEFAULT_RESOLUTION)]
    resolution: usize,
    /// Surface samples.
    #[arg(long, default_value_t = DEFAULT_SAMPLE_POINTS)]
    points: usize,
    /// Seed of the surface sample.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print how long each stage took.
    #[arg(long)]
    timings: bool,
    #[command(flatten)]
    frame: FrameArgs,
    /// A shipped model by name (chair, table) or a model file, whose shape prior tells the frame
    /// when --up or --front is auto (without one: heuristics).
    #[arg(long)]
    model: Option<String>,
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let mut prepared = mesh::load(&args.mesh)?;
    let model = args.model.as_deref().map(Model::load_named).transpose()?;
    let judge = Judge {
        prior: model.as_ref().and_then(|m| m.prior.as_ref()),
        category: model.as_ref().map_or("", |m| &m.metadata.category),
    };
    let frame = args.frame.resolve(&args.mesh, &prepared.mesh, &judge)?;
    apply::mesh_to_model(&mut prepared.mesh, frame);
    let tet = match &args.tet {
        Some(path) if matches!(args.method, MethodName::Tet) => Some(normalized_tets(path, &prepared, frame)?),
        Some(_) => return Err(Error::InvalidArgument("--tet is only used with --method tet".into())),
        None => None,
    };
    let method = match args.method {
        MethodName::Lattice => Method::Lattice { resolution: args.resolution },
        MethodName::Surface => Method::Surface,
        MethodName::Tet => {
            let t = tet.as_ref().ok_or_else(|| Error::InvalidArgument("--method tet needs --tet TET.mesh".into()))?;
            Method::Tet { vertices: &t.vertices, tets: &t.tets }
        }
    };
    let options = WeightOptions {
        method,
        control_points: ControlPoints::sampled(args.control_points, args.mirror_pairs),
        points: args.points,
        seed: args.seed,
    };
    let loaded = start.elapsed().as_secs_f64();
    let spinner = StageSpinner::new(&args.mesh.display().to_string());
    let mut marks = vec![("reading", 0.0), ("", loaded)];
    let result = compute_weights_with_progress(&prepared.mesh, &options, &mut |s| {
        spinner.stage(s);
        marks.push((s.describe(), start.elapsed().as_secs_f64()));
    });
    spinner.finish();
    let mut weights = result?;
    marks.push(("writing", start.elapsed().as_secs_f64()));
    apply::mesh_to_file(&mut prepared.mesh, frame);
    apply::weights_to_file(&mut weights, frame);
    write(&args.output, &prepared, &weights, frame)?;
    if args.timings {
        marks.push(("", start.elapsed().as_secs_f64()));
        for pair in marks.windows(2).filter(|p| !p[0].0.is_empty()) {
            eprintln!("{:>40}: {:.3} s", pair[0].0, pair[1].1 - pair[0].1);
        }
    }
    let lattice =
        weights.lattice.as_ref().map(|r| format!(", lattice {} nodes / {} tets", r.nodes, r.tets)).unwrap_or_default();
    eprintln!(
        "wrote {}: {} vertices, {} control points{lattice}, {:.2} s",
        args.output.display(),
        prepared.mesh.vertices.len(),
        weights.control_points.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The tet mesh in the normalized frame of the surface mesh, turned as it is.
fn normalized_tets(path: &std::path::Path, prepared: &PreparedMesh, frame: Frame) -> Result<TetMesh> {
    let mut t = mesh::read_medit(path)?;
    for v in &mut t.vertices {
        *v = frame.to_model(prepared.normalization.apply(*v));
    }
    Ok(t)
}

fn write(path: &std::path::Path, prepared: &PreparedMesh, w: &Weights, frame: Frame) -> Result<()> {
    let mut npz = Npz::create(path)?;
    add_weights(&mut npz, prepared, w, frame)?;
    npz.finish()
}

/// The arrays of the weights file (in the file's frame; `frame_rotation` R takes them into the
/// models' frame, model = R file); `handles` and `fit` write them too.
pub fn add_weights(npz: &mut Npz, prepared: &PreparedMesh, w: &Weights, frame: Frame) -> Result<()> {
    let rotation = frame.rotation();
    npz.add("frame_rotation", &ndarray::Array2::from_shape_fn((3, 3), |(i, j)| rotation[i][j]))?;
    npz.add_points("vertices", &prepared.mesh.vertices)?;
    npz.add_triangles("faces", &prepared.mesh.faces)?;
    npz.add_indices("control_points", &w.control_points)?;
    npz.add_points("control_positions", &w.control_positions)?;
    npz.add("weights", &w.weights)?;
    npz.add_points("points", &w.points)?;
    npz.add("point_weights", &w.point_weights)?;
    // how to get back to the file: file vertex i is vertices[file_vertex_map[i]] * scale + center
    npz.add_indices("file_vertex_map", &prepared.vertex_map)?;
    npz.add("normalization_center", &ndarray::Array1::from(prepared.normalization.center.to_vec()))?;
    npz.add("normalization_scale", &ndarray::arr0(prepared.normalization.scale))
}
