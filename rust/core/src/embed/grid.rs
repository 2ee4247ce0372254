//! A regular grid of cubic cells and its tetrahedralization.
//!
//! Each cell is split into 6 Kuhn tets around one main diagonal, reflected in every axis whose
//! cell index is odd. Neighbouring cells are then mirror images across their shared face, so
//! the tets of face-adjacent cells share faces (the mesh is conforming), and the whole
//! triangulation is symmetric under reflection in any grid plane: a mesh symmetric in X gets an
//! embedding symmetric in X.

use crate::geometry::Vec3;

#[derive(Debug, Clone)]
pub struct Grid {
    pub origin: Vec3,
    /// Cell edge length.
    pub h: f64,
    /// Cells along each axis.
    pub dims: [usize; 3],
}

/// Corner offsets of the 6 Kuhn tets of an unreflected cell: each walks from corner (0,0,0) to
/// (1,1,1) one axis at a time, in the order of a permutation of the axes.
const KUHN_ORDERS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];

impl Grid {
    /// A grid over the box [lo, hi] with `resolution` cells along its longest side, plus one
    /// empty cell of padding on every side, centred on the box, with an even number of cells
    /// per axis so the box's centre planes are grid planes.
    pub fn around(lo: Vec3, hi: Vec3, resolution: usize) -> Grid {
        let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let longest = extent.iter().cloned().fold(0.0, f64::max);
        let h = if longest > 0.0 { longest / resolution as f64 } else { 1.0 };
        let dims = extent.map(|e| {
            let inner = ((e / h) - 1e-9).ceil().max(1.0) as usize;
            let n = inner + 2;
            n + n % 2
        });
        let origin = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]) - 0.5 * dims[k] as f64 * h);
        Grid { origin, h, dims }
    }

    pub fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn cell_index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    pub fn cell_coords(&self, index: usize) -> [usize; 3] {
        let x = index % self.dims[0];
        let y = (index / self.dims[0]) % self.dims[1];
        let z = index / (self.dims[0] * self.dims[1]);
        [x, y, z]
    }

    pub fn point_dims(&self) -> [usize; 3] {
        self.dims.map(|d| d + 1)
    }

    pub fn point_index(&self, p: [usize; 3]) -> usize {
        let d = self.point_dims();
        (p[2] * d[1] + p[1]) * d[0] + p[0]
    }

    pub fn point_position(&self, p: [usize; 3]) -> Vec3 {
        std::array::from_fn(|k| self.origin[k] + p[k] as f64 * self.h)
    }

    /// Position in grid units (cell (i,j,k) spans [i, i+1] x [j, j+1] x [k, k+1]).
    pub fn to_grid(&self, x: Vec3) -> Vec3 {
        std::array::from_fn(|k| (x[k] - self.origin[k]) / self.h)
    }

    /// The cell holding x (points on a shared face go to the upper cell), clamped to the grid.
    pub fn cell_of(&self, x: Vec3) -> [usize; 3] {
        let g = self.to_grid(x);
        std::array::from_fn(|k| (g[k].floor().max(0.0) as usize).min(self.dims[k] - 1))
    }

    /// The 8 corner grid points of a cell; corner bit k set = +1 along axis k.
    pub fn cell_corners(&self, c: [usize; 3]) -> [[usize; 3]; 8] {
        std::array::from_fn(|b| [c[0] + (b & 1), c[1] + ((b >> 1) & 1), c[2] + ((b >> 2) & 1)])
    }

    /// The 6 tets of a cell as corner numbers (0..8, bit k = +1 along axis k).
    pub fn cell_tets(c: [usize; 3]) -> [[usize; 4]; 6] {
        let flip = reflection_mask(c);
        KUHN_ORDERS.map(|order| {
            let mut corner = 0usize;
            let mut tet = [0usize; 4];
            tet[0] = corner ^ flip;
            for (s, &axis) in order.iter().enumerate() {
                corner |= 1 << axis;
                tet[s + 1] = corner ^ flip;
            }
            tet
        })
    }

    /// Which tet of its cell holds x, as (cell, corner numbers, barycentric coordinates).
    pub fn locate(&self, x: Vec3) -> ([usize; 3], [usize; 4], [f64; 4]) {
        let c = self.cell_of(x);
        let g = self.to_grid(x);
        let flip = reflection_mask(c);
        // local coordinates in the unreflected cell, clamped for points just outside
        let u: [f64; 3] = std::array::from_fn(|k| {
            let t = (g[k] - c[k] as f64).clamp(0.0, 1.0);
            if flip >> k & 1 == 1 {
                1.0 - t
            } else {
                t
            }
        });
        // the Kuhn tet that holds u walks the axes in decreasing order of u
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| u[b].total_cmp(&u[a]).then(a.cmp(&b)));
        let mut corner = 0usize;
        let mut corners = [0usize; 4];
        corners[0] = flip;
        for (s, &axis) in order.iter().enumerate() {
            corner |= 1 << axis;
            corners[s + 1] = corner ^ flip;
        }
        let (a, b, cc) = (u[order[0]], u[order[1]], u[order[2]]);
        (c, corners, [1.0 - a, a - b, b - cc, cc])
    }
}

