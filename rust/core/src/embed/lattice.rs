//! The default embedding: a lattice of Kuhn tets over the cells that touch the surface or lie
//! inside it, biharmonic coordinates on it, interpolated to every vertex of the mesh.
//!
//! Control points sit on lattice nodes (a corner of the vertex's cell, the nearest one unless it
//! is taken or the piece is flat), so the
//! interpolated weights keep partition of unity and linear precision exactly: W C0 = V.

use super::grid::Grid;
use super::memory;
use super::tet::orient_positive;
use super::voxelize;
use crate::geometry::{affine_rank, bounding_box, distance, Vec3};
use crate::{Error, Result};
use ndarray::Array2;
use rayon::prelude::*;

pub const DEFAULT_RESOLUTION: usize = 32;
pub const MAX_RESOLUTION: usize = 256;

/// What the lattice looked like, for reports and benchmarks (serialized field by field for
/// Python's dict).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LatticeReport {
    pub resolution: usize,
    pub grid_cells: usize,
    pub cells: usize,
    pub nodes: usize,
    pub tets: usize,
    /// Pieces that had too few control points and were joined to a neighbour.
    pub bridges: usize,
}

/// The lattice as a tet mesh, with what is needed to interpolate from it.
pub struct Lattice {
    pub grid: Grid,
    pub nodes: Vec<Vec3>,
    pub tets: Vec<[usize; 4]>,
    /// Node index of each grid point (usize::MAX where no kept cell uses it).
    node_of_point: Vec<usize>,
    /// The node each control point sits on.
    pub handles: Vec<usize>,
    pub report: LatticeReport,
}

impl Lattice {
    pub fn build(
        vertices: &[Vec3],
        faces: &[[usize; 3]],
        control_vertices: &[usize],
        resolution: usize,
    ) -> Result<Lattice> {
        if !(2..=MAX_RESOLUTION).contains(&resolution) {
            return Err(Error::InvalidArgument(format!(
                "lattice resolution {resolution} is out of range: use 2 to {MAX_RESOLUTION} (default {DEFAULT_RESOLUTION})"
            )));
        }
        if vertices.is_empty() {
            return Err(Error::InvalidMesh("the mesh has no vertices".into()));
        }
        if control_vertices.len() < 4 {
            return Err(Error::InvalidArgument(format!(
                "{} control point(s) given: the lattice needs at least 4 (not on one plane)",
                control_vertices.len()
            )));
        }
        let (lo, hi) = bounding_box(vertices).ok_or_else(|| Error::InvalidMesh("the mesh has no vertices".into()))?;
        let (grid, mut keep) = memory::cells(lo, hi, vertices, faces, resolution);
        let controls = control_vertices.len();
        let needed = memory::estimate(memory::node_count(&grid, &keep), controls);
        memory::check(needed, resolution, crate::limits::available_memory(), |r| {
            let (grid, keep) = memory::cells(lo, hi, vertices, faces, r.max(2));
            memory::estimate(memory::node_count(&grid, &keep), controls)
        })?;
        let mut snapping = Snapping::new(&grid, vertices, control_vertices)?;
        let bridges = join_underdetermined_pieces(&grid, &mut keep, &mut snapping)?;

        let mut node_of_point = vec![usize::MAX; grid.point_dims().iter().product()];
        let mut nodes = Vec::new();
        let kept: Vec<usize> = (0..keep.len()).filter(|&i| keep[i]).collect();
        for &idx in &kept {
            for p in grid.cell_corners(grid.cell_coords(idx)) {
                node_of_point[grid.point_index(p)] = 0;
            }
        }
        let pd = grid.point_dims();
        for z in 0..pd[2] {
            for y in 0..pd[1] {
                for x in 0..pd[0] {
                    let i = grid.point_index([x, y, z]);
                    if node_of_point[i] == 0 {
                        node_of_point[i] = nodes.len();
                        nodes.push(grid.point_position([x, y, z]));
                    }
                }
            }
        }
        let tets: Vec<[usize; 4]> = kept
            .par_iter()
            .flat_map_iter(|&idx| {
                let c = grid.cell_coords(idx);
                let corners = grid.cell_corners(c).map(|p| node_of_point[grid.point_index(p)]);
                Grid::cell_tets(c).into_iter().map(move |t| t.map(|k| corners[k]))
            })
            .map(|t| orient_positive(&nodes, t))
            .collect();
        let handles = snapping.choice.iter().map(|&p| node_of_point[grid.point_index(p)]).collect();
        let report = LatticeReport {
            resolution,
            grid_cells: grid.cell_count(),
            cells: kept.len(),
            nodes: nodes.len(),
            tets: tets.len(),
            bridges,
        };
        Ok(Lattice { grid, nodes, tets, node_of_point, handles, report })
    }

