//! Which cells of the grid the lattice keeps: those that touch the surface (the band), those
//! inside it (not reachable from the grid's border without crossing the band), and the cells of
//! bridges added to join pieces that have too few control points.

use super::grid::Grid;
use crate::geometry::{cross, sub, Vec3};
use rayon::prelude::*;
use std::collections::VecDeque;

/// Every cell a triangle touches (closed cells, with a small margin so that a surface passing
/// exactly through a cell edge marks all the cells around it), and the cell of every vertex.
pub fn band(grid: &Grid, vertices: &[Vec3], faces: &[[usize; 3]]) -> Vec<bool> {
    let mut keep = vec![false; grid.cell_count()];
    let touched: Vec<usize> = faces
        .par_iter()
        .flat_map_iter(|f| {
            let t = f.map(|v| grid.to_grid(vertices[v]));
            cells_touching(grid, t)
        })
        .collect();
    for c in touched {
        keep[c] = true;
    }
    for &v in vertices {
        keep[grid.cell_index(grid.cell_of(v))] = true;
    }
    keep
}

fn cells_touching(grid: &Grid, t: [Vec3; 3]) -> impl Iterator<Item = usize> + '_ {
    const MARGIN: f64 = 1e-7;
    let lo: [usize; 3] = std::array::from_fn(|k| {
        let m = t.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min) - MARGIN;
        (m.floor().max(0.0) as usize).min(grid.dims[k] - 1)
    });
    let hi: [usize; 3] = std::array::from_fn(|k| {
        let m = t.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) + MARGIN;
        (m.floor().max(0.0) as usize).min(grid.dims[k] - 1)
    });
    // A triangle that can only touch one cell lies in the cell of its vertices, which `band`
    // keeps anyway: skip its test (most triangles of a fine mesh).
    let single = lo == hi;
    (lo[2]..=hi[2]).filter(move |_| !single).flat_map(move |z| {
        (lo[1]..=hi[1]).flat_map(move |y| {
            (lo[0]..=hi[0]).filter_map(move |x| {
                let centre = [x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5];
                triangle_touches_box(t, centre, 0.5 + MARGIN).then(|| grid.cell_index([x, y, z]))
            })
        })
    })
}

/// Separating-axis test of a triangle against an axis-aligned cube (Akenine-Möller's 13 axes).
fn triangle_touches_box(t: [Vec3; 3], centre: Vec3, half: f64) -> bool {
    let v = t.map(|p| sub(p, centre));
    let edges = [sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])];
    let separated = |axis: Vec3| {
        let r = half * (axis[0].abs() + axis[1].abs() + axis[2].abs());
        let p = v.map(|q| q[0] * axis[0] + q[1] * axis[1] + q[2] * axis[2]);
        let (mn, mx) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
        mn > r || mx < -r
    };
    for k in 0..3 {
        let mut axis = [0.0; 3];
        axis[k] = 1.0;
        if separated(axis) {
            return false;
        }
        for e in &edges {
            let a = cross(axis, *e);
            if a != [0.0; 3] && separated(a) {
                return false;
            }
        }
    }
    let n = cross(edges[0], edges[1]);
    !(n != [0.0; 3] && separated(n))
}

/// Adds the cells enclosed by the kept ones: whatever the border of the grid cannot reach
/// through cells that are not kept (6-connected) is inside.
pub fn fill_inside(grid: &Grid, keep: &mut [bool]) {
    let mut outside = vec![false; keep.len()];
    let mut queue = VecDeque::new();
    let d = grid.dims;
    for idx in 0..keep.len() {
        let c = grid.cell_coords(idx);
        let border = (0..3).any(|k| c[k] == 0 || c[k] == d[k] - 1);
        if border && !keep[idx] {
            outside[idx] = true;
            queue.push_back(idx);
        }
    }
    while let Some(idx) = queue.pop_front() {
        for n in neighbours(grid, idx) {
            if !keep[n] && !outside[n] {
                outside[n] = true;
                queue.push_back(n);
            }
        }
    }
    for (k, o) in keep.iter_mut().zip(&outside) {
        *k = *k || !o;
    }
}

