//! Training shapes as tensors, and the random batches drawn from them each iteration.

use super::losses::MeshTerms;
use crate::data::Shape;
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{Rng, RngExt};
use std::sync::Arc;

/// One preprocessed shape, held as the networks and losses use it (f32).
pub struct TrainShape {
    pub name: String,
    /// Cached surface samples (p0 x 3) and their weight rows (p0 x K), row-major.
    points: Vec<f32>,
    point_weights: Vec<f32>,
    sample_count: usize,
    /// C0 (K, 3).
    pub controls: Tensor,
    /// W_mesh (n, K).
    pub mesh_weights: Tensor,
    /// Undeformed vertices (n, 3).
    pub vertices: Tensor,
    pub faces: Arc<Vec<[u32; 3]>>,
    pub terms: MeshTerms,
}

impl TrainShape {
    pub fn new(s: &Shape, device: &Device) -> Result<TrainShape> {
        let (n, k) = s.weights.dim();
        let (p0, kp) = s.point_weights.dim();
        if n != s.vertices.len()
            || kp != k
            || p0 != s.points.len()
            || s.control_positions.len() != k
            || s.faces.is_empty()
        {
            return Err(Error::InvalidArgument(format!(
                "shape {}: {} vertices, {} faces, weights {:?}, {} points with weights {:?}, {} control points do not fit together",
                s.name,
                s.vertices.len(),
                s.faces.len(),
                s.weights.dim(),
                s.points.len(),
                s.point_weights.dim(),
                s.control_positions.len()
            )));
        }
        let flat = |rows: &[[f64; 3]]| -> Vec<f32> { rows.iter().flatten().map(|&x| x as f32).collect() };
        let faces: Vec<[u32; 3]> = s.faces.iter().map(|f| f.map(|i| i as u32)).collect();
        Ok(TrainShape {
            name: s.name.clone(),
            points: flat(&s.points),
            point_weights: s.point_weights.iter().map(|&x| x as f32).collect(),
            sample_count: p0,
            controls: Tensor::from_vec(flat(&s.control_positions), (k, 3), device)?,
            mesh_weights: Tensor::from_vec(s.weights.iter().map(|&x| x as f32).collect::<Vec<_>>(), (n, k), device)?,
            vertices: Tensor::from_vec(flat(&s.vertices), (n, 3), device)?,
            faces: Arc::new(faces),
            terms: MeshTerms::new(&s.vertices, &s.faces, device)?,
        })
    }

    pub fn control_count(&self) -> usize {
        self.controls.dims()[0]
    }

    pub fn sample_count(&self) -> usize {
        self.sample_count
    }

    /// `p` of the cached samples without replacement (all of them, in order, when p is the
    /// cached count): points (p x 3) and their weight rows (p x K).
    fn draw(&self, p: usize, rng: &mut impl Rng) -> (Vec<f32>, Vec<f32>) {
        let k = self.control_count();
        let rows = choose(self.sample_count, p, rng);
        let mut pts = Vec::with_capacity(p * 3);
        let mut w = Vec::with_capacity(p * k);
        for r in rows {
            pts.extend_from_slice(&self.points[r * 3..r * 3 + 3]);
            w.extend_from_slice(&self.point_weights[r * k..(r + 1) * k]);
        }
        (pts, w)
    }
}

/// A batch: sources with their weights and control points, and a target per source.
pub struct Batch {
    pub sources: Vec<usize>,
    pub targets: Vec<usize>,
    /// Other training shapes, undeformed: the discriminator's "real" examples.
    pub reals: Vec<usize>,
    /// (B, p, 3), (B, p, K), (B, K, 3), (B, p, 3).
    pub points: Tensor,
    pub point_weights: Tensor,
    pub controls: Tensor,
    pub target_points: Tensor,
}

impl Batch {
    pub fn draw(shapes: &[TrainShape], batch: usize, p: usize, rng: &mut impl Rng, device: &Device) -> Result<Batch> {
        let n = shapes.len();
        let pick = |rng: &mut dyn FnMut() -> usize| (0..batch).map(|_| rng()).collect::<Vec<usize>>();
        let sources = pick(&mut || rng.random_range(0..n));
        let targets = pick(&mut || rng.random_range(0..n));
        let reals = pick(&mut || rng.random_range(0..n));
        let k = shapes[0].control_count();
        let (mut pts, mut w, mut tar) = (Vec::new(), Vec::new(), Vec::new());
        for (&s, &t) in sources.iter().zip(&targets) {
            let (sp, sw) = shapes[s].draw(p, rng);
            pts.extend(sp);
            w.extend(sw);
            tar.extend(shapes[t].draw(p, rng).0);
        }
        let controls = Tensor::stack(&sources.iter().map(|&s| shapes[s].controls.clone()).collect::<Vec<_>>(), 0)?;
        Ok(Batch {
            points: Tensor::from_vec(pts, (batch, p, 3), device)?,
            point_weights: Tensor::from_vec(w, (batch, p, k), device)?,
            target_points: Tensor::from_vec(tar, (batch, p, 3), device)?,
            controls,
            sources,
            targets,
            reals,
        })
    }
}

/// `p` distinct indices of 0..n by a partial Fisher-Yates shuffle; 0..n itself when p == n.
fn choose(n: usize, p: usize, rng: &mut impl Rng) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..n).collect();
    if p >= n {
        return idx;
    }
    for i in 0..p {
        let j = rng.random_range(i..n);
        idx.swap(i, j);
    }
    idx.truncate(p);
    idx
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn choose_gives_distinct_indices_deterministically() {
        let a = choose(100, 30, &mut ChaCha8Rng::seed_from_u64(1));
        let b = choose(100, 30, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
        let mut s = a.clone();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), 30);
        assert!(a.iter().all(|&i| i < 100));
        assert_eq!(choose(5, 5, &mut ChaCha8Rng::seed_from_u64(1)), vec![0, 1, 2, 3, 4]);
    }
}
