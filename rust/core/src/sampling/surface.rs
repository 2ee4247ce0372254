//! Points sampled uniformly by area on the surface, seeded, with the face and barycentric
//! coordinates of each so per-vertex data (weights) can be interpolated to them.
//!
//! True area-weighted sampling (the authors' per-face quota puts the whole rounding deficit on
//! the last face; docs/weights.md).

use crate::geometry::{cross, norm, sub, Vec3};
use crate::{Error, Result};
use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub struct SurfaceSamples {
    pub points: Vec<Vec3>,
    pub faces: Vec<usize>,
    pub barycentric: Vec<[f64; 3]>,
}

pub fn sample_surface(vertices: &[Vec3], faces: &[[usize; 3]], count: usize, seed: u64) -> Result<SurfaceSamples> {
    let mut cumulative = Vec::with_capacity(faces.len());
    let mut total = 0.0;
    for f in faces {
        let [a, b, c] = f.map(|v| vertices[v]);
        total += 0.5 * norm(cross(sub(b, a), sub(c, a)));
        cumulative.push(total);
    }
    if !(total > 0.0) {
        return Err(Error::InvalidMesh("the mesh has no surface area to sample points on".into()));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = SurfaceSamples {
        points: Vec::with_capacity(count),
        faces: Vec::with_capacity(count),
        barycentric: Vec::with_capacity(count),
    };
    for _ in 0..count {
        let target = rng.random::<f64>() * total;
        let face = cumulative.partition_point(|&c| c <= target).min(faces.len() - 1);
        let (r1, r2): (f64, f64) = (rng.random(), rng.random());
        let s = r1.sqrt();
        let bary = [1.0 - s, s * (1.0 - r2), s * r2];
        let [a, b, c] = faces[face].map(|v| vertices[v]);
        out.points.push(std::array::from_fn(|k| bary[0] * a[k] + bary[1] * b[k] + bary[2] * c[k]));
        out.faces.push(face);
        out.barycentric.push(bary);
    }
    Ok(out)
}

impl SurfaceSamples {
    /// Per-sample rows interpolated from per-vertex rows (e.g. W -> W_pc).
    pub fn interpolate(&self, faces: &[[usize; 3]], per_vertex: &Array2<f64>) -> Array2<f64> {
        let mut out = Array2::<f64>::zeros((self.points.len(), per_vertex.ncols()));
        for (i, (&f, bary)) in self.faces.iter().zip(&self.barycentric).enumerate() {
            let mut row = out.row_mut(i);
            for (k, &v) in faces[f].iter().enumerate() {
                row.scaled_add(bary[k], &per_vertex.row(v));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_follow_area_and_are_seeded() {
        // two triangles, the second 9x the area of the first
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [3.0, 0.0, 0.0], [0.0, 3.0, 0.0]];
        let f = [[0, 1, 2], [0, 3, 4]];
        let s = sample_surface(&v, &f, 20000, 7).unwrap();
        let on_first = s.faces.iter().filter(|&&x| x == 0).count() as f64 / 20000.0;
        assert!((on_first - 0.1).abs() < 0.01, "{on_first}");
        let again = sample_surface(&v, &f, 20000, 7).unwrap();
        assert_eq!(s.points, again.points);
        assert_ne!(s.points, sample_surface(&v, &f, 20000, 8).unwrap().points);
        let w = Array2::from_shape_fn((5, 2), |(i, j)| v[i][j]);
        let wp = s.interpolate(&f, &w);
        for (i, p) in s.points.iter().enumerate() {
            assert!((wp[(i, 0)] - p[0]).abs() < 1e-12 && (wp[(i, 1)] - p[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_area_is_an_error() {
        let v = [[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        assert!(sample_surface(&v, &[[0, 1, 2]], 10, 0).is_err());
    }
}