fn reflection_mask(c: [usize; 3]) -> usize {
    (c[0] & 1) | ((c[1] & 1) << 1) | ((c[2] & 1) << 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{cross, dot, sub};

    fn corner_position(g: &Grid, c: [usize; 3], corner: usize) -> Vec3 {
        g.point_position(g.cell_corners(c)[corner])
    }

    #[test]
    fn cell_tets_fill_the_cell() {
        let g = Grid { origin: [0.0; 3], h: 1.0, dims: [2, 2, 2] };
        for idx in 0..g.cell_count() {
            let c = g.cell_coords(idx);
            let vol: f64 = Grid::cell_tets(c)
                .iter()
                .map(|t| {
                    let p: Vec<Vec3> = t.iter().map(|&k| corner_position(&g, c, k)).collect();
                    dot(sub(p[1], p[0]), cross(sub(p[2], p[0]), sub(p[3], p[0]))).abs() / 6.0
                })
                .sum();
            assert!((vol - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn located_barycentrics_reproduce_the_point() {
        let g = Grid { origin: [-1.0, -2.0, 0.5], h: 0.25, dims: [8, 8, 8] };
        let pts = [[-0.9, -1.3, 1.1], [-0.5, -1.5, 0.5], [0.99, -0.01, 2.49], [-0.625, -1.8, 1.0]];
        for x in pts {
            let (c, corners, l) = g.locate(x);
            assert!(l.iter().all(|&w| w >= -1e-15) && (l.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let mut y = [0.0; 3];
            for (k, &corner) in corners.iter().enumerate() {
                let p = corner_position(&g, c, corner);
                for d in 0..3 {
                    y[d] += l[k] * p[d];
                }
            }
            for d in 0..3 {
                assert!((y[d] - x[d]).abs() < 1e-14, "{x:?} -> {y:?}");
            }
            // the located corners are one of the cell's tets
            let mut sorted = corners;
            sorted.sort();
            assert!(Grid::cell_tets(c).iter().any(|t| {
                let mut s = *t;
                s.sort();
                s == sorted
            }));
        }
    }

    #[test]
    fn neighbouring_cells_share_face_triangles() {
        // every boundary triangle of a cell's tets on the face x = 1 must appear in the next cell
        let g = Grid { origin: [0.0; 3], h: 1.0, dims: [2, 2, 2] };
        let faces_on_plane = |c: [usize; 3]| {
            let mut out = Vec::new();
            for t in Grid::cell_tets(c) {
                let pts: Vec<[usize; 3]> = t.iter().map(|&k| g.cell_corners(c)[k]).collect();
                for skip in 0..4 {
                    let mut f: Vec<[usize; 3]> = (0..4).filter(|&i| i != skip).map(|i| pts[i]).collect();
                    if f.iter().all(|p| p[0] == 1) {
                        f.sort();
                        out.push(f);
                    }
                }
            }
            out.sort();
            out
        };
        assert_eq!(faces_on_plane([0, 1, 0]), faces_on_plane([1, 1, 0]));
        assert_eq!(faces_on_plane([0, 0, 1]).len(), 2);
    }
}
