//! `metahandles fit SOURCE TARGET [--model chair] -o OUT.npz`: the coefficients of SOURCE's
//! meta-handles and global handles that bring it closest to TARGET (symmetric Chamfer distance,
//! optimized from DeformNet's guess and from the undeformed shape), each mesh first turned from
//! its own frame into the models', and SOURCE's deformed vertices in its own units, frame and
//! vertex order.

use crate::handles_cmd::{add_handles, floor_weights, shape, Common};
use crate::npz::Npz;
use metahandles::mesh;
use metahandles::nets::infer::{deform, HandlesResult};
use metahandles::sampling::sample_surface;
use metahandles::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

/// Surface samples on each side of the fit: enough that the Chamfer distance measures the
/// shapes rather than the sampling (the networks read the first `points` of the source's).
pub const FIT_POINTS: usize = 4096;

#[derive(clap::Args)]
pub struct Args {
    /// The mesh to deform.
    source: PathBuf,
    /// The shape to fit it to (only its surface is used).
    target: PathBuf,
    #[command(flatten)]
    common: Common,
    /// Output .npz.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let model = args.common.load_model()?;
    // Each mesh in its own frame (--up/--front apply to both; auto finds each).
    let (source, frame) = args.common.load_turned(&args.source, &model)?;
    let target = mesh::load(&args.target)?;
    if target.mesh.faces.is_empty() {
        return Err(Error::InvalidMesh(format!("{}: the target has no faces to sample", args.target.display())));
    }
    let weights = args.common.weights(&model, &source, &args.source, FIT_POINTS)?;
    let mut target = target;
    args.common.turn(&args.target, &mut target, &model)?;
    let target_points = sample_surface(&target.mesh.vertices, &target.mesh.faces, FIT_POINTS, args.common.seed)?.points;
    let floor = floor_weights(&source, &weights);
    let fit = model.fit(shape(&weights).with_floor(floor.view()), &target_points)?;
    // V' = V + W (C - C0) in the normalized frame, then back to the file's frame and order.
    let mut moved = deform(&source.mesh.vertices, weights.weights.view(), &fit.offsets)?;
    if args.common.rigid_parts {
        let parts = metahandles::rigid_parts::RigidParts::new(&source.mesh.vertices, &source.mesh.faces)?;
        let mut shift: Vec<[f64; 3]> =
            moved.iter().zip(&source.mesh.vertices).map(|(a, b)| std::array::from_fn(|d| a[d] - b[d])).collect();
        parts.project(&mut shift)?;
        moved = source.mesh.vertices.iter().zip(&shift).map(|(v, s)| std::array::from_fn(|d| v[d] + s[d])).collect();
    }
    let file_vertices: Vec<[f64; 3]> =
        source.vertex_map.iter().map(|&v| source.normalization.invert(frame.to_file(moved[v]))).collect();
    let mut npz = Npz::create(&args.output)?;
    let rotation = frame.rotation();
    npz.add("frame_rotation", &ndarray::Array2::from_shape_fn((3, 3), |(i, j)| rotation[i][j]))?;
    npz.add("coefficients", &fit.coefficients)?;
    npz.add("global_coefficients", &fit.global_coefficients)?;
    npz.add("distance_before", &ndarray::arr0(fit.distance_before))?;
    npz.add("distance_after", &ndarray::arr0(fit.distance_after))?;
    npz.add_points("deformed_vertices", &file_vertices)?;
    add_handles(&mut npz, &HandlesResult { handles: fit.handles, ranges: fit.ranges }, &weights, frame)?;
    npz.finish()?;
    eprintln!(
        "wrote {}: {} vertices; fitted: Chamfer distance {:.5} -> {:.5} ({:.2}x); {:.2} s",
        args.output.display(),
        file_vertices.len(),
        fit.distance_before,
        fit.distance_after,
        fit.distance_after / fit.distance_before.max(f64::MIN_POSITIVE),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
