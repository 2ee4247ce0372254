//! Coefficients that bring a linearly deformed point set closest to a target, in the symmetric
//! Chamfer distance, inside box limits.
//!
//! The moved points are P'(a) = P + sum_j a_j D_j. The objective is the Chamfer distance plus a
//! small stiffness times the mean squared displacement of the points, lambda |P'(a) - P|^2 / p:
//! without it the fit chases sampling noise (a shape fitted to a fresh sample of its own
//! surface moved coefficients by 0.15). With the nearest neighbours held fixed, the objective
//! is a convex quadratic in a, whose box-constrained minimum coordinate descent finds exactly
//! (`box_quadratic.rs`, shared with pull);
//! then the neighbours are found again (k-d trees) and the step repeats. Each quadratic is an
//! upper bound of the objective that touches it at the current a (nearest neighbours minimize
//! every term), so the objective never rises from one step to the next: a fit never ends worse
//! than where it started.

use crate::geometry::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

/// Symmetric Chamfer distance as the losses use it: mean squared distance from each point to
/// its nearest target point, plus the same from the target's side.
pub fn chamfer(points: &[Vec3], target: &Nearest) -> f64 {
    Matching::new(points, target).distance
}

/// Nearest neighbours both ways between a point set and the target, and their Chamfer distance.
struct Matching {
    /// For each point, its nearest target point.
    there: Vec<usize>,
    /// For each target point, its nearest point.
    back: Vec<usize>,
    distance: f64,
}

/// Queries per rayon task: small enough to share 2 cores, large enough to amortize the split.
const QUERY_CHUNK: usize = 512;

impl Matching {
    fn new(points: &[Vec3], target: &Nearest) -> Matching {
        let query = |tree: &Nearest, qs: &[Vec3]| -> Vec<(usize, f64)> {
            qs.par_chunks(QUERY_CHUNK).flat_map_iter(|c| c.iter().map(|q| tree.nearest(q))).collect()
        };
        let there = query(target, points);
        let back = query(&Nearest::new(points), &target.points);
        let mean = |v: &[(usize, f64)]| v.iter().map(|x| x.1).sum::<f64>() / v.len() as f64;
        let distance = mean(&there) + mean(&back);
        Matching {
            there: there.into_iter().map(|x| x.0).collect(),
            back: back.into_iter().map(|x| x.0).collect(),
            distance,
        }
    }
}

/// Nearest-neighbour queries into a fixed point set.
pub struct Nearest {
    points: Vec<Vec3>,
    tree: Option<ImmutableKdTree<f64, 3>>,
}

/// Below this many points a scan beats building a tree.
const TREE_MIN_POINTS: usize = 64;

impl Nearest {
    /// `points` must be finite and not empty (the fit checks both before it gets here).
    pub fn new(points: &[Vec3]) -> Nearest {
        let tree = if points.len() >= TREE_MIN_POINTS { ImmutableKdTree::new_from_slice(points).ok() } else { None };
        Nearest { points: points.to_vec(), tree }
    }

    /// Index of the nearest point, and its squared distance.
    pub fn nearest(&self, q: &Vec3) -> (usize, f64) {
        if let Some(tree) = &self.tree {
            let n = tree.query(q).nearest_one::<SquaredEuclidean<f64>>().execute();
            return (n.item as usize, n.distance);
        }
        let d2 = |p: &Vec3| (0..3).map(|d| (p[d] - q[d]) * (p[d] - q[d])).sum::<f64>();
        self.points.iter().enumerate().map(|(i, p)| (i, d2(p))).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 0.0))
    }
}

/// A fitting problem: the undeformed points, each coefficient's displacement field over them,
/// each coefficient's limits, and the target.
pub struct Problem<'a> {
    points: &'a [Vec3],
    /// Row-major (point, axis, coefficient): D_j(i)[d] at `(i * 3 + d) * k + j`.
    fields: Vec<f64>,
    limits: Vec<(f64, f64)>,
    target: &'a Nearest,
    /// lambda G1 with G1 = sum_i D(i)^T D(i) / p: the stiffness term is a^T stiffness a.
    stiffness: Vec<f64>,
}

pub struct Solution {
    pub coefficients: Vec<f64>,
    /// The Chamfer distance at the solution, and the objective (with the stiffness term).
    pub distance: f64,
    pub objective: f64,
    pub steps: usize,
}

/// Steps stop when the distance falls by less than this fraction.
const RELATIVE_TOLERANCE: f64 = 1e-4;

