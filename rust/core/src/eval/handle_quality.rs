//! What an artist meets on each slider, in numbers, per shape: with D_i = W M_i the vertex field
//! of handle i and [L, R] its range,
//! - travel: max(|L|, |R|) max_v |D_i(v)| over the bounding-box diagonal, the largest vertex
//!   move at the slider's farther end;
//! - balance: min(|L|, |R|) / max(|L|, |R|), 1 when both ends go as far;
//! - asymmetry: |D - S D o S| / (2 |D|) on mirror-symmetric shapes (S mirrors X; D o S is D at
//!   the vertex nearest each vertex's mirror image): 0 for a symmetric field, 1 antisymmetric;
//! - twins: pairs of handles whose fields have |cos| > `TWIN_COSINE`.
//!
//! Handles named "unused" and handles whose range is empty are left out (they get no slider).

use crate::data::symmetry::asymmetry as shape_asymmetry;
use crate::data::Shape;
use crate::geometry::{bounding_box, norm, Vec3};
use crate::nets::{HandlesResult, Model};
use crate::Result;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use serde::Serialize;

pub const TWIN_COSINE: f64 = 0.8;
/// Shapes whose sample asymmetry (data::symmetry, about 1 when symmetric) is at most this count
/// as mirror-symmetric.
pub const SYMMETRIC_SHAPE: f64 = 1.5;
/// A range end below this moves nothing.
const EMPTY_RANGE: f64 = 1e-9;

/// The measures of one shape.
#[derive(Debug, Clone, Serialize)]
pub struct ShapeHandles {
    pub shape: String,
    /// Per handle (None for handles left out): travel in % of the diagonal, balance, asymmetry
    /// (None on an asymmetric shape).
    pub travel: Vec<Option<f64>>,
    pub balance: Vec<Option<f64>>,
    pub asymmetry: Vec<Option<f64>>,
    pub twins: Vec<(usize, usize)>,
    pub symmetric: bool,
}

/// Summary over a group of shapes (real or procedural).
#[derive(Debug, Clone, Serialize)]
pub struct HandleQuality {
    pub group: String,
    pub shapes: usize,
    pub symmetric_shapes: usize,
    /// Handles with a slider.
    pub handles: usize,
    /// Medians over every (shape, handle): travel in % of the diagonal, balance.
    pub travel_median: f64,
    pub balance_median: f64,
    /// Mean over every (symmetric shape, handle); None without symmetric shapes.
    pub asymmetry_mean: Option<f64>,
    pub twins_per_shape: f64,
    /// Per handle, means over the group's shapes (None for handles left out).
    pub handle_travel: Vec<Option<f64>>,
    pub handle_balance: Vec<Option<f64>>,
    pub handle_asymmetry: Vec<Option<f64>>,
    /// How often each pair of handles are twins, in % of the shapes (pairs above 0 only).
    pub twin_pairs: Vec<(usize, usize, f64)>,
}

