//! Shared pieces of the crate's unit tests: small meshes, seeded noise, gradient checks.

pub use crate::geometry::{cross, norm, sub};
use crate::Result;
use candle_core::{DType, Device, Tensor, Var};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A bumpy nx x ny grid of vertices, two triangles per cell, in f64: non-planar faces of
/// varied shapes, with interior vertices (full Laplacian rows) and a boundary.
pub fn grid_mesh(nx: usize, ny: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let mut v = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = (i as f64 + 0.13 * (j as f64).sin(), j as f64 + 0.17 * (i as f64 * 1.7).cos());
            v.push([x, y, 0.3 * (x * 0.9).sin() * (y * 1.3).cos()]);
        }
    }
    (v, grid_faces(nx, ny))
}

/// The triangles of an nx x ny grid of vertices numbered row by row: two per cell, every cell
/// cut along the same diagonal.
pub fn grid_faces(nx: usize, ny: usize) -> Vec<[usize; 3]> {
    let mut f = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = j * nx + i;
            f.push([a, a + 1, a + nx]);
            f.push([a + 1, a + nx + 1, a + nx]);
        }
    }
    f
}

/// A grid_mesh(nx, ny), its mesh terms on the CPU, and its vertices moved by noise(scale, seed):
/// a deformed shape to check a mesh loss's gradient at.
pub fn noisy_grid(nx: usize, ny: usize, scale: f64, seed: u64) -> (V, F, crate::ops::mesh_terms::MeshTerms, Tensor) {
    let (v, f) = grid_mesh(nx, ny);
    let m = crate::ops::mesh_terms::MeshTerms::new(&v, &f, &Device::Cpu).unwrap();
    let x = (m.vertices.clone() + noise(m.vertices.dims(), scale, seed)).unwrap();
    (v, f, m, x)
}

/// A CPU tensor of f64 values.
pub fn tensor(v: Vec<f64>, dims: &[usize]) -> Tensor {
    Tensor::from_vec(v, dims, &Device::Cpu).unwrap()
}

/// Seeded normal-ish noise (uniform in [-scale, scale]), f64.
pub fn noise(dims: &[usize], scale: f64, seed: u64) -> Tensor {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n: usize = dims.iter().product();
    let v: Vec<f64> = (0..n).map(|_| rng.random_range(-scale..scale)).collect();
    Tensor::from_vec(v, dims, &Device::Cpu).unwrap()
}

/// A mesh of tests/data/meshes/clean, prepared (welded, normalized) as training meshes are.
pub fn real_mesh(name: &str) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/meshes/clean").join(name);
    let m = crate::mesh::load(&path).unwrap().mesh;
    (m.vertices, m.faces)
}

/// Backpropagated gradient of `f` against central differences of `f` itself (f64 inputs).
pub fn finite_difference_check(inputs: &[Tensor], f: impl Fn(&[Tensor]) -> Result<Tensor>, tol: f64) {
    check_gradient(inputs, &f, &f, tol)
}

/// The same on at most `count` elements of each input, evenly spread (for real meshes).
pub fn finite_difference_sample(inputs: &[Tensor], f: impl Fn(&[Tensor]) -> Result<Tensor>, tol: f64, count: usize) {
    check_gradient_on(inputs, &f, &f, tol, Some(count))
}

/// Backpropagated gradient of `analytic` against central differences of `numeric` (the same
/// value where the analytic gradient holds something constant that `numeric` freezes).
pub fn check_gradient(
    inputs: &[Tensor],
    analytic: impl Fn(&[Tensor]) -> Result<Tensor>,
    numeric: impl Fn(&[Tensor]) -> Result<Tensor>,
    tol: f64,
) {
    check_gradient_on(inputs, analytic, numeric, tol, None)
}

/// check_gradient on at most `count` elements of each input.
pub fn check_gradient_sample(
    inputs: &[Tensor],
    analytic: impl Fn(&[Tensor]) -> Result<Tensor>,
    numeric: impl Fn(&[Tensor]) -> Result<Tensor>,
    tol: f64,
    count: usize,
) {
    check_gradient_on(inputs, analytic, numeric, tol, Some(count))
}