/// The 6 face neighbours of a cell inside the grid.
pub fn neighbours(grid: &Grid, idx: usize) -> impl Iterator<Item = usize> + '_ {
    let c = grid.cell_coords(idx);
    (0..6).filter_map(move |s| {
        let (k, up) = (s / 2, s % 2 == 1);
        let mut n = c;
        if up {
            if c[k] + 1 >= grid.dims[k] {
                return None;
            }
            n[k] += 1;
        } else {
            if c[k] == 0 {
                return None;
            }
            n[k] -= 1;
        }
        Some(grid.cell_index(n))
    })
}

/// Face-connected pieces of the kept cells: label per cell (usize::MAX where not kept), count.
pub fn pieces(grid: &Grid, keep: &[bool]) -> (Vec<usize>, usize) {
    let mut label = vec![usize::MAX; keep.len()];
    let mut count = 0;
    let mut queue = VecDeque::new();
    for start in 0..keep.len() {
        if !keep[start] || label[start] != usize::MAX {
            continue;
        }
        label[start] = count;
        queue.push_back(start);
        while let Some(idx) = queue.pop_front() {
            for n in neighbours(grid, idx) {
                if keep[n] && label[n] == usize::MAX {
                    label[n] = count;
                    queue.push_back(n);
                }
            }
        }
        count += 1;
    }
    (label, count)
}

/// Keeps the cells of a shortest 6-connected path from piece `from` to the nearest cell of any
/// other piece, joining the two. Returns how many cells were added (None: no other piece).
pub fn bridge(grid: &Grid, keep: &mut [bool], label: &[usize], from: usize) -> Option<usize> {
    let mut previous = vec![usize::MAX; keep.len()];
    let mut queue = VecDeque::new();
    for (idx, &l) in label.iter().enumerate() {
        if l == from {
            previous[idx] = idx;
            queue.push_back(idx);
        }
    }
    while let Some(idx) = queue.pop_front() {
        for n in neighbours(grid, idx) {
            if previous[n] != usize::MAX {
                continue;
            }
            previous[n] = idx;
            if keep[n] && label[n] != from {
                let mut added = 0;
                let mut cell = idx;
                while label[cell] != from {
                    keep[cell] = true;
                    added += 1;
                    cell = previous[cell];
                }
                return Some(added);
            }
            queue.push_back(n);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_test_agrees_with_obvious_cases() {
        let t = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert!(triangle_touches_box(t, [0.5, 0.5, 0.5], 0.5));
        assert!(triangle_touches_box(t, [0.2, 0.2, 0.0], 0.01));
        assert!(!triangle_touches_box(t, [0.5, 0.5, 2.0], 0.5));
        // near the hypotenuse but outside the triangle
        assert!(!triangle_touches_box(t, [0.8, 0.8, 0.0], 0.1));
        assert!(triangle_touches_box(t, [0.55, 0.55, 0.0], 0.1));
    }

    #[test]
    fn closed_shell_gets_its_inside_filled() {
        // a cube surface of side 2 cells in a 6^3 grid: its 8 enclosed cells are inside
        let grid = Grid { origin: [0.0; 3], h: 1.0, dims: [6, 6, 6] };
        let mut keep = vec![false; grid.cell_count()];
        for idx in 0..keep.len() {
            let c = grid.cell_coords(idx);
            let inside_shell = c.iter().all(|&x| (1..=4).contains(&x));
            let on_shell = inside_shell && c.iter().any(|&x| x == 1 || x == 4);
            keep[idx] = on_shell;
        }
        let before = keep.iter().filter(|&&k| k).count();
        fill_inside(&grid, &mut keep);
        assert_eq!(keep.iter().filter(|&&k| k).count(), before + 8);
        let (_, count) = pieces(&grid, &keep);
        assert_eq!(count, 1);
    }

    #[test]
    fn bridge_joins_two_pieces() {
        let grid = Grid { origin: [0.0; 3], h: 1.0, dims: [8, 3, 3] };
        let mut keep = vec![false; grid.cell_count()];
        keep[grid.cell_index([1, 1, 1])] = true;
        keep[grid.cell_index([6, 1, 1])] = true;
        let (label, count) = pieces(&grid, &keep);
        assert_eq!(count, 2);
        assert_eq!(bridge(&grid, &mut keep, &label, 0), Some(4));
        assert_eq!(pieces(&grid, &keep).1, 1);
    }
}
