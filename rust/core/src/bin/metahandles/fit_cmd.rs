//! `metahandles fit SOURCE TARGET --model FILE -o OUT.npz`: the coefficients of SOURCE's
//! meta-handles that deform it towards TARGET, and SOURCE's deformed vertices in its own units,
//! frame and vertex order.

use crate::handles_cmd::{add_handles, shape, Common};
use crate::npz::Npz;
use metahandles::mesh;
use metahandles::nets::infer::{control_offsets, deform, HandlesResult};
use metahandles::sampling::sample_surface;
use metahandles::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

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
    let source = mesh::load(&args.source)?;
    let weights = args.common.weights(&model, &source, &args.source)?;
    let target = mesh::load(&args.target)?;
    if target.mesh.faces.is_empty() {
        return Err(Error::InvalidMesh(format!("{}: the target has no faces to sample", args.target.display())));
    }
    let target_points =
        sample_surface(&target.mesh.vertices, &target.mesh.faces, model.metadata.points, args.common.seed)?.points;
    let fit = model.fit(shape(&weights), &target_points)?;
    // V' = V + W (C - C0) in the normalized frame, then back to the file's frame and order.
    let offsets = control_offsets(&fit.handles, &fit.coefficients)?;
    let mut moved = deform(&source.mesh.vertices, weights.weights.view(), &offsets)?;
    if args.common.rigid_parts {
        let parts = metahandles::rigid_parts::RigidParts::new(&source.mesh.vertices, &source.mesh.faces)?;
        let mut shift: Vec<[f64; 3]> =
            moved.iter().zip(&source.mesh.vertices).map(|(a, b)| std::array::from_fn(|d| a[d] - b[d])).collect();
        parts.project(&mut shift)?;
        moved = source.mesh.vertices.iter().zip(&shift).map(|(v, s)| std::array::from_fn(|d| v[d] + s[d])).collect();
    }
    let file_vertices: Vec<[f64; 3]> =
        source.vertex_map.iter().map(|&v| source.normalization.invert(moved[v])).collect();
    let mut npz = Npz::create(&args.output)?;
    npz.add("coefficients", &fit.coefficients)?;
    npz.add_points("deformed_vertices", &file_vertices)?;
    add_handles(&mut npz, &HandlesResult { handles: fit.handles, ranges: fit.ranges })?;
    npz.finish()?;
    eprintln!(
        "wrote {}: {} vertices, {:.2} s",
        args.output.display(),
        file_vertices.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
