//! The memory the lattice pipeline will need, estimated from the lattice's node count before
//! the tets, the operator and the system are built, so that a resolution the machine cannot
//! hold is refused with a message instead of aborting the process in the factorization.
//!
//! The estimate is a fit to the peak resident memory of real runs, one process per run:
//! `/usr/bin/time -f %M metahandles bench MESH --resolutions R --subdivisions 0 --repeat 1`, on
//! a 642-vertex icosphere, spot, bunny and truck at resolutions 24, 32, 48 and 64 (2.5k to 156k
//! nodes, 19 MB to 2.3 GB), 50 control points. The sparse Cholesky factor of the biharmonic
//! system dominates; under nested dissection its fill grows as nodes^(4/3). The fit is within
//! 0.83x to 1.1x of the measured peak above 10k nodes (the icosphere at 64: 2.24 GB estimated,
//! 2.32 GB measured) and over-estimates small lattices. Checked beyond the fit: the icosphere at
//! 80 (297k nodes) estimates 5.21 GB and peaked at 5.12 GB. At 128 its 1.2M nodes come to about
//! 32 GB.

use super::grid::Grid;
use super::voxelize;
use crate::geometry::Vec3;
use crate::limits;
use crate::{Error, Result};

/// Bytes per node^(4/3): the factor's fill, with the lattice and the operator, fitted.
const PER_FILL: f64 = 250.0;
/// The process before the lattice (mesh, control points, libraries).
const BASE: f64 = 20e6;

/// Estimated peak bytes of the weights pipeline on a lattice of `nodes` nodes with `controls`
/// control points (each adds two dense f64 columns over the nodes: the right-hand side and W).
pub fn estimate(nodes: usize, controls: usize) -> u64 {
    let n = nodes as f64;
    (BASE + PER_FILL * n.powf(4.0 / 3.0) + 2.0 * 8.0 * n * controls as f64) as u64
}

/// Grid points that a kept cell uses: the lattice's nodes.
pub fn node_count(grid: &Grid, keep: &[bool]) -> usize {
    let mut used = vec![false; grid.point_dims().iter().product()];
    let mut count = 0;
    for idx in (0..keep.len()).filter(|&i| keep[i]) {
        for p in grid.cell_corners(grid.cell_coords(idx)) {
            let slot = &mut used[grid.point_index(p)];
            count += usize::from(!*slot);
            *slot = true;
        }
    }
    count
}

/// The kept cells (band and inside) of the lattice at `resolution`, and its grid.
pub fn cells(lo: Vec3, hi: Vec3, vertices: &[Vec3], faces: &[[usize; 3]], resolution: usize) -> (Grid, Vec<bool>) {
    let grid = Grid::around(lo, hi, resolution);
    let mut keep = voxelize::band(&grid, vertices, faces);
    voxelize::fill_inside(&grid, &mut keep);
    (grid, keep)
}

/// Refuses `resolution` when its estimate exceeds `available` bytes, naming the largest
/// resolution that fits.
pub fn check(needed: u64, resolution: usize, available: Option<u64>, estimate_at: impl Fn(usize) -> u64) -> Result<()> {
    let Some(free) = available.filter(|&free| needed > free) else {
        return Ok(());
    };
    // The estimate grows with the resolution: the largest one that fits, by bisection.
    let (mut fits, mut too_big) = (1, resolution);
    while too_big - fits > 1 {
        let mid = (fits + too_big) / 2;
        if estimate_at(mid) <= free {
            fits = mid;
        } else {
            too_big = mid;
        }
    }
    let advice =
        if fits >= 2 { format!("use {fits} or less") } else { "use fewer control points, or free memory".to_string() };
    Err(Error::OutOfMemory(format!(
        "lattice resolution {resolution} needs about {}; {}; {advice}",
        limits::human(needed),
        limits::free_phrase(free)
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh;

    fn spot() -> crate::mesh::Mesh {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/meshes/clean/spot.obj");
        mesh::load(&path).unwrap().mesh
    }

    fn estimate_at(m: &crate::mesh::Mesh, r: usize) -> u64 {
        let lo = std::array::from_fn(|k| m.vertices.iter().map(|v| v[k]).fold(f64::INFINITY, f64::min));
        let hi = std::array::from_fn(|k| m.vertices.iter().map(|v| v[k]).fold(f64::NEG_INFINITY, f64::max));
        let (grid, keep) = cells(lo, hi, &m.vertices, &m.faces, r);
        estimate(node_count(&grid, &keep), 50)
    }

    #[test]
    fn estimates_follow_measured_runs() {
        let m = spot();
        // Measured peaks (see the module docs): 55 MB at 32, 453 MB at 64 (7861 and 49353 nodes).
        let (at32, at64) = (estimate_at(&m, 32), estimate_at(&m, 64));
        assert!((45e6..70e6).contains(&(at32 as f64)), "{at32}");
        assert!((380e6..560e6).contains(&(at64 as f64)), "{at64}");
        assert!(estimate_at(&m, 128) > 4 * at64);
    }

    #[test]
    fn a_resolution_that_does_not_fit_is_refused_with_the_largest_that_does() {
        let m = spot();
        let free = estimate_at(&m, 40);
        let at = |r: usize| estimate_at(&m, r.max(2));
        let e = check(at(64), 64, Some(free), at).unwrap_err();
        assert!(matches!(e, Error::OutOfMemory(_)));
        let text = e.to_string();
        let suggested: usize = text.split("use ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        assert!(at(suggested) <= free && at(suggested + 1) > free && (40..64).contains(&suggested), "{text}");
        assert!(text.starts_with("lattice resolution 64 needs about "), "{text}");
        assert!(check(at(32), 32, Some(free), at).is_ok());
        assert!(check(at(64), 64, None, at).is_ok());
        // Not even the coarsest lattice fits.
        assert!(check(at(8), 8, Some(1), at)
            .unwrap_err()
            .to_string()
            .ends_with("use fewer control points, or free memory"));
    }
}
