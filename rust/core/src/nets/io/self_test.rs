//! A model run once on a small built-in shape when it is loaded. Tensors can all be finite and
//! still overflow on the way (weights of 3e38, a range scale of 1e308): such a model gives NaN
//! or infinite handles, ranges and deformations for every shape, so it is refused at load.

use crate::nets::model::generator::Generator;
use crate::nets::model::layers::Mode;
use candle_core::{Device, Tensor};

/// Ok when the meta-handles, ranges, coefficients and deformed points of the test shape are
/// all finite; else what is not.
pub fn check(generator: &Generator) -> std::result::Result<(), String> {
    run(generator, generator.config.control_points).map_err(|e| format!("it fails on a test shape: {e}"))?.map_or(Ok(()), |what| {
        Err(format!("its {what} on a test shape are not finite (NaN or infinite): the weights or range_scale overflow"))
    })
}

/// The name of the first output that is not finite, if any.
fn run(generator: &Generator, c: usize) -> crate::Result<Option<&'static str>> {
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
            return Ok(Some(name));
        }
    }
    Ok(None)
}
