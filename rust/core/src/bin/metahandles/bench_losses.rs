//! `metahandles bench-losses`: time of each training loss, forward and backward, at the
//! authors' sizes (batch 8, 4096 points, 50 control points, 15 handles, real meshes of about
//! 10k faces), and of the per-shape precomputation of the mesh terms.

use crate::bench_sizes::Sizes;
use crate::memory::{peak_memory_mb, reset_peak_memory};
use candle_core::{DType, Device, Tensor, Var};
use metahandles::train::losses::{self, MeshTerms};
use metahandles::{mesh, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Source meshes, used in turn for the batch's samples.
    #[arg(default_values = ["tests/data/meshes/clean/fertility.off", "tests/data/meshes/clean/3holes.off"])]
    meshes: Vec<PathBuf>,
    #[arg(long, default_value_t = 8)]
    batch: usize,
    #[command(flatten)]
    sizes: Sizes,
    /// Timed runs per loss (after one warm-up); the median is reported.
    #[arg(long, default_value_t = 10)]
    runs: usize,
}

fn random(rng: &mut ChaCha8Rng, dims: &[usize], scale: f32) -> Result<Tensor> {
    let n: usize = dims.iter().product();
    Ok(Tensor::from_vec(
        (0..n).map(|_| (rng.random::<f32>() - 0.5) * 2.0 * scale).collect::<Vec<_>>(),
        dims,
        &Device::Cpu,
    )?)
}

pub fn run(args: Args) -> Result<()> {
    let (b, p, k, m) = (args.batch, args.sizes.points, args.sizes.control_points, args.sizes.handles);
    let dev = Device::Cpu;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let loaded = args.meshes.iter().map(|path| mesh::load(path).map(|m| m.mesh)).collect::<Result<Vec<_>>>()?;
    if loaded.is_empty() || b == 0 {
        return Err(metahandles::Error::InvalidArgument("bench-losses needs a mesh and a batch of at least 1".into()));
    }
    let shapes: Vec<_> = (0..b).map(|i| &loaded[i % loaded.len()]).collect();
    let faces: usize = shapes.iter().map(|s| s.faces.len()).sum();
    println!(
        "threads={} batch={b} points={p} c={k} m={m} faces_per_batch={faces} runs={}",
        rayon::current_num_threads(),
        args.runs
    );
    let t = Instant::now();
    let terms = shapes.iter().map(|s| MeshTerms::new(&s.vertices, &s.faces, &dev)).collect::<Result<Vec<_>>>()?;
    println!("mesh_terms_ms_per_mesh={:.2}", t.elapsed().as_secs_f64() * 1e3 / b as f64);
    let term_refs: Vec<&MeshTerms> = terms.iter().collect();

    let deformed = terms
        .iter()
        .map(|t| {
            Ok(Var::from_tensor(&(t.vertices.to_dtype(DType::F32)? + random(&mut rng, t.vertices.dims(), 0.01)?)?)?)
        })
        .collect::<Result<Vec<_>>>()?;
    let deformed_t: Vec<Tensor> = deformed.iter().map(|v| v.as_tensor().clone()).collect();
    let points = Var::from_tensor(&random(&mut rng, &[b, p, 3], 1.0)?)?;
    let target = random(&mut rng, &[b, p, 3], 1.0)?;
    let raw = random(&mut rng, &[b, m, k * 3], 1.0)?;
    let handles = Var::from_tensor(&raw.broadcast_div(&raw.sqr()?.sum_keepdim(2)?.sqrt()?)?.reshape((b, m, k, 3))?)?;
    let coefficients = Var::from_tensor(&random(&mut rng, &[b, m], 0.1)?)?;
    let logits = Var::from_tensor(&random(&mut rng, &[b, 1], 3.0)?)?;
    let ones = Tensor::ones((b, 1), DType::F32, &dev)?;

    let (h, a) = (handles.as_tensor(), coefficients.as_tensor());
    type Case<'a> = (&'a str, Box<dyn Fn() -> Result<Tensor> + 'a>);
    let cases: Vec<Case<'_>> = vec![
        ("fitting", Box::new(|| losses::fitting(points.as_tensor(), &target))),
        ("symmetry", Box::new(|| losses::symmetry(points.as_tensor()))),
        ("normal", Box::new(|| losses::normal(&deformed_t, &term_refs))),
        ("laplacian", Box::new(|| losses::laplacian(&deformed_t, &term_refs))),
        ("sparsity", Box::new(|| losses::sparsity(h, a))),
        ("covariance", Box::new(|| losses::covariance(a))),
        ("orthogonality", Box::new(|| losses::orthogonality(h))),
        ("svd", Box::new(|| losses::svd(h))),
        ("bce", Box::new(|| losses::bce_with_logits(logits.as_tensor(), &ones))),
    ];
    println!("| loss | forward ms | forward + backward ms |\n|---|---:|---:|");
    let mut total = (0.0, 0.0);
    reset_peak_memory();
    for (name, f) in &cases {
        let forward = median(args.runs, || f().map(|_| ()))?;
        let both = median(args.runs, || {
            f()?.backward()?;
            Ok(())
        })?;
        total = (total.0 + forward, total.1 + both);
        println!("| {name} | {forward:.2} | {both:.2} |");
    }
    println!("| all | {:.2} | {:.2} |", total.0, total.1);
    println!("peak_rss_mb={:.0}", peak_memory_mb());
    Ok(())
}

/// Median wall time in ms of `runs` calls after one warm-up.
fn median(runs: usize, mut step: impl FnMut() -> Result<()>) -> Result<f64> {
    step()?;
    let mut times = Vec::with_capacity(runs.max(1));
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        step()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}
