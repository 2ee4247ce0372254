//! `metahandles bench-pull`: time of one pull solve, what the Blender Pull tool runs per mouse
//! move, on a rig of many vertices: a procedural chair's surface sampled at `--vertices` points,
//! with the four size sliders (exact affine maps) and smooth fields for the learned ones.
//! One vertex of the back is dragged while `--pinned` others hold; the floor contacts stay.

use clap::Args as ClapArgs;
use metahandles::fit::global_handles;
use metahandles::fit::pull::{Rig, Target};
use metahandles::synth::{self, Kind};
use metahandles::{Error, Result};
use ndarray::{Array2, Array3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// The budget of one solve for the drag to feel live: one frame at 60 Hz.
const BUDGET_MS: f64 = 16.0;

#[derive(ClapArgs)]
pub struct Args {
    #[arg(long, default_value_t = 100_000)]
    vertices: usize,
    /// Sliders in all: the last three are the size sliders (wider, deeper, taller).
    #[arg(long, default_value_t = 11)]
    sliders: usize,
    /// Pinned vertices besides the dragged one.
    #[arg(long, default_value_t = 2)]
    pinned: usize,
    /// Timed solves (mouse moves), after 3 untimed ones.
    #[arg(long, default_value_t = 200)]
    runs: usize,
}

pub fn run(args: Args) -> Result<()> {
    let g = metahandles::fit::GLOBAL_NAMES.len();
    if args.sliders < g || args.vertices == 0 {
        return Err(Error::InvalidArgument(format!("bench-pull: at least {g} sliders and one vertex")));
    }
    let shape = synth::generate(Kind::Chair, 0, 0);
    let mesh = metahandles::mesh::prepare(&shape.mesh)?.mesh;
    let points = metahandles::sampling::surface::sample_surface(&mesh.vertices, &mesh.faces, args.vertices, 0)?.points;
    let (basis, offsets, ranges) = rig(&points, args.sliders - g);
    let rig = Rig::new(basis.view(), offsets.view(), ranges.view())?;
    let values = vec![0.0; args.sliders];

    let t0 = Instant::now();
    let start = rig.drag_start(&values)?;
    let start_ms = t0.elapsed().as_secs_f64() * 1e3;

    // the dragged vertex: the highest point (the top of the back), moved up and back a little
    // further every mouse move; the pinned ones: seeded random vertices where they are
    let top = (0..points.len()).max_by(|&a, &b| points[a][2].total_cmp(&points[b][2])).unwrap_or(0);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let pins: Vec<Target> = (0..args.pinned)
        .map(|_| {
            let v = rng.random_range(0..points.len());
            Target { vertex: v, position: rig.position(&values, v), weight: [1.0; 3] }
        })
        .collect();
    let mut times = Vec::with_capacity(args.runs);
    let mut last = None;
    for i in 0..args.runs + 3 {
        let step = 0.1 * start.diagonal * (i + 1) as f64 / (args.runs + 3) as f64;
        let p = rig.position(&values, top);
        let dragged = Target { vertex: top, position: [p[0], p[1] + 0.5 * step, p[2] + step], weight: [1.0; 3] };
        let targets: Vec<Target> = std::iter::once(dragged).chain(pins.iter().copied()).collect();
        let t = Instant::now();
        let pulled = rig.pull(&values, &targets, &start)?;
        if i >= 3 {
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        last = Some(pulled);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let p90 = times[(times.len() * 9 / 10).min(times.len() - 1)];
    println!(
        "pull: {} vertices, {} sliders, 1 dragged + {} pinned + {} floor contacts",
        points.len(),
        args.sliders,
        args.pinned,
        start.floor.len()
    );
    println!("drag start (reads the whole rig once): {start_ms:.2} ms");
    println!(
        "solve per mouse move: median {median:.4} ms, p90 {p90:.4} ms over {} runs (budget {BUDGET_MS} ms: {})",
        times.len(),
        if median <= BUDGET_MS { "within" } else { "OVER" }
    );
    if let Some(p) = last {
        let shown: Vec<String> = p.values.iter().map(|v| format!("{v:.4}")).collect();
        let pins = p.distances[1..].iter().fold(0.0f64, |a, &b| a.max(b));
        println!(
            "last values: [{}]; the dragged vertex {:.3} of the diagonal from its target (the pins and floor \
             hold it back), the pins at most {:.2e}",
            shown.join(", "),
            p.distances[0] / start.diagonal,
            pins / start.diagonal
        );
    }
    Ok(())
}

/// Basis, offsets and soft ranges of a rig over `points`: `learned` smooth fields (seeded
/// sines of the position, like the low-frequency fields biharmonic coordinates give), then the
/// size sliders.
fn rig(points: &[[f64; 3]], learned: usize) -> (Array2<f64>, Array3<f64>, Array2<f64>) {
    let n = points.len();
    let (center, floor) = metahandles::fit::center_and_floor(points);
    let sizes = global_handles(points, center, floor);
    let g = sizes.ranges.nrows();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let waves: Vec<([f64; 3], [f64; 3], f64)> = (0..learned)
        .map(|_| {
            let direction = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let frequency = std::array::from_fn(|_| rng.random_range(0.5..3.0));
            (direction, frequency, rng.random_range(0.0..std::f64::consts::TAU))
        })
        .collect();
    let basis = Array2::from_shape_fn((n, 3), |(v, d)| points[v][d]);
    let offsets = Array3::from_shape_fn((learned + g, n, 3), |(j, v, d)| {
        if j >= learned {
            return sizes.handles[[j - learned, v, d]];
        }
        let (direction, frequency, phase) = waves[j];
        let p = points[v];
        0.2 * direction[d] * ((0..3).map(|e| frequency[e] * p[e]).sum::<f64>() + phase).sin()
    });
    let mut ranges = Array2::zeros((learned + g, 2));
    for j in 0..learned {
        ranges[[j, 0]] = -0.5;
        ranges[[j, 1]] = 0.5;
    }
    for j in 0..g {
        ranges[[learned + j, 0]] = sizes.ranges[[j, 0]];
        ranges[[learned + j, 1]] = sizes.ranges[[j, 1]];
    }
    (basis, offsets, ranges)
}