    /// Rows of W for arbitrary points of the kept cells, by barycentric interpolation in the tet
    /// that holds each point.
    pub fn interpolate(&self, w_nodes: &Array2<f64>, points: &[Vec3]) -> Array2<f64> {
        let c = w_nodes.ncols();
        let mut out = Array2::<f64>::zeros((points.len(), c));
        let flat = out.as_slice_mut().expect("a new array is contiguous");
        flat.par_chunks_mut(c.max(1)).zip(points.par_iter()).for_each(|(row, &x)| {
            let (cell, corners, lambda) = self.grid.locate(x);
            let pts = self.grid.cell_corners(cell);
            for (k, &corner) in corners.iter().enumerate() {
                let node = self.node_of_point[self.grid.point_index(pts[corner])];
                for (r, &w) in row.iter_mut().zip(w_nodes.row(node)) {
                    *r += lambda[k] * w;
                }
            }
        });
        out
    }
}

/// Where each control point can sit: the corners of its vertex's cell, nearest first, and the
/// one it sits on. Control points start on their nearest corner not taken by an earlier one.
struct Snapping {
    candidates: Vec<[[usize; 3]; 8]>,
    choice: Vec<[usize; 3]>,
}

impl Snapping {
    fn new(grid: &Grid, vertices: &[Vec3], control_vertices: &[usize]) -> Result<Snapping> {
        let mut taken = std::collections::HashSet::new();
        let mut candidates = Vec::with_capacity(control_vertices.len());
        let mut choice = Vec::with_capacity(control_vertices.len());
        for (j, &v) in control_vertices.iter().enumerate() {
            let x = *vertices.get(v).ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "control point {j} is vertex {v}, out of range ({} vertices)",
                    vertices.len()
                ))
            })?;
            let mut corners = grid.cell_corners(grid.cell_of(x));
            corners
                .sort_by(|a, b| distance(grid.point_position(*a), x).total_cmp(&distance(grid.point_position(*b), x)));
            let free = corners.into_iter().find(|p| !taken.contains(p)).ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "control point {j} (vertex {v}) is too close to other control points for lattice \
                     resolution {}: raise the resolution or use fewer control points",
                    grid.dims.iter().max().copied().unwrap_or(0)
                ))
            })?;
            taken.insert(free);
            candidates.push(corners);
            choice.push(free);
        }
        Ok(Snapping { candidates, choice })
    }

    /// Moves control points of `members` to other corners of their cells until their positions
    /// span 3-D (a flat piece, such as a single plane, puts every nearest corner on one grid
    /// plane). Returns whether they do.
    fn lift(&mut self, grid: &Grid, members: &[usize]) -> bool {
        let positions =
            |s: &Snapping| -> Vec<Vec3> { members.iter().map(|&j| grid.point_position(s.choice[j])).collect() };
        let mut rank = affine_rank(&positions(self));
        for &j in members {
            for k in 0..8 {
                if rank == 3 {
                    return true;
                }
                let p = self.candidates[j][k];
                if self.choice.contains(&p) {
                    continue;
                }
                let old = std::mem::replace(&mut self.choice[j], p);
                let r = affine_rank(&positions(self));
                if r > rank {
                    rank = r;
                } else {
                    self.choice[j] = old;
                }
            }
        }
        rank == 3
    }
}

/// Each face-connected piece of the lattice needs 4 control points not on one plane, or its
/// weights are undetermined. A flat piece with enough control points gets some of them moved
/// off its plane (to another corner of their cell); a piece with too few is joined to its
/// nearest neighbour by a bridge of cells. Returns the number of bridges.
fn join_underdetermined_pieces(grid: &Grid, keep: &mut [bool], snapping: &mut Snapping) -> Result<usize> {
    let mut bridges = 0;
    loop {
        let (label, count) = voxelize::pieces(grid, keep);
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
        for (j, &p) in snapping.choice.iter().enumerate() {
            let mut pieces_here: Vec<usize> = cells_around(grid, p).filter(|&c| keep[c]).map(|c| label[c]).collect();
            pieces_here.sort_unstable();
            pieces_here.dedup();
            for piece in pieces_here {
                members[piece].push(j);
            }
        }
        let spans = |m: &[usize], s: &Snapping| {
            affine_rank(&m.iter().map(|&j| grid.point_position(s.choice[j])).collect::<Vec<_>>()) == 3
        };
        let Some(piece) = (0..count).find(|&i| !spans(&members[i], snapping)) else {
            return Ok(bridges);
        };
        if members[piece].len() >= 4 && snapping.lift(grid, &members[piece]) {
            continue;
        }
        if voxelize::bridge(grid, keep, &label, piece).is_none() {
            return Err(Error::InvalidArgument(format!(
                "the {} control points lie on one line (or there are fewer than 4), so the lattice \
                 weights are undetermined: use more control points, spread over the shape",
                snapping.choice.len()
            )));
        }
        bridges += 1;
    }
}

/// The (up to 8) cells that have grid point p as a corner.
fn cells_around(grid: &Grid, p: [usize; 3]) -> impl Iterator<Item = usize> + '_ {
    (0..8).filter_map(move |b: usize| {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let down = (b >> k) & 1 == 1;
            if down {
                c[k] = p[k].checked_sub(1)?;
            } else {
                c[k] = p[k];
                if c[k] >= grid.dims[k] {
                    return None;
                }
            }
        }
        Some(grid.cell_index(c))
    })
}
