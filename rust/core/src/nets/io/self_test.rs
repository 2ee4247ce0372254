//! A model run once on a small built-in shape when it is loaded. Tensors can all be finite and
//! still overflow on the way (weights of 3e38, a range scale of 1e308): such a model gives NaN
//! or infinite handles, ranges and deformations for every shape, so it is refused at load. So
//! is one whose outputs are finite but absurd (weights of 1e30 zero every handle; 1e20, or a
//! range scale of 1e30, give ranges of 1e22): every handle zero, or ranges or moves past a few
//! diagonals of the shape.

use crate::nets::model::generator::Generator;
use crate::nets::model::layers::Mode;
use candle_core::{Device, Tensor};

/// Control points of the test shape at most: the networks take any number (their weights do not
/// depend on it), and the shape is one control point per point, so its cost grows as the square
/// (a model file saying 10000 took 20 s and 3.8 GB to load).
const TEST_CONTROL_POINTS: usize = 64;

/// Ranges and moves on the test shape may reach this many of its diagonals (a trained model's
/// reach a fraction of one).
const MAX_DIAGONALS: f32 = 4.0;

/// Ok when the meta-handles, ranges, coefficients and deformed points of the test shape are
/// all finite and of sane size; else what is not.
pub fn check(generator: &Generator) -> std::result::Result<(), String> {
    run(generator, generator.config.control_points.min(TEST_CONTROL_POINTS))
        .map_err(|e| format!("it fails on a test shape: {e}"))?
        .map_or(Ok(()), Err)
}

/// What is wrong with the outputs on the test shape, if anything.
fn run(generator: &Generator, c: usize) -> crate::Result<Option<String>> {
    // The control points on a sphere (a Fibonacci spiral), each surface point on its own
    // control point (W = I), the target the same points stretched.
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let controls: Vec<f32> = (0..c)
        .flat_map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / c as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            [0.5 * r * phi.cos(), 0.5 * r * phi.sin(), 0.5 * z].map(|x| x as f32)
        })
        .collect();
    let target: Vec<f32> = controls.chunks(3).flat_map(|p| [1.2 * p[0], 0.9 * p[1], p[2]]).collect();
    let dev = &Device::Cpu;
    let diagonal = diagonal(&controls);
    let points = Tensor::from_vec(controls, (1, c, 3), dev)?;
    let target = Tensor::from_vec(target, (1, c, 3), dev)?;
    let w = Tensor::eye(c, candle_core::DType::F32, dev)?.unsqueeze(0)?;
    let out = generator.forward(&points, &target, &points, &w, Mode::Eval)?;
    for (name, t) in [
        ("meta-handles", &out.meta.handles),
        ("ranges", &out.meta.ranges),
        ("coefficients", &out.coefficients),
        ("deformed points", &out.deformed_points),
    ] {
        if !t.flatten_all()?.to_vec1::<f32>()?.iter().all(|x| x.is_finite()) {
            return Ok(Some(format!(
                "its {name} on a test shape are not finite (NaN or infinite): the weights or range_scale overflow"
            )));
        }
    }
    let largest = |t: &Tensor| -> crate::Result<f32> {
        Ok(t.flatten_all()?.to_vec1::<f32>()?.iter().fold(0.0f32, |m, x| m.max(x.abs())))
    };
    if largest(&out.meta.handles)? == 0.0 {
        return Ok(Some("every meta-handle on a test shape is zero: the weights are out of scale".into()));
    }
    // Handles have unit norm, so a range bounds how far any control point moves.
    let ranges = largest(&out.meta.ranges)?;
    let moves = largest(&(&out.deformed_points - &points)?)?;
    for (what, size) in [("ranges reach", ranges), ("deformed points move", moves)] {
        if size > MAX_DIAGONALS * diagonal {
            return Ok(Some(format!(
                "its {what} {size:.3e} on a test shape of diagonal {diagonal:.2}: past {MAX_DIAGONALS} diagonals, \
                 the weights or range_scale are out of scale"
            )));
        }
    }
    Ok(None)
}

/// The bounding-box diagonal of points given as x, y, z triples.
fn diagonal(xyz: &[f32]) -> f32 {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in xyz.chunks_exact(3) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt()
}