impl<'a> Problem<'a> {
    /// `fields[j]` is D_j over `points`; `limits[j]` bounds a_j.
    pub fn new(
        points: &'a [Vec3],
        fields: &[Vec<Vec3>],
        limits: Vec<(f64, f64)>,
        target: &'a Nearest,
        stiffness: f64,
    ) -> Problem<'a> {
        let k = fields.len();
        let mut flat = vec![0.0; points.len() * 3 * k];
        for (j, field) in fields.iter().enumerate() {
            for (i, v) in field.iter().enumerate() {
                for d in 0..3 {
                    flat[(i * 3 + d) * k + j] = v[d];
                }
            }
        }
        let p = points.len().max(1) as f64;
        let mut g1 = vec![0.0; k * k];
        for row in flat.chunks_exact(k.max(1)) {
            for (r, &fr) in row.iter().enumerate() {
                for (c, &fc) in row.iter().enumerate() {
                    g1[r * k + c] += stiffness * fr * fc / p;
                }
            }
        }
        Problem { points, fields: flat, limits, target, stiffness: g1 }
    }

    /// a^T (lambda G1) a.
    fn stiffness_term(&self, a: &[f64]) -> f64 {
        let k = self.len();
        (0..k).map(|r| a[r] * (0..k).map(|c| self.stiffness[r * k + c] * a[c]).sum::<f64>()).sum()
    }

    pub fn len(&self) -> usize {
        self.limits.len()
    }

    pub fn is_empty(&self) -> bool {
        self.limits.is_empty()
    }

    /// P + sum_j a_j D_j.
    pub fn moved(&self, a: &[f64]) -> Vec<Vec3> {
        let k = self.len();
        self.points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                std::array::from_fn(|d| {
                    let row = &self.fields[(i * 3 + d) * k..(i * 3 + d + 1) * k];
                    p[d] + row.iter().zip(a).map(|(f, a)| f * a).sum::<f64>()
                })
            })
            .collect()
    }

    /// Minimizes the Chamfer distance from `start` (clamped into the limits), with coefficients
    /// whose entry in `free` is false held where they start.
    pub fn solve(&self, start: &[f64], free: &[bool], max_steps: usize) -> Solution {
        let mut a: Vec<f64> = start.iter().zip(&self.limits).map(|(&x, &(lo, hi))| x.clamp(lo, hi)).collect();
        let mut matching = Matching::new(&self.moved(&a), self.target);
        let mut objective = matching.distance + self.stiffness_term(&a);
        let mut steps = 0;
        while steps < max_steps {
            let next = self.step(&matching, &a, free);
            let next_matching = Matching::new(&self.moved(&next), self.target);
            let next_objective = next_matching.distance + self.stiffness_term(&next);
            steps += 1;
            // the bound guarantees no rise up to rounding; keep the better one regardless
            if !(next_objective < objective) {
                break;
            }
            let gain = objective - next_objective;
            a = next;
            matching = next_matching;
            objective = next_objective;
            if gain <= RELATIVE_TOLERANCE * objective {
                break;
            }
        }
        Solution { coefficients: a, distance: matching.distance, objective, steps }
    }

    /// The exact minimum of the quadratic upper bound at `a` (the matching's neighbours fixed).
    fn step(&self, matching: &Matching, a: &[f64], free: &[bool]) -> Vec<f64> {
        let (p, q, k) = (self.points.len(), self.target.points.len(), self.len());
        // each point's weight: 1/p for its own term, 1/q for each target point it is nearest to
        let mut weight = vec![1.0 / p as f64; p];
        // residual targets: sum over the terms a point is in of weight * (P_i - T)
        let mut pull = vec![[0.0; 3]; p];
        for (i, &t) in matching.there.iter().enumerate() {
            let t = self.target.points[t];
            for d in 0..3 {
                pull[i][d] += (self.points[i][d] - t[d]) / p as f64;
            }
        }
        for (t, &i) in self.target.points.iter().zip(&matching.back) {
            weight[i] += 1.0 / q as f64;
            for d in 0..3 {
                pull[i][d] += (self.points[i][d] - t[d]) / q as f64;
            }
        }
        // E(a) = a^T G a + 2 h^T a + const: partial sums over fixed chunks of points in parallel,
        // added in chunk order, so the result does not depend on the thread count
        let partial = |chunk: usize| {
            let (mut g, mut h) = (vec![0.0; k * k], vec![0.0; k]);
            for i in chunk * QUERY_CHUNK..((chunk + 1) * QUERY_CHUNK).min(p) {
                for d in 0..3 {
                    let row = &self.fields[(i * 3 + d) * k..(i * 3 + d + 1) * k];
                    for (r, &fr) in row.iter().enumerate() {
                        if fr == 0.0 {
                            continue;
                        }
                        h[r] += fr * pull[i][d];
                        let wf = weight[i] * fr;
                        for (c, &fc) in row.iter().enumerate().skip(r) {
                            g[r * k + c] += wf * fc;
                        }
                    }
                }
            }
            (g, h)
        };
        let parts: Vec<(Vec<f64>, Vec<f64>)> = (0..p.div_ceil(QUERY_CHUNK)).into_par_iter().map(partial).collect();
        let (mut g, mut h) = (vec![0.0; k * k], vec![0.0; k]);
        for (pg, ph) in parts {
            g.iter_mut().zip(pg).for_each(|(a, b)| *a += b);
            h.iter_mut().zip(ph).for_each(|(a, b)| *a += b);
        }
        for r in 0..k {
            for c in 0..r {
                g[r * k + c] = g[c * k + r];
            }
        }
        g.iter_mut().zip(&self.stiffness).for_each(|(g, s)| *g += s);
        super::box_quadratic::minimize(&g, &h, a, &self.limits, free, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<Vec3> {
        (0..n * n).map(|i| [(i % n) as f64 / n as f64, (i / n) as f64 / n as f64, ((i * 7) % 5) as f64 * 0.1]).collect()
    }

    #[test]
    fn recovers_a_stretch_and_a_shift() {
        let points = grid(12);
        let stretch: Vec<Vec3> = points.iter().map(|p| [p[0] - 0.5, 0.0, 0.0]).collect();
        let shift: Vec<Vec3> = points.iter().map(|_| [0.0, 0.0, 1.0]).collect();
        let truth = [0.3, -0.2];
        let target: Vec<Vec3> =
            points.iter().map(|p| [p[0] + truth[0] * (p[0] - 0.5), p[1], p[2] + truth[1]]).collect();
        let tree = Nearest::new(&target);
        let problem = Problem::new(&points, &[stretch, shift], vec![(-1.0, 1.0); 2], &tree, 0.0);
        let s = problem.solve(&[0.0, 0.0], &[true, true], 100);
        assert!(s.distance < 1e-12, "{}", s.distance);
        assert!((s.coefficients[0] - truth[0]).abs() < 1e-6 && (s.coefficients[1] - truth[1]).abs() < 1e-6);
    }

    #[test]
    fn never_rises_and_stays_in_the_limits() {
        let points = grid(10);
        let fields: Vec<Vec<Vec3>> = (0..3)
            .map(|j| points.iter().map(|p| [(p[1] * (j + 1) as f64).sin(), p[0] * j as f64, 0.3]).collect())
            .collect();
        let target: Vec<Vec3> = points.iter().map(|p| [p[0] * 1.7 + 0.2, p[1] - 0.3, p[2] * 0.2]).collect();
        let tree = Nearest::new(&target);
        let limits = vec![(-0.1, 0.2), (-0.05, 0.05), (-1.0, 0.0)];
        let problem = Problem::new(&points, &fields, limits.clone(), &tree, 0.01);
        let start = [0.05, 0.0, -0.5];
        let before = chamfer(&problem.moved(&start), &tree) + problem.stiffness_term(&start);
        let s = problem.solve(&start, &[true; 3], 50);
        assert!(s.objective <= before);
        assert!(s.coefficients.iter().zip(&limits).all(|(a, (lo, hi))| lo <= a && a <= hi));
        assert_eq!(s.distance, chamfer(&problem.moved(&s.coefficients), &tree));
    }

    #[test]
    fn a_self_fit_stays_put() {
        let points = grid(9);
        let fields: Vec<Vec<Vec3>> =
            (0..2).map(|j| points.iter().map(|p| [p[1] * j as f64, p[0], (p[2] + 1.0) * 0.5]).collect()).collect();
        let tree = Nearest::new(&points);
        let problem = Problem::new(&points, &fields, vec![(-1.0, 1.0); 2], &tree, 0.0);
        let s = problem.solve(&[0.0, 0.0], &[true, true], 50);
        assert_eq!(s.coefficients, vec![0.0, 0.0]);
        assert_eq!(s.distance, 0.0);
    }

    #[test]
    fn tree_and_scan_agree() {
        let points = grid(11);
        let tree = Nearest::new(&points);
        assert!(tree.tree.is_some());
        let scan = Nearest { points: points.clone(), tree: None };
        for q in [[0.31, 0.77, 0.1], [-1.0, 2.0, 0.0], [0.5, 0.5, 0.5]] {
            assert_eq!(tree.nearest(&q).1, scan.nearest(&q).1);
        }
    }
}
