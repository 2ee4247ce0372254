//! Welding of coincident vertices on a grid of cells as wide as the tolerance. Deterministic:
//! each vertex merges into the earliest kept vertex within the tolerance, kept vertices keep
//! their file position, and the output is in order of first appearance.
//!
//! Exact duplicates go first, by sorting: each is one with its first occurrence whatever the
//! tolerance (they are in the same cell and at distance 0 of the same kept vertices), and a
//! point repeated k times (the centre of a fan, as STL stores it; a glTF node listed k times)
//! would otherwise make k^2 / 2 candidate pairs. The rest welds on the distinct points.
//!
//! Vertices within the tolerance of each other lie in the same or neighbouring cells. The
//! candidate pairs (any two vertices in neighbouring cells within the tolerance) are found in
//! parallel over the vertices sorted by cell; on real meshes they are rare, so the file-order
//! pass that decides which vertex is kept only visits them. Which pairs exist does not depend
//! on the order they are found in, so the result is the same for any thread count.

use rayon::prelude::*;

/// Vertices per parallel task of the pair search.
const CHUNK: usize = 1 << 14;

/// Returns the kept vertices and, for each input vertex, the index of the one it became.
/// `tolerance` must be finite and non-negative, and every coordinate's distance from `origin`
/// at most `1e9 * tolerance` (so cell coordinates fit an i64 easily).
pub(crate) fn weld(positions: &[[f64; 3]], origin: [f64; 3], tolerance: f64) -> (Vec<[f64; 3]>, Vec<usize>) {
    let (distinct, first) = weld_exact(positions);
    if tolerance == 0.0 {
        return (distinct, first);
    }
    let (kept, map) = weld_distinct(&distinct, origin, tolerance);
    (kept, first.par_iter().map(|&d| map[d]).collect())
}

/// `weld` of points that are all distinct.
fn weld_distinct(positions: &[[f64; 3]], origin: [f64; 3], tolerance: f64) -> (Vec<[f64; 3]>, Vec<usize>) {
    let cell = |p: &[f64; 3]| -> [i64; 3] { std::array::from_fn(|k| ((p[k] - origin[k]) / tolerance).floor() as i64) };
    let mut sorted: Vec<([i64; 3], usize)> = positions.par_iter().enumerate().map(|(i, p)| (cell(p), i)).collect();
    sorted.par_sort_unstable();
    // (later, earlier) pairs within the tolerance, the earlier one in a neighbouring cell.
    let mut pairs: Vec<(usize, usize)> = sorted
        .par_chunks(CHUNK)
        .enumerate()
        .flat_map_iter(|(c, chunk)| near_pairs(&sorted, c * CHUNK, chunk.len(), positions, tolerance))
        .collect();
    pairs.par_sort_unstable();
    // In file order: a vertex with earlier partners joins the earliest one that was kept.
    let mut joins: Vec<(usize, usize)> = Vec::new();
    for group in pairs.chunk_by(|a, b| a.0 == b.0) {
        let kept = |j: &usize| joins.binary_search_by_key(j, |&(i, _)| i).is_err();
        if let Some(j) = group.iter().map(|&(_, j)| j).filter(kept).min() {
            joins.push((group[0].0, j));
        }
    }
    let mut kept = Vec::new();
    let mut map: Vec<usize> = Vec::with_capacity(positions.len());
    let mut next = joins.iter().peekable();
    for (i, p) in positions.iter().enumerate() {
        let index = match next.next_if(|&&(v, _)| v == i) {
            Some(&(_, j)) => map[j],
            None => {
                kept.push(*p);
                kept.len() - 1
            }
        };
        map.push(index);
    }
    (kept, map)
}

/// Exact duplicates merged into their first occurrence, the distinct points in order of first
/// appearance (what a zero tolerance gives: all vertices at one point, a zero bounding box).
fn weld_exact(positions: &[[f64; 3]]) -> (Vec<[f64; 3]>, Vec<usize>) {
    // +0.0 and -0.0 are one point.
    let mut keyed: Vec<([u64; 3], usize)> =
        positions.par_iter().enumerate().map(|(i, p)| (p.map(|x| (x + 0.0).to_bits()), i)).collect();
    keyed.par_sort_unstable();
    let mut first: Vec<usize> = (0..positions.len()).collect();
    for group in keyed.chunk_by(|a, b| a.0 == b.0) {
        for &(_, i) in &group[1..] {
            first[i] = group[0].1;
        }
    }
    let mut kept = Vec::new();
    let mut map: Vec<usize> = Vec::with_capacity(positions.len());
    for (i, &f) in first.iter().enumerate() {
        if f == i {
            kept.push(positions[i]);
            map.push(kept.len() - 1);
        } else {
            map.push(map[f]);
        }
    }
    (kept, map)
}

