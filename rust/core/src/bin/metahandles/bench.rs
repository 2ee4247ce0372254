//! `metahandles bench`: time and peak memory of the lattice pipeline, end to end (load,
//! normalize, control points, embedding, W for every vertex, surface samples), over lattice
//! resolutions and vertex counts. Vertex counts grow by midpoint subdivision of a real mesh, so
//! the shape stays the same while n grows. Prints a markdown table.

use crate::memory::{peak_memory_mb, reset_peak_memory};
use metahandles::data::refine::split_once;
use metahandles::mesh::{self, Mesh};
use metahandles::weights::{compute_weights_with_progress, ControlPoints, Method, Stage, WeightOptions};
use metahandles::Result;
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Meshes to run on.
    #[arg(default_value = "tests/data/meshes/clean/bunny.off")]
    meshes: Vec<PathBuf>,
    /// Lattice resolutions (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "16,24,32,48,64")]
    resolutions: Vec<usize>,
    /// Midpoint subdivision levels to run at the default resolution (each multiplies the
    /// vertex count by about 4).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3")]
    subdivisions: Vec<usize>,
    #[arg(long, default_value_t = 50)]
    control_points: usize,
    /// Repetitions per case; the fastest is reported.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
}

pub fn run(args: Args) -> Result<()> {
    println!("| mesh | vertices | resolution | nodes | tets | load s | control points s | embedding s | solve s | interpolate + samples s | total s | peak MB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let default = metahandles::embed::lattice::DEFAULT_RESOLUTION;
    for path in &args.meshes {
        let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        for &r in &args.resolutions {
            case(&args, path, &name, 0, r)?;
        }
        for &s in args.subdivisions.iter().filter(|&&s| s > 0) {
            case(&args, path, &name, s, default)?;
        }
    }
    Ok(())
}

/// One run: total seconds, (stage, seconds since start) marks, load seconds, the mesh, lattice
/// nodes and tets, peak memory.
type Run = (f64, Vec<(Stage, f64)>, f64, Mesh, usize, usize, f64);

fn case(args: &Args, path: &std::path::Path, name: &str, subdivisions: usize, resolution: usize) -> Result<()> {
    let mut best: Option<Run> = None;
    for _ in 0..args.repeat.max(1) {
        reset_peak_memory();
        let start = Instant::now();
        let mut prepared = mesh::load(path)?;
        for _ in 0..subdivisions {
            prepared.mesh = split_once(&prepared.mesh);
        }
        let load = start.elapsed().as_secs_f64();
        let options = WeightOptions {
            method: Method::Lattice { resolution },
            control_points: ControlPoints::Count(args.control_points),
            ..WeightOptions::default()
        };
        let mut marks: Vec<(Stage, f64)> = Vec::new();
        let w = compute_weights_with_progress(&prepared.mesh, &options, &mut |s| {
            marks.push((s, start.elapsed().as_secs_f64()))
        })?;
        let total = start.elapsed().as_secs_f64();
        let peak = peak_memory_mb();
        let report = w.lattice.unwrap_or_default();
        if best.as_ref().is_none_or(|b| total < b.0) {
            best = Some((total, marks, load, prepared.mesh, report.nodes, report.tets, peak));
        }
    }
    let Some((total, marks, load, mesh, nodes, tets, peak)) = best else { return Ok(()) };
    let mut spans: HashMap<Stage, f64> = HashMap::new();
    for (i, &(s, t)) in marks.iter().enumerate() {
        let end = marks.get(i + 1).map(|m| m.1).unwrap_or(total);
        spans.insert(s, end - t);
    }
    let get = |s| spans.get(&s).copied().unwrap_or(0.0);
    println!(
        "| {name}{} | {} | {resolution} | {nodes} | {tets} | {load:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {total:.3} | {peak:.0} |",
        if subdivisions > 0 { format!(" (subdivided x{subdivisions})") } else { String::new() },
        mesh.vertices.len(),
        get(Stage::ControlPoints),
        get(Stage::Embedding),
        get(Stage::Solve),
        get(Stage::Interpolate) + get(Stage::SurfaceSamples),
    );
    Ok(())
}
