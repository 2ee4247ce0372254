//! The mesh losses on real meshes (tests/data/meshes/clean) against plain dense re-derivations
//! of the authors' formulas (laplacian.py with L += L^T on a dense matrix, losses.py
//! normal_loss with the packed batch), f32 against f64, and gradients by finite differences.

use super::{laplacian, normal, MeshTerms};
use crate::test_util::{cross, finite_difference_sample, noise, norm, plain_normal_loss, real_mesh, rows, sub, F, V};
use candle_core::{DType, Device, Tensor};

/// laplacian.py "cot", dense: sides A (opposite v0), B, C; Heron area clamped; cot / 4 placed at
/// L[v1, v2], L[v2, v0], L[v0, v1]; L += L^T; norm_w = 1 / row sum where positive.
fn dense_laplacian_loss(meshes: &[(&V, &F)], deformed: &[V]) -> f64 {
    let mut total = 0.0;
    for ((v, f), dv) in meshes.iter().zip(deformed) {
        let n = v.len();
        let mut l = vec![0.0f64; n * n];
        for t in f.iter() {
            let (v0, v1, v2) = (v[t[0]], v[t[1]], v[t[2]]);
            let (a, b, c) = (norm(sub(v1, v2)), norm(sub(v0, v2)), norm(sub(v0, v1)));
            let s = 0.5 * (a + b + c);
            let area = (s * (s - a) * (s - b) * (s - c)).max(1e-12).sqrt();
            let (a2, b2, c2) = (a * a, b * b, c * c);
            l[t[1] * n + t[2]] += (b2 + c2 - a2) / area / 4.0;
            l[t[2] * n + t[0]] += (a2 + c2 - b2) / area / 4.0;
            l[t[0] * n + t[1]] += (a2 + b2 - c2) / area / 4.0;
        }
        let lt: Vec<f64> = (0..n * n).map(|k| l[k] + l[(k % n) * n + k / n]).collect();
        let mut sum = 0.0;
        for i in 0..n {
            let row = &lt[i * n..(i + 1) * n];
            let rs: f64 = row.iter().sum();
            let w = if rs > 0.0 { 1.0 / rs } else { rs };
            let d = |j: usize| sub(dv[j], v[j]);
            let mut acc = [0.0; 3];
            for (j, &x) in row.iter().enumerate() {
                let dj = d(j);
                (0..3).for_each(|c| acc[c] += x * dj[c]);
            }
            let di = d(i);
            sum += norm([acc[0] * w - di[0], acc[1] * w - di[1], acc[2] * w - di[2]]);
        }
        total += sum / n as f64;
    }
    total / meshes.len() as f64
}

#[test]
fn parity_with_dense_reference_on_two_real_meshes() {
    let d = Device::Cpu;
    let (v1, f1) = real_mesh("decimated-knight.off");
    let (v2, f2) = real_mesh("suzanne.obj");
    let m1 = MeshTerms::new(&v1, &f1, &d).unwrap();
    let m2 = MeshTerms::new(&v2, &f2, &d).unwrap();
    let x1 = (&m1.vertices + noise(m1.vertices.dims(), 0.02, 31)).unwrap();
    let x2 = (m2.vertices.affine(1.3, 0.1).unwrap() + noise(m2.vertices.dims(), 0.01, 32)).unwrap();
    let meshes = [(&v1, &f1), (&v2, &f2)];
    let deformed = [rows(&x1), rows(&x2)];
    let lap = laplacian(&[x1.clone(), x2.clone()], &[&m1, &m2]).unwrap().to_scalar::<f64>().unwrap();
    let lap_ref = dense_laplacian_loss(&meshes, &deformed);
    assert!((lap - lap_ref).abs() < 1e-10 * lap_ref, "{lap} vs {lap_ref}");
    let nor = normal(&[x1.clone(), x2.clone()], &[&m1, &m2]).unwrap().to_scalar::<f64>().unwrap();
    let nor_ref = plain_normal_loss(&meshes, &deformed, &deformed);
    assert!((nor - nor_ref).abs() < 1e-10 * nor_ref, "{nor} vs {nor_ref}");
    // f32, as training runs: the same to f32 rounding
    let (y1, y2) = (x1.to_dtype(DType::F32).unwrap(), x2.to_dtype(DType::F32).unwrap());
    let lap32 = laplacian(&[y1.clone(), y2.clone()], &[&m1, &m2]).unwrap().to_scalar::<f32>().unwrap() as f64;
    let nor32 = normal(&[y1, y2], &[&m1, &m2]).unwrap().to_scalar::<f32>().unwrap() as f64;
    assert!((lap32 - lap_ref).abs() < 1e-4 * lap_ref, "{lap32} vs {lap_ref}");
    assert!((nor32 - nor_ref).abs() < 1e-4 * nor_ref, "{nor32} vs {nor_ref}");
}

#[test]
fn translation_is_free_and_a_mirror_costs_its_normals() {
    let d = Device::Cpu;
    let (v, f) = real_mesh("fertility.off");
    let m = MeshTerms::new(&v, &f, &d).unwrap();
    let moved = (&m.vertices + 0.25).unwrap();
    assert!(laplacian(std::slice::from_ref(&moved), &[&m]).unwrap().to_scalar::<f64>().unwrap() < 1e-12);
    assert!(normal(&[moved], &[&m]).unwrap().to_scalar::<f64>().unwrap() < 1e-12);
    // mirrored in X: each normal n becomes (n_x, -n_y, -n_z) and keeps its length a, so
    // 1 - cos = 2 (n_y^2 + n_z^2) / a^2 and omega = (2a / mean(2a) + 1) / 2
    let mirror = Tensor::new(&[[-1.0f64, 1.0, 1.0]], &d).unwrap();
    let mirrored = m.vertices.broadcast_mul(&mirror).unwrap();
    let normals: Vec<[f64; 3]> = f.iter().map(|t| cross(sub(v[t[1]], v[t[0]]), sub(v[t[2]], v[t[0]]))).collect();
    let mean = normals.iter().map(|&n| norm(n)).sum::<f64>() / f.len() as f64;
    let expected = normals
        .iter()
        .map(|&n| 2.0 * (n[1] * n[1] + n[2] * n[2]) / norm(n).powi(2) * (norm(n) / mean + 1.0) / 2.0)
        .sum::<f64>()
        / f.len() as f64;
    let got = normal(&[mirrored], &[&m]).unwrap().to_scalar::<f64>().unwrap();
    assert!((got - expected).abs() < 1e-10, "{got} vs {expected}");
}

#[test]
fn gradients_on_a_real_mesh_match_finite_differences() {
    let d = Device::Cpu;
    let (v, f) = real_mesh("fertility.off");
    let m = MeshTerms::new(&v, &f, &d).unwrap();
    let x = (&m.vertices + noise(m.vertices.dims(), 0.01, 33)).unwrap();
    finite_difference_sample(std::slice::from_ref(&x), |xs| laplacian(xs, &[&m]), 1e-6, 60);
    // omega has no gradient: finite differences of the reference with omega frozen at x
    let at = [rows(&x)];
    let frozen = |xs: &[Tensor]| -> crate::Result<Tensor> {
        Ok(Tensor::new(plain_normal_loss(&[(&v, &f)], &[rows(&xs[0])], &at), &d)?)
    };
    crate::test_util::check_gradient_sample(std::slice::from_ref(&x), |xs| normal(xs, &[&m]), frozen, 1e-6, 60);
}
