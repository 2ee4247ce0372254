//! `metahandles bench-fit --model chair --data DIR...`: how well and how fast `fit` works.
//!
//! Quality, over ordered pairs of held-out shapes: the Chamfer distance of the undeformed source
//! to the target, of the source's bounding box stretched onto the target's per axis, of the
//! global handles alone, of DeformNet's one-pass prediction, and of the fit (learned and global
//! handles). Each shape's cached samples are split in two: the fit sees the even ones, every
//! distance is measured on the odd ones, so no method is scored on the points it was fitted to.
//! Also a self-fit (a shape to its own samples) and the time of one fit on a refined mesh.

use crate::load_split::load_shapes;
use metahandles::data::refine::refine_until;
use metahandles::data::{Shape, Split};
use metahandles::fit::chamfer_fit::{chamfer, Nearest};
use metahandles::fit::FitOptions;
use metahandles::geometry::{sub, Vec3};
use metahandles::nets::infer::deform;
use metahandles::nets::{FitResult, Model, ShapeInput};
use metahandles::sampling::sample_surface;
use metahandles::weights::{compute_weights, Method, WeightOptions};
use metahandles::{mesh, Error, Result};
use ndarray::{Array2, Axis};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// A shipped model by name (chair, table) or a model file.
    #[arg(long, default_value = "chair")]
    model: String,
    /// Preprocessed dataset folders whose held-out (test) shapes make the pairs.
    #[arg(long = "data")]
    data: Vec<PathBuf>,
    /// At most this many ordered pairs (spread over all of them).
    #[arg(long, default_value_t = 200)]
    pairs: usize,
    /// Mesh refined to `--vertices` for the timing (default: the first held-out shape's mesh).
    #[arg(long)]
    timing_mesh: Option<PathBuf>,
    #[arg(long, default_value_t = 20_000)]
    vertices: usize,
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Pairs from the training split instead (to choose settings without looking at held-out shapes).
    #[arg(long)]
    train_split: bool,
    /// The fit's stiffness (default: the library's).
    #[arg(long, default_value_t = metahandles::fit::STIFFNESS)]
    stiffness: f64,
}

struct Half {
    points: Vec<Vec3>,
    weights: Array2<f64>,
}

fn half(s: &Shape, parity: usize) -> Half {
    let rows: Vec<usize> = (parity..s.points.len()).step_by(2).collect();
    Half { points: rows.iter().map(|&i| s.points[i]).collect(), weights: s.point_weights.select(Axis(0), &rows) }
}

fn input<'a>(s: &'a Shape, h: &'a Half) -> ShapeInput<'a> {
    ShapeInput {
        points: &h.points,
        point_weights: h.weights.view(),
        control_positions: &s.control_positions,
        floor_weights: None,
    }
}

/// The odd samples moved by a fit's control offsets.
fn moved(odd: &Half, fit: &FitResult) -> Result<Vec<Vec3>> {
    deform(&odd.points, odd.weights.view(), &fit.offsets)
}

fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    metahandles::geometry::bounding_box(points).unwrap_or_default()
}

/// The source's bounding box stretched onto the target's, per axis.
fn stretched(points: &[Vec3], from: &[Vec3], onto: &[Vec3]) -> Vec<Vec3> {
    let ((a0, a1), (b0, b1)) = (bounds(from), bounds(onto));
    points
        .iter()
        .map(|p| std::array::from_fn(|d| b0[d] + (p[d] - a0[d]) * (b1[d] - b0[d]) / (a1[d] - a0[d]).max(1e-12)))
        .collect()
}

const METHODS: [&str; 5] = ["undeformed", "per-axis stretch", "global handles", "DeformNet", "fit"];

pub fn run(args: Args) -> Result<()> {
    let model = Model::load_named(&args.model)?;
    if !args.data.is_empty() {
        let split = if args.train_split { Split::Train } else { Split::Test };
        let (shapes, _) = load_shapes(&args.data, split)?;
        let options = FitOptions { stiffness: args.stiffness, ..FitOptions::default() };
        quality(&model, &shapes, args.pairs, options)?;
        for s in shapes.iter().take(3) {
            self_fit(&model, s, options)?;
        }
    }
    timing(&model, &args)
}