/// The pairs (i, j), j < i, within the tolerance with j in a cell next to i's (the 27 around it),
/// for the `len` sorted entries from `start`. The neighbouring cells with the same first two
/// coordinates form a run of the sorted order, and as the entries advance each of the 9 runs
/// only moves forward, so one cursor per run finds them all.
fn near_pairs(
    sorted: &[([i64; 3], usize)],
    start: usize,
    len: usize,
    positions: &[[f64; 3]],
    tolerance: f64,
) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut cursor = [usize::MAX; 9];
    for &(c, i) in &sorted[start..start + len] {
        for (r, cur) in cursor.iter_mut().enumerate() {
            let (dx, dy) = ((r / 3) as i64 - 1, (r % 3) as i64 - 1);
            let lo = [c[0].saturating_add(dx), c[1].saturating_add(dy), c[2].saturating_sub(1)];
            let hi = [lo[0], lo[1], c[2].saturating_add(1)];
            if *cur == usize::MAX {
                *cur = sorted.partition_point(|e| e.0 < lo);
            }
            while *cur < sorted.len() && sorted[*cur].0 < lo {
                *cur += 1;
            }
            for &(other, j) in sorted[*cur..].iter().take_while(|e| e.0 <= hi) {
                debug_assert!(other >= lo);
                if j < i && distance(positions[j], positions[i]) <= tolerance {
                    out.push((i, j));
                }
            }
        }
    }
    out
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1]).hypot(a[2] - b[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_within_tolerance_into_the_first() {
        let positions = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5e-9, 0.0, 0.0], [1.0, 0.9e-9, 0.0], [0.0, 2e-9, 0.0]];
        let (kept, map) = weld(&positions, [0.0; 3], 1e-9);
        assert_eq!(kept, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2e-9, 0.0]]);
        assert_eq!(map, vec![0, 1, 0, 1, 2]);
    }

    #[test]
    fn finds_partners_across_cell_boundaries() {
        // 0.99e-9 and 1.01e-9 lie in different cells but are 2e-11 apart.
        let positions = [[0.99e-9, 0.0, 0.0], [1.01e-9, 0.0, 0.0], [-0.5e-9, 0.0, 0.0]];
        let (kept, map) = weld(&positions, [-1.0, -1.0, -1.0], 1e-9);
        assert_eq!(map, vec![0, 0, 1]);
        assert_eq!(kept.len(), 2);
    }

    #[test]
    fn chooses_the_earliest_partner() {
        // Vertex 2 is within tolerance of both kept vertices 0 and 1.
        let positions = [[0.0, 0.0, 0.0], [1.5e-9, 0.0, 0.0], [0.75e-9, 0.0, 0.0]];
        let (_, map) = weld(&positions, [0.0; 3], 1e-9);
        assert_eq!(map, vec![0, 1, 0]);
    }

    /// The definition, one vertex at a time: the earliest kept vertex within the tolerance whose
    /// cell is next to the vertex's, else a new kept vertex.
    fn weld_one_by_one(positions: &[[f64; 3]], origin: [f64; 3], tolerance: f64) -> (Vec<[f64; 3]>, Vec<usize>) {
        let cell =
            |p: &[f64; 3]| -> [i64; 3] { std::array::from_fn(|k| ((p[k] - origin[k]) / tolerance).floor() as i64) };
        let mut kept: Vec<[f64; 3]> = Vec::new();
        let mut map = Vec::new();
        for p in positions {
            let near = |q: &[f64; 3]| (0..3).all(|k| (cell(q)[k] - cell(p)[k]).abs() <= 1);
            match kept.iter().position(|q| near(q) && distance(*q, *p) <= tolerance) {
                Some(k) => map.push(k),
                None => {
                    kept.push(*p);
                    map.push(kept.len() - 1);
                }
            }
        }
        (kept, map)
    }

    #[test]
    fn clusters_and_chains_weld_as_one_vertex_at_a_time() {
        // Points on a coarse grid, each repeated with offsets around the tolerance, so that
        // clusters straddle cell boundaries and chains form (a within tolerance of b, b of c,
        // not a of c), in a scrambled order.
        let tolerance = 1e-3;
        let mut positions = Vec::new();
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for i in 0..400 {
            let b = i % 50;
            let base = [(b % 5) as f64 * 0.01, ((b / 5) % 5) as f64 * 0.01, (b / 25) as f64 * 0.01];
            positions.push(std::array::from_fn(|k| base[k] + (next() - 0.5) * 1.2 * tolerance));
        }
        let (kept, map) = weld(&positions, [-0.1; 3], tolerance);
        assert_eq!((kept.clone(), map.clone()), weld_one_by_one(&positions, [-0.1; 3], tolerance));
        assert!(
            kept.len() < positions.len() / 2 && kept.len() > 50,
            "{} kept: the test should weld a lot, not all",
            kept.len()
        );
    }

    #[test]
    fn exact_duplicates_weld_as_one_vertex_at_a_time() {
        // The clusters of the test above with every point repeated, interleaved.
        let tolerance = 1e-3;
        let mut positions: Vec<[f64; 3]> = Vec::new();
        for i in 0..300 {
            let x = (i % 7) as f64 * 0.6e-3;
            positions.push([x, (i % 3) as f64 * 0.01, 0.0]);
            positions.push([(i % 5) as f64 * 0.7e-3, 0.0, -0.0]);
        }
        assert_eq!(weld(&positions, [-0.1; 3], tolerance), weld_one_by_one(&positions, [-0.1; 3], tolerance));
    }

    #[test]
    fn a_point_repeated_many_times_costs_no_pairs() {
        // A fan of 50000 triangles as STL stores it: the centre once per triangle. Each copy was
        // paired with every earlier one (1.25e9 pairs, 20 GB).
        let n = 50_000;
        let mut positions = Vec::with_capacity(3 * n);
        let rim = |i: usize| {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            [a.cos(), a.sin(), 0.0]
        };
        for i in 0..n {
            positions.extend([[0.0, 0.0, 0.0], rim(i), rim((i + 1) % n)]);
        }
        let (kept, map) = weld(&positions, [-1.0, -1.0, 0.0], 2e-9);
        assert_eq!(kept.len(), n + 1);
        assert_eq!(&map[..7], &[0, 1, 2, 0, 2, 3, 0]);
    }

    #[test]
    fn zero_tolerance_merges_exact_duplicates_only() {
        let positions = [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [0.0, -0.0, 0.0], [0.0, 0.0, 0.0]];
        let (kept, map) = weld(&positions, [0.0; 3], 0.0);
        assert_eq!(kept.len(), 2);
        assert_eq!(map, vec![0, 0, 1, 1]);
    }
}