fn check_gradient_on(
    inputs: &[Tensor],
    analytic: impl Fn(&[Tensor]) -> Result<Tensor>,
    numeric: impl Fn(&[Tensor]) -> Result<Tensor>,
    tol: f64,
    count: Option<usize>,
) {
    assert!(inputs.iter().all(|t| t.dtype() == DType::F64));
    let vars: Vec<Var> = inputs.iter().map(|t| Var::from_tensor(t).unwrap()).collect();
    let ts: Vec<Tensor> = vars.iter().map(|v| v.as_tensor().clone()).collect();
    let grads = analytic(&ts).unwrap().backward().unwrap();
    let h = 1e-6;
    for (k, t) in inputs.iter().enumerate() {
        let g = grads
            .get(&ts[k])
            .map(|g| g.flatten_all().unwrap().to_vec1::<f64>().unwrap())
            .unwrap_or_else(|| vec![0.0; t.elem_count()]);
        let base = t.flatten_all().unwrap().to_vec1::<f64>().unwrap();
        // errors relative to the largest gradient entry: the losses are means over many
        // elements, so single entries can be small
        let scale = g.iter().fold(0.0f64, |a, x| a.max(x.abs())) + 1e-12;
        let mut worst = 0.0f64;
        let step = count.map_or(1, |c| (base.len() / c.max(1)).max(1));
        for e in (0..base.len()).step_by(step) {
            let eval = |delta: f64| {
                let mut x = base.clone();
                x[e] += delta;
                let mut xs = inputs.to_vec();
                xs[k] = Tensor::from_vec(x, t.dims(), t.device()).unwrap();
                numeric(&xs).unwrap().to_scalar::<f64>().unwrap()
            };
            let fd = (eval(h) - eval(-h)) / (2.0 * h);
            let err = (fd - g[e]).abs() / scale;
            worst = worst.max(err);
            assert!(
                err < tol,
                "input {k} element {e}: backprop {} finite difference {fd} (largest entry {scale})",
                g[e]
            );
        }
        assert!(worst.is_finite());
    }
}

pub type V = Vec<[f64; 3]>;
pub type F = Vec<[usize; 3]>;

pub fn rows(t: &Tensor) -> V {
    t.to_dtype(DType::F64).unwrap().to_vec2::<f64>().unwrap().iter().map(|r| [r[0], r[1], r[2]]).collect()
}

/// losses.py normal_loss written plainly: packed faces, omega's mean over the packed batch,
/// weight 1 / F_i, / N; omega (no gradient there) from the deformed vertices `omega_at`.
pub fn plain_normal_loss(meshes: &[(&V, &F)], deformed: &[V], omega_at: &[V]) -> f64 {
    let mut faces = Vec::new();
    let mut weight = Vec::new();
    for (k, (((v, f), dv), ov)) in meshes.iter().zip(deformed).zip(omega_at).enumerate() {
        for t in f.iter() {
            let ns = cross(sub(v[t[1]], v[t[0]]), sub(v[t[2]], v[t[0]]));
            let nd = cross(sub(dv[t[1]], dv[t[0]]), sub(dv[t[2]], dv[t[0]]));
            let no = cross(sub(ov[t[1]], ov[t[0]]), sub(ov[t[2]], ov[t[0]]));
            faces.push((k, ns, nd));
            weight.push(norm(ns) + norm(no));
        }
    }
    let mean = weight.iter().sum::<f64>() / weight.len() as f64;
    let mut loss = 0.0;
    for ((k, s, d), w) in faces.iter().zip(&weight) {
        let w12 = s[0] * d[0] + s[1] * d[1] + s[2] * d[2];
        let cos = w12 / (norm(*s).powi(2) * norm(*d).powi(2)).max(1e-36).sqrt();
        loss += (1.0 - cos) * ((w / mean + 1.0) / 2.0) / meshes[*k].1.len() as f64;
    }
    loss / meshes.len() as f64
}
