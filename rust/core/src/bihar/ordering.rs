//! A fill-reducing ordering for the Cholesky factor of A_uu: geometric nested dissection.
//!
//! A couples only nearby vertices, so splitting the vertices at the median of the longest axis
//! and taking as separator the vertices of one half that have a neighbour in the other cuts the
//! graph in two. Ordering each half first (recursively) and the separator last confines fill to
//! the separators: on volumetric meshes this gives several times less fill than minimum degree.

use crate::geometry::Vec3;

/// Halves smaller than this are ordered as they come.
const LEAF: usize = 64;

/// `order[k]` is the vertex eliminated k-th. `adjacency` lists each vertex's neighbours (both
/// directions); `points` are the vertices' positions.
pub fn nested_dissection(points: &[Vec3], adjacency: &Adjacency) -> Vec<usize> {
    let n = points.len();
    let mut order = Vec::with_capacity(n);
    let mut side = vec![0u32; n];
    let mut next_label = 1u32;
    let mut nodes: Vec<usize> = (0..n).collect();
    dissect(points, adjacency, &mut nodes, &mut side, &mut next_label, &mut order);
    order
}

fn dissect(
    points: &[Vec3],
    adj: &Adjacency,
    nodes: &mut [usize],
    side: &mut [u32],
    label: &mut u32,
    order: &mut Vec<usize>,
) {
    if nodes.len() <= LEAF {
        order.extend_from_slice(nodes);
        return;
    }
    let axis = longest_axis(points, nodes);
    let mid = nodes.len() / 2;
    nodes.select_nth_unstable_by(mid, |&a, &b| points[a][axis].total_cmp(&points[b][axis]).then(a.cmp(&b)));
    let (left, right) = nodes.split_at_mut(mid);
    let left_label = *label;
    *label += 1;
    for &v in left.iter() {
        side[v] = left_label;
    }
    // separator: the vertices of the right half with a neighbour on the left
    let mut separator = Vec::new();
    let mut rest = Vec::with_capacity(right.len());
    for &v in right.iter() {
        if adj.neighbours(v).iter().any(|&u| side[u] == left_label) {
            separator.push(v);
        } else {
            rest.push(v);
        }
    }
    let mut left = left.to_vec();
    dissect(points, adj, &mut left, side, label, order);
    dissect(points, adj, &mut rest, side, label, order);
    order.extend(separator);
}

fn longest_axis(points: &[Vec3], nodes: &[usize]) -> usize {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in nodes {
        for k in 0..3 {
            lo[k] = lo[k].min(points[v][k]);
            hi[k] = hi[k].max(points[v][k]);
        }
    }
    (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0)
}

/// Symmetric adjacency lists in compressed form.
pub struct Adjacency {
    ptr: Vec<usize>,
    list: Vec<usize>,
}

impl Adjacency {
    /// From the lower triangle of a symmetric pattern in compressed columns (diagonal ignored).
    pub fn from_lower(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Adjacency {
        let mut degree = vec![0usize; n + 1];
        for j in 0..n {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                if i != j {
                    degree[i + 1] += 1;
                    degree[j + 1] += 1;
                }
            }
        }
        for v in 0..n {
            degree[v + 1] += degree[v];
        }
        let ptr = degree;
        let mut fill = ptr.clone();
        let mut list = vec![0usize; ptr[n]];
        for j in 0..n {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                if i != j {
                    list[fill[i]] = j;
                    fill[i] += 1;
                    list[fill[j]] = i;
                    fill[j] += 1;
                }
            }
        }
        Adjacency { ptr, list }
    }

    fn neighbours(&self, v: usize) -> &[usize] {
        &self.list[self.ptr[v]..self.ptr[v + 1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordering_is_a_permutation_and_separates() {
        // a 20x20 grid graph with 4-neighbour coupling
        let n = 20;
        let points: Vec<Vec3> = (0..n * n).map(|i| [(i % n) as f64, (i / n) as f64, 0.0]).collect();
        let mut col_ptr = vec![0];
        let mut rows = Vec::new();
        for j in 0..n * n {
            rows.push(j);
            if j % n + 1 < n {
                rows.push(j + 1);
            }
            if j + n < n * n {
                rows.push(j + n);
            }
            col_ptr.push(rows.len());
        }
        let adj = Adjacency::from_lower(n * n, &col_ptr, &rows);
        let order = nested_dissection(&points, &adj);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..n * n).collect::<Vec<_>>());
        // the last vertices eliminated form the top separator: a line across the grid
        let top: Vec<usize> = order[order.len() - n..].to_vec();
        let xs: std::collections::HashSet<usize> = top.iter().map(|&v| v % n).collect();
        let ys: std::collections::HashSet<usize> = top.iter().map(|&v| v / n).collect();
        assert!(xs.len() == 1 || ys.len() == 1, "{top:?}");
    }
}