fn quality(model: &Model, test: &[Shape], max_pairs: usize, options: FitOptions) -> Result<()> {
    let n = test.len();
    let all: Vec<(usize, usize)> = (0..n).flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j))).collect();
    if all.is_empty() {
        return Err(Error::InvalidArgument("bench-fit needs at least two held-out shapes".into()));
    }
    let step = (all.len() as f64 / max_pairs.max(1) as f64).max(1.0);
    let pairs: Vec<(usize, usize)> = (0..all.len().min(max_pairs)).map(|k| all[(k as f64 * step) as usize]).collect();
    let halves: Vec<(Half, Half)> = test.iter().map(|s| (half(s, 0), half(s, 1))).collect();
    let mut sums = [0.0; METHODS.len()];
    let mut ratios: Vec<[f64; METHODS.len()]> = Vec::new();
    let mut worse = 0;
    let globals = FitOptions { learned: false, ..options };
    let start = Instant::now();
    for &(i, j) in &pairs {
        let (s, t) = (&test[i], &test[j]);
        let ((s_even, s_odd), (t_even, t_odd)) = (&halves[i], &halves[j]);
        let eval_target = Nearest::new(&t_odd.points);
        let cd = |p: &[Vec3]| chamfer(p, &eval_target);
        let full = model.fit_with(input(s, s_even), &t_even.points, options)?;
        if full.distance_after > full.distance_before {
            worse += 1;
        }
        let d = [
            cd(&s_odd.points),
            cd(&stretched(&s_odd.points, &s.vertices, &t.vertices)),
            cd(&moved(s_odd, &model.fit_with(input(s, s_even), &t_even.points, globals)?)?),
            cd(&moved(s_odd, &model.predict_fit(input(s, s_even), &t_even.points)?)?),
            cd(&moved(s_odd, &full)?),
        ];
        for (sum, x) in sums.iter_mut().zip(d) {
            *sum += x;
        }
        ratios.push(d.map(|x| x / d[0]));
    }
    let per_pair = start.elapsed().as_secs_f64() / pairs.len() as f64;
    println!(
        "fit quality on {} ordered pairs of {n} held-out shapes (model {}):",
        pairs.len(),
        model.metadata.category
    );
    println!("| method | CD x100 | ratio to undeformed | median per-pair ratio |");
    println!("|---|---|---|---|");
    for (k, name) in METHODS.iter().enumerate() {
        let mut r: Vec<f64> = ratios.iter().map(|x| x[k]).collect();
        r.sort_by(f64::total_cmp);
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} |",
            100.0 * sums[k] / pairs.len() as f64,
            sums[k] / sums[0],
            r[r.len() / 2]
        );
    }
    println!(
        "fit / global handles alone: {:.3}; fits that ended worse than their start (on the fitted samples): {worse}; \
         {per_pair:.2} s per pair for all five",
        sums[4] / sums[2]
    );
    Ok(())
}

/// The even samples fitted to the odd ones: the same surface, sampled afresh.
fn self_fit(model: &Model, s: &Shape, options: FitOptions) -> Result<()> {
    let (even, odd) = (half(s, 0), half(s, 1));
    let fit = model.fit_with(input(s, &even), &odd.points, options)?;
    let moved = deform(&s.vertices, s.weights.view(), &fit.offsets)?;
    let (lo, hi) = bounds(&s.vertices);
    let diagonal = metahandles::geometry::norm(sub(hi, lo));
    let largest =
        moved.iter().zip(&s.vertices).map(|(a, b)| metahandles::geometry::distance(*a, *b)).fold(0.0, f64::max);
    let coefficient = fit.coefficients.iter().chain(&fit.global_coefficients).fold(0.0f64, |m, x| m.max(x.abs()));
    println!(
        "self-fit of {}: largest coefficient {coefficient:.2e}, largest vertex move {:.4} % of the diagonal",
        s.name,
        100.0 * largest / diagonal
    );
    Ok(())
}

fn timing(model: &Model, args: &Args) -> Result<()> {
    let path = match &args.timing_mesh {
        Some(p) => p.clone(),
        None => return Ok(()),
    };
    let prepared = mesh::load(&path)?;
    let (refined, _) = refine_until(prepared.mesh, args.vertices);
    let options = WeightOptions {
        method: Method::Lattice { resolution: metahandles::embed::lattice::DEFAULT_RESOLUTION },
        control_points: model.control_point_placement(),
        points: crate::fit_cmd::FIT_POINTS,
        seed: 0,
    };
    let w = compute_weights(&refined, &options)?;
    // the target: the same mesh squashed and widened, sampled afresh
    let target_vertices: Vec<Vec3> = refined.vertices.iter().map(|v| [v[0] * 1.2, v[1], v[2] * 0.85]).collect();
    let target = sample_surface(&target_vertices, &refined.faces, crate::fit_cmd::FIT_POINTS, 1)?.points;
    let shape = ShapeInput {
        points: &w.points,
        point_weights: w.point_weights.view(),
        control_positions: &w.control_positions,
        floor_weights: None,
    };
    let mut best = f64::INFINITY;
    for _ in 0..args.runs.max(1) {
        let t = Instant::now();
        let fit = model.fit(shape, &target)?;
        let moved = deform(&refined.vertices, w.weights.view(), &fit.offsets)?;
        std::hint::black_box(moved);
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "fit timing: {} vertices, {} samples a side, {} threads: best of {} {:.3} s (networks, optimization, deformed vertices; \
         the weights are computed once before)",
        refined.vertices.len(),
        w.points.len(),
        rayon::current_num_threads(),
        args.runs,
        best
    );
    Ok(())
}