/// The measures of every slider handle of `model` on one shape, its handles `h`.
pub fn measure(model: &Model, shape: &Shape, h: &HandlesResult) -> Result<ShapeHandles> {
    let (m, c, _) = h.handles.dim();
    let sliders = model.metadata.sliders();
    let diagonal = diagonal(&shape.vertices);
    let symmetric = shape_asymmetry(&shape.points) <= SYMMETRIC_SHAPE;
    let mirror = if symmetric { Some(mirror_vertex(&shape.vertices)) } else { None };
    let mut fields: Vec<Option<Vec<Vec3>>> = Vec::with_capacity(m);
    let (mut travel, mut balance, mut asymmetry) = (vec![None; m], vec![None; m], vec![None; m]);
    for j in 0..m {
        let (lo, hi) = (h.ranges[[j, 0]].abs(), h.ranges[[j, 1]].abs());
        let end = lo.max(hi);
        if !sliders[j] || end < EMPTY_RANGE {
            fields.push(None);
            continue;
        }
        let d: Vec<Vec3> = shape
            .weights
            .rows()
            .into_iter()
            .map(|w| std::array::from_fn(|a| (0..c).map(|k| w[k] * h.handles[[j, k, a]]).sum()))
            .collect();
        let reach = d.iter().map(|v| norm(*v)).fold(0.0, f64::max);
        travel[j] = Some(100.0 * end * reach / diagonal.max(1e-300));
        balance[j] = Some(lo.min(hi) / end);
        if let Some(mirror) = &mirror {
            asymmetry[j] = Some(field_asymmetry(&d, mirror));
        }
        fields.push(Some(d));
    }
    let mut twins = Vec::new();
    for i in 0..m {
        for j in i + 1..m {
            if let (Some(a), Some(b)) = (&fields[i], &fields[j]) {
                if cosine(a, b).abs() > TWIN_COSINE {
                    twins.push((i, j));
                }
            }
        }
    }
    Ok(ShapeHandles { shape: shape.name.clone(), travel, balance, asymmetry, twins, symmetric })
}

