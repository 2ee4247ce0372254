//! Welding of coincident vertices by spatial hashing. Deterministic: each vertex merges into
//! the earliest kept vertex within the tolerance, kept vertices keep their file position, and
//! the output is in order of first appearance (the hash map is only looked up, never iterated).

use std::collections::HashMap;

/// Returns the kept vertices and, for each input vertex, the index of the one it became.
/// `tolerance` must be finite and non-negative, and every coordinate's distance from `origin`
/// at most `1e9 * tolerance` (so cell coordinates fit an i64 easily).
pub(crate) fn weld(positions: &[[f64; 3]], origin: [f64; 3], tolerance: f64) -> (Vec<[f64; 3]>, Vec<usize>) {
    let mut kept: Vec<[f64; 3]> = Vec::new();
    let mut map = Vec::with_capacity(positions.len());
    if tolerance == 0.0 {
        // All vertices are one point (a zero bounding box): only exact duplicates exist.
        let mut exact: HashMap<[u64; 3], usize> = HashMap::new();
        for p in positions {
            // +0.0 and -0.0 are one point.
            let key = p.map(|x| (x + 0.0).to_bits());
            map.push(*exact.entry(key).or_insert_with(|| {
                kept.push(*p);
                kept.len() - 1
            }));
        }
        return (kept, map);
    }
    // Cells as wide as the tolerance: a vertex's partners lie in its own or the 26 next cells.
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for p in positions {
        let cell: [i64; 3] = std::array::from_fn(|k| ((p[k] - origin[k]) / tolerance).floor() as i64);
        let mut partner: Option<usize> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let near = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    for &k in cells.get(&near).into_iter().flatten() {
                        if distance(kept[k], *p) <= tolerance && partner.is_none_or(|best| k < best) {
                            partner = Some(k);
                        }
                    }
                }
            }
        }
        let index = partner.unwrap_or_else(|| {
            kept.push(*p);
            cells.entry(cell).or_default().push(kept.len() - 1);
            kept.len() - 1
        });
        map.push(index);
    }
    (kept, map)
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

    #[test]
    fn zero_tolerance_merges_exact_duplicates_only() {
        let positions = [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [0.0, -0.0, 0.0], [0.0, 0.0, 0.0]];
        let (kept, map) = weld(&positions, [0.0; 3], 0.0);
        assert_eq!(kept.len(), 2);
        assert_eq!(map, vec![0, 0, 1, 1]);
    }
}
