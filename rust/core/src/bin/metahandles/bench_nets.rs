//! `metahandles bench-nets`: time and peak memory of the networks, the same stages as the
//! PyTorch anchor (reference/anchors/torch_ref.py) so the two can run side by side: inference
//! for one shape (MetaHandleNet + DeformNet, eval mode) and one training step (forward, the
//! fitting and symmetry chamfer losses, backward, Adam) at a batch size.

use crate::bench_sizes::Sizes;
use crate::memory::{page_faults, peak_memory_mb, reset_peak_memory};
use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use clap::Args as ClapArgs;
use metahandles::nets::model::metahandle_net::combine;
use metahandles::nets::{Generator, GeneratorConfig, Mode, Model, ModelMetadata, ShapeInput};
use metahandles::train::losses::chamfer;
use metahandles::Result;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

#[derive(ClapArgs)]
pub struct Args {
    #[command(flatten)]
    sizes: Sizes,
    /// Batch of the training step; 0 skips it.
    #[arg(long, default_value_t = 8)]
    batch: usize,
    /// Timed inference runs (after 2 warm-up runs); 0 skips inference.
    #[arg(long, default_value_t = 10)]
    runs: usize,
    /// Timed training steps (after 1 warm-up step).
    #[arg(long, default_value_t = 3)]
    train_runs: usize,
}

pub fn run(args: Args) -> Result<()> {
    let config = GeneratorConfig { control_points: args.sizes.control_points, handles: args.sizes.handles };
    println!(
        "threads={} p={} c={} m={}",
        rayon::current_num_threads(),
        args.sizes.points,
        args.sizes.control_points,
        args.sizes.handles
    );
    if args.runs > 0 {
        // through the public API: f64 in and out, the fast eval path
        let model = Model::init(config, 0, ModelMetadata::default())?;
        let (src, tar, key, w) = inputs(1, args.sizes.points, args.sizes.control_points, 1)?;
        let rows = |t: &Tensor| -> Result<Vec<[f64; 3]>> {
            Ok(t.squeeze(0)?.to_vec2::<f32>()?.iter().map(|r| [r[0] as f64, r[1] as f64, r[2] as f64]).collect())
        };
        let (src, tar, key) = (rows(&src)?, rows(&tar)?, rows(&key)?);
        let w: Vec<f64> = w.flatten_all()?.to_vec1::<f32>()?.iter().map(|&x| x as f64).collect();
        let w = ndarray::Array2::from_shape_vec((args.sizes.points, args.sizes.control_points), w)
            .map_err(|e| metahandles::Error::Network(e.to_string()))?;
        let shape = ShapeInput { points: &src, point_weights: w.view(), control_positions: &key, floor_weights: None };
        let step = || -> Result<()> { model.predict_fit(shape, &tar).map(|_| ()) };
        report("infer_b1", 2, args.runs, step)?;
    }
    if args.batch > 0 && args.train_runs > 0 {
        let g = Generator::new(config, 0, &Device::Cpu)?;
        let (src, tar, key, w) = inputs(args.batch, args.sizes.points, args.sizes.control_points, 2)?;
        // torch.optim.Adam(lr 1e-4, betas (0.9, 0.999), eps 1e-8) as train.py; the coupled L2
        // term is left out of this timing (its cost is one axpy per parameter).
        let params = ParamsAdamW { lr: 1e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 0.0 };
        let opt = std::cell::RefCell::new(AdamW::new(g.store.parameters(), params)?);
        let rng = std::cell::RefCell::new(ChaCha8Rng::seed_from_u64(3));
        let mirror = Tensor::new(&[-1.0f32, 1.0, 1.0], &Device::Cpu)?;
        let step = || -> Result<()> {
            let out = g.forward(&src, &tar, &key, &w, Mode::Train)?;
            let fit = chamfer(&out.deformed_points, &tar)?.mean_all()?;
            let (b, m) = (args.batch, args.sizes.handles);
            let ratio: Vec<f32> = (0..b * m).map(|_| rng.borrow_mut().random::<f32>()).collect();
            let ratio = Tensor::from_vec(ratio, (b, m), &Device::Cpu)?;
            let lo = out.meta.ranges.narrow(2, 0, 1)?.squeeze(2)?;
            let hi = out.meta.ranges.narrow(2, 1, 1)?.squeeze(2)?;
            let a = ((&ratio * &lo)? + ((1.0 - &ratio)? * &hi)?)?;
            let sample = w.matmul(&(&key + combine(&a, &out.meta.handles)?)?)?;
            let sym = chamfer(&sample, &sample.broadcast_mul(&mirror)?)?.mean_all()?;
            opt.borrow_mut().backward_step(&(fit + sym)?)?;
            Ok(())
        };
        report(&format!("train_b{}", args.batch), 1, args.train_runs, step)?;
    }
    Ok(())
}

/// Random shapes as the anchor makes them: points in the unit cube around 0, control points a
/// subset of the source points, weights softmax(4 N(0, 1)) per point.
fn inputs(b: usize, p: usize, c: usize, seed: u64) -> Result<(Tensor, Tensor, Tensor, Tensor)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dev = &Device::Cpu;
    let cloud = |rng: &mut ChaCha8Rng| -> Vec<f32> { (0..b * p * 3).map(|_| rng.random::<f32>() - 0.5).collect() };
    let src = cloud(&mut rng);
    let tar = cloud(&mut rng);
    let mut key = Vec::with_capacity(b * c * 3);
    for bb in 0..b {
        for _ in 0..c {
            let i = rng.random_range(0..p);
            key.extend_from_slice(&src[(bb * p + i) * 3..(bb * p + i) * 3 + 3]);
        }
    }
    let mut w = Vec::with_capacity(b * p * c);
    for _ in 0..b * p {
        let row: Vec<f32> = (0..c)
            .map(|_| {
                let (u1, u2): (f32, f32) = (rng.random(), rng.random());
                (4.0 * (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f32::consts::TAU * u2).cos()).exp()
            })
            .collect();
        let s: f32 = row.iter().sum();
        w.extend(row.iter().map(|x| x / s));
    }
    Ok((
        Tensor::from_vec(src, (b, p, 3), dev)?,
        Tensor::from_vec(tar, (b, p, 3), dev)?,
        Tensor::from_vec(key, (b, c, 3), dev)?,
        Tensor::from_vec(w, (b, p, c), dev)?,
    ))
}

fn report(name: &str, warmup: usize, runs: usize, mut step: impl FnMut() -> Result<()>) -> Result<()> {
    reset_peak_memory();
    for _ in 0..warmup {
        step()?;
    }
    let mut times = Vec::with_capacity(runs);
    let faults = page_faults();
    for _ in 0..runs {
        let t = Instant::now();
        step()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let faults = (page_faults() - faults) / runs.max(1) as u64;
    println!(
        "{name}_ms={median:.1} {name}_min_ms={:.1} {name}_runs={runs} {name}_peak_rss_mb={:.0} {name}_page_faults={faults}",
        times[0],
        peak_memory_mb()
    );
    Ok(())
}