/// The group's summary.
pub fn summarize(group: &str, measured: &[ShapeHandles], handles: usize) -> HandleQuality {
    let all = |f: &dyn Fn(&ShapeHandles) -> &Vec<Option<f64>>| -> Vec<f64> {
        measured.iter().flat_map(|s| f(s).iter().flatten().copied()).collect()
    };
    let per_handle = |f: &dyn Fn(&ShapeHandles) -> &Vec<Option<f64>>| -> Vec<Option<f64>> {
        (0..handles)
            .map(|j| {
                let v: Vec<f64> = measured.iter().filter_map(|s| f(s)[j]).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            })
            .collect()
    };
    let asym = all(&|s| &s.asymmetry);
    let mut counts = std::collections::BTreeMap::new();
    for s in measured {
        for &pair in &s.twins {
            *counts.entry(pair).or_insert(0usize) += 1;
        }
    }
    let n = measured.len().max(1) as f64;
    HandleQuality {
        group: group.to_string(),
        shapes: measured.len(),
        symmetric_shapes: measured.iter().filter(|s| s.symmetric).count(),
        handles: (0..handles).filter(|&j| measured.iter().any(|s| s.travel[j].is_some())).count(),
        travel_median: median(all(&|s| &s.travel)),
        balance_median: median(all(&|s| &s.balance)),
        asymmetry_mean: (!asym.is_empty()).then(|| asym.iter().sum::<f64>() / asym.len() as f64),
        twins_per_shape: measured.iter().map(|s| s.twins.len()).sum::<usize>() as f64 / n,
        handle_travel: per_handle(&|s| &s.travel),
        handle_balance: per_handle(&|s| &s.balance),
        handle_asymmetry: per_handle(&|s| &s.asymmetry),
        twin_pairs: counts.into_iter().map(|((i, j), k)| (i, j, 100.0 * k as f64 / n)).collect(),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let h = v.len() / 2;
    if v.len() % 2 == 1 {
        v[h]
    } else {
        0.5 * (v[h - 1] + v[h])
    }
}

pub fn diagonal(vertices: &[Vec3]) -> f64 {
    bounding_box(vertices).map_or(0.0, |(lo, hi)| norm(std::array::from_fn(|a| hi[a] - lo[a])))
}

/// For each vertex, the vertex nearest its mirror image (-x, y, z).
pub fn mirror_vertex(vertices: &[Vec3]) -> Vec<usize> {
    let tree: ImmutableKdTree<f64, 3> = match ImmutableKdTree::new_from_slice(vertices) {
        Ok(t) => t,
        Err(_) => return (0..vertices.len()).collect(),
    };
    vertices
        .iter()
        .map(|p| tree.query(&[-p[0], p[1], p[2]]).nearest_one::<SquaredEuclidean<f64>>().execute().item as usize)
        .collect()
}

/// |D - S D o S| / (2 |D|), Frobenius norms over the vertices.
pub fn field_asymmetry(d: &[Vec3], mirror: &[usize]) -> f64 {
    let (mut diff, mut total) = (0.0, 0.0);
    for (v, &w) in d.iter().zip(mirror) {
        let s = [-d[w][0], d[w][1], d[w][2]];
        diff += (0..3).map(|a| (v[a] - s[a]).powi(2)).sum::<f64>();
        total += (0..3).map(|a| v[a] * v[a]).sum::<f64>();
    }
    if total == 0.0 {
        0.0
    } else {
        diff.sqrt() / (2.0 * total.sqrt())
    }
}

fn cosine(a: &[Vec3], b: &[Vec3]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| (0..3).map(|k| x[k] * y[k]).sum::<f64>()).sum();
    let na: f64 = a.iter().map(|x| (0..3).map(|k| x[k] * x[k]).sum::<f64>()).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| (0..3).map(|k| x[k] * x[k]).sum::<f64>()).sum::<f64>().sqrt();
    if na == 0.0 || nb == 0.0 {
        0.0
    } else {
        dot / (na * nb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asymmetry_is_zero_for_mirror_fields_and_one_for_antisymmetric_ones() {
        let v = vec![[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [0.2, 1.0, 0.0], [-0.2, 1.0, 0.0]];
        let mirror = mirror_vertex(&v);
        assert_eq!(mirror, vec![1, 0, 3, 2]);
        // both sides move outwards and up alike: symmetric
        let sym = vec![[1.0, 0.0, 1.0], [-1.0, 0.0, 1.0], [0.5, 0.2, 0.0], [-0.5, 0.2, 0.0]];
        assert!(field_asymmetry(&sym, &mirror).abs() < 1e-12);
        // everything moves to +x: antisymmetric
        let anti = vec![[1.0, 0.0, 0.0]; 4];
        assert!((field_asymmetry(&anti, &mirror) - 1.0).abs() < 1e-12);
        // only one side moves: half way
        let one = vec![[0.0, 0.0, 1.0], [0.0; 3], [0.0; 3], [0.0; 3]];
        assert!((field_asymmetry(&one, &mirror) - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn summary_medians_means_and_twin_shares() {
        let s = |travel: [f64; 2], balance: [f64; 2], twins: Vec<(usize, usize)>| ShapeHandles {
            shape: "s".into(),
            travel: travel.iter().map(|&t| Some(t)).collect(),
            balance: balance.iter().map(|&b| Some(b)).collect(),
            asymmetry: vec![Some(0.1), None],
            twins,
            symmetric: true,
        };
        let q = summarize("real", &[s([1.0, 3.0], [0.2, 0.4], vec![(0, 1)]), s([5.0, 7.0], [0.6, 1.0], vec![])], 2);
        assert_eq!((q.travel_median, q.balance_median), (4.0, 0.5));
        assert_eq!(q.asymmetry_mean, Some(0.1));
        assert_eq!(q.twins_per_shape, 0.5);
        assert_eq!(q.handle_travel, vec![Some(3.0), Some(5.0)]);
        assert_eq!(q.twin_pairs, vec![(0, 1, 50.0)]);
        assert_eq!(q.handles, 2);
    }

    #[test]
    fn cosine_sees_twins_and_opposites() {
        let a = vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let b: Vec<Vec3> = a.iter().map(|v| v.map(|x| -2.0 * x)).collect();
        assert!((cosine(&a, &b) + 1.0).abs() < 1e-12);
        assert_eq!(cosine(&a, &[[0.0, 0.0, 1.0], [0.0; 3]]), 0.0);
        assert!((diagonal(&[[0.0, 0.0, 0.0], [1.0, 2.0, 2.0]]) - 3.0).abs() < 1e-12);
    }
}
