//! What every mesh goes through before geometry is computed on it: checks, welding,
//! triangulation, dropping degenerate triangles, normalization into the unit sphere. Loose
//! vertices stay, and a mesh left with no faces is not an error here (a point cloud is
//! readable): callers that need faces check.

use super::normalize::{diagonal, length};
use super::triangulate::Triangulator;
use super::{read, weld::weld, Mesh, Normalization, RawMesh};
use crate::geometry::bounding_box;
use crate::geometry::cross;
use crate::{Error, Result};
use rayon::prelude::*;
use std::path::Path;

/// Welding tolerance, relative to the bounding-box diagonal.
const WELD: f64 = 1e-9;
/// Triangles of at most this area, relative to the squared diagonal, are dropped.
const DEGENERATE_AREA: f64 = 1e-14;

#[derive(Debug, Clone, PartialEq)]
pub struct PreparedMesh {
    /// Welded, triangulated, normalized into the unit sphere.
    pub mesh: Mesh,
    /// Maps file coordinates to `mesh`'s: `mesh.vertices[vertex_map[i]] == normalization.apply(file vertex i)`
    /// for the first file vertex of each welded group.
    pub normalization: Normalization,
    /// File vertex i (in file order) -> mesh vertex.
    pub vertex_map: Vec<usize>,
    pub report: PrepareReport,
}

/// What preparation did, for logs and for users puzzled by a result (serialized field by field
/// for Python's dict).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct PrepareReport {
    pub file_vertices: usize,
    /// File vertices merged into an earlier coincident one.
    pub welded: usize,
    pub polygons: usize,
    /// Triangles in the prepared mesh.
    pub triangles: usize,
    /// Triangles dropped for a repeated vertex or no area; a polygon that collapses to fewer
    /// than 3 distinct vertices counts as one.
    pub degenerate_dropped: usize,
    /// Triangles dropped as a repeat of an earlier one (the same corners in the same turning
    /// order, once welded): a copy adds nothing but cost.
    pub duplicates_dropped: usize,
    /// Mesh vertices that no face uses (kept).
    pub loose_vertices: usize,
}

/// `read` then `prepare`.
pub fn load(path: &Path) -> Result<PreparedMesh> {
    prepare(&read(path)?).map_err(|e| match e {
        Error::InvalidMesh(message) => Error::InvalidMesh(format!("{}: {message}", path.display())),
        other => other,
    })
}

pub fn prepare(raw: &RawMesh) -> Result<PreparedMesh> {
    prepare_polygons(&raw.positions, &raw.polygons)
}

/// `prepare` for triangles given as index triples (what Blender hands over), without building a
/// polygon list first.
pub fn prepare_triangles(positions: &[[f64; 3]], triangles: &[[usize; 3]]) -> Result<PreparedMesh> {
    prepare_polygons(positions, triangles)
}

/// Polygons per parallel task: fixed, so the work is split the same way for any thread count.
const POLYGONS_PER_TASK: usize = 1 << 14;

fn prepare_polygons<P: AsRef<[usize]> + Sync>(positions: &[[f64; 3]], polygons: &[P]) -> Result<PreparedMesh> {
    check(positions, polygons)?;
    let box_ =
        bounding_box(positions).ok_or_else(|| Error::InvalidMesh("the mesh is empty (it has no vertices)".into()))?;
    let diag = diagonal(box_);
    if !diag.is_finite() {
        return Err(Error::InvalidMesh(
            "the mesh is too large to process (its bounding box overflows double precision): scale it down".into(),
        ));
    }
    let (welded, vertex_map) = weld(positions, box_.0, WELD * diag);
    let normalization = Normalization::unit_sphere(&welded);
    let vertices: Vec<[f64; 3]> = welded.par_iter().map(|&p| normalization.apply(p)).collect();
    let min_area = DEGENERATE_AREA * bounding_box(&vertices).map_or(0.0, diagonal).powi(2);

    let mut report = PrepareReport {
        file_vertices: positions.len(),
        welded: positions.len() - vertices.len(),
        polygons: polygons.len(),
        ..PrepareReport::default()
    };
    let blocks: Vec<(Vec<[usize; 3]>, usize)> = polygons
        .par_chunks(POLYGONS_PER_TASK)
        .map_init(Triangulator::new, |triangulator, block| {
            triangles_of(block, &vertex_map, &vertices, min_area, triangulator)
        })
        .collect();
    let mut faces = Vec::with_capacity(blocks.iter().map(|b| b.0.len()).sum());
    for (block, dropped) in blocks {
        faces.extend_from_slice(&block);
        report.degenerate_dropped += dropped;
    }
    report.duplicates_dropped = drop_repeated(&mut faces);
    let mut used = vec![false; vertices.len()];
    for &i in faces.iter().flatten() {
        if let Some(u) = used.get_mut(i) {
            *u = true;
        }
    }
    report.loose_vertices = used.iter().filter(|&&u| !u).count();
    report.triangles = faces.len();
    Ok(PreparedMesh { mesh: Mesh { vertices, faces }, normalization, vertex_map, report })
}

/// The triangles of `polygons` (file indices) on the welded `vertices`, in order, and how many
/// were dropped as degenerate.
fn triangles_of<P: AsRef<[usize]>>(
    polygons: &[P],
    vertex_map: &[usize],
    vertices: &[[f64; 3]],
    min_area: f64,
    triangulator: &mut Triangulator,
) -> (Vec<[usize; 3]>, usize) {
    let mut faces = Vec::with_capacity(polygons.len());
    let mut dropped = 0;
    let mut polygon = Vec::new();
    let mut triangles = Vec::new();
    for raw_polygon in polygons {
        polygon.clear();
        polygon.extend(raw_polygon.as_ref().iter().filter_map(|&i| vertex_map.get(i).copied()));
        // Welding can make neighbours one vertex: drop the repeats (the polygon is a cycle).
        polygon.dedup();
        while polygon.len() > 1 && polygon.first() == polygon.last() {
            polygon.pop();
        }
        if polygon.len() < 3 {
            dropped += 1;
            continue;
        }
        triangles.clear();
        triangulator.triangulate(&polygon, vertices, &mut triangles);
        for &t in &triangles {
            if area(vertices, t) > min_area && t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                faces.push(t);
            } else {
                dropped += 1;
            }
        }
    }
    (faces, dropped)
}

/// Removes the triangles that repeat an earlier one up to rotation (a reversed copy, the other
/// side of a two-sided face, stays), keeping the order; returns how many went.
fn drop_repeated(faces: &mut Vec<[usize; 3]>) -> usize {
    let rotated = |t: [usize; 3]| {
        let first = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
        [t[first], t[(first + 1) % 3], t[(first + 2) % 3]]
    };
    let mut keyed: Vec<([usize; 3], usize)> = faces.par_iter().enumerate().map(|(i, &t)| (rotated(t), i)).collect();
    keyed.par_sort_unstable();
    let mut repeat = vec![false; faces.len()];
    for group in keyed.chunk_by(|a, b| a.0 == b.0) {
        for &(_, i) in &group[1..] {
            repeat[i] = true;
        }
    }
    let before = faces.len();
    let mut index = 0;
    faces.retain(|_| {
        index += 1;
        !repeat[index - 1]
    });
    before - faces.len()
}

/// Finite coordinates and polygon indices in range (readers check indices; a `RawMesh` built
/// by hand may not be).
fn check<P: AsRef<[usize]>>(positions: &[[f64; 3]], polygons: &[P]) -> Result<()> {
    if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| p.iter().any(|x| !x.is_finite())) {
        return Err(Error::InvalidMesh(format!(
            "vertex {} (counting from 1, in file order) has a non-finite coordinate ({}, {}, {})",
            i + 1,
            p[0],
            p[1],
            p[2]
        )));
    }
    let n = positions.len();
    for (j, polygon) in polygons.iter().enumerate() {
        if let Some(&bad) = polygon.as_ref().iter().find(|&&i| i >= n) {
            return Err(Error::InvalidMesh(format!("polygon {j} refers to vertex {bad}, but there are {n} vertices")));
        }
    }
    Ok(())
}

fn area(vertices: &[[f64; 3]], t: [usize; 3]) -> f64 {
    let [a, b, c] = t.map(|i| vertices.get(i).copied().unwrap_or_default());
    length(cross(std::array::from_fn(|k| b[k] - a[k]), std::array::from_fn(|k| c[k] - a[k]))) / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(positions: &[[f64; 3]], polygons: &[&[usize]]) -> RawMesh {
        RawMesh { positions: positions.to_vec(), polygons: polygons.iter().map(|p| p.to_vec()).collect() }
    }

    fn invalid(raw: &RawMesh) -> String {
        match prepare(raw) {
            Err(Error::InvalidMesh(message)) => message,
            other => panic!("expected InvalidMesh, got {other:?}"),
        }
    }

    #[test]
    fn welds_shared_corners_in_order_of_first_appearance() {
        // Two triangles of a square abcd given STL-style, each corner repeated, then a copy of
        // b off by far less than the tolerance.
        let [a, b, c, d] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let input = raw(&[a, b, c, a, c, d, [1.0 + 1e-12, 0.0, 0.0]], &[&[0, 1, 2], &[3, 4, 5]]);
        let prepared = prepare(&input).unwrap();
        assert_eq!(prepared.vertex_map, vec![0, 1, 2, 0, 2, 3, 1]);
        assert_eq!(prepared.mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
        // A welded vertex keeps the position of its first file vertex.
        let n = prepared.normalization;
        assert_eq!(prepared.mesh.vertices[1], n.apply([1.0, 0.0, 0.0]));
        assert_eq!(
            prepared.report,
            PrepareReport {
                file_vertices: 7,
                welded: 3,
                polygons: 2,
                triangles: 2,
                degenerate_dropped: 0,
                duplicates_dropped: 0,
                loose_vertices: 0
            }
        );
        for (i, &p) in input.positions.iter().enumerate() {
            let q = n.invert(prepared.mesh.vertices[prepared.vertex_map[i]]);
            assert!(length(std::array::from_fn(|k| p[k] - q[k])) < 1e-9 * 2f64.sqrt());
        }
    }

    #[test]
    fn keeps_vertices_apart_beyond_the_tolerance() {
        let input = raw(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1e-6, 0.0, 0.0]], &[&[0, 1, 2]]);
        let prepared = prepare(&input).unwrap();
        assert_eq!(prepared.mesh.vertices.len(), 4);
        assert_eq!(prepared.report.loose_vertices, 1);
    }

    #[test]
    fn triangulates_and_cleans_polygons() {
        let square = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut positions = square.to_vec();
        positions.push([1.0, 1.0, 0.0]); // a duplicate of vertex 2
                                         // A pentagon that is a quad once welded (2 and 4 are one vertex, consecutive), and a
                                         // quad whose first and last corners weld (a triangle, facing the other way: the
                                         // same way round it would repeat one of the quad's and be dropped).
        let prepared = prepare(&raw(&positions, &[&[0, 1, 2, 4, 3], &[2, 1, 0, 4]])).unwrap();
        assert_eq!(prepared.mesh.faces.len(), 3);
        assert_eq!(prepared.report.degenerate_dropped, 0);
        assert_eq!(prepared.mesh.faces[2], [2, 1, 0]);
    }

    #[test]
    fn drops_degenerate_triangles_and_collapsed_polygons() {
        // Vertices 4 and 5 lie 3e-9 from vertex 0 and each other: apart beyond the weld
        // tolerance (1e-9 x diagonal 2.24), but their triangle's area 4.5e-18 is below
        // 1e-14 x diagonal^2.
        let positions =
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [3e-9, 0.0, 0.0], [1.5e-9, 3e-9, 0.0]];
        let prepared = prepare(&raw(
            &positions,
            &[
                &[0, 1, 3],    // fine
                &[0, 1, 2],    // collinear: no area
                &[0, 4, 5],    // too small
                &[0, 0, 3],    // collapses to 2 vertices
                &[0, 1, 0, 3], // two spikes, no area: both fan triangles are dropped
            ],
        ))
        .unwrap();
        assert_eq!(prepared.mesh.vertices.len(), 6);
        assert_eq!(prepared.mesh.faces, vec![[0, 1, 3]]);
        assert_eq!(prepared.report.degenerate_dropped, 5);
        assert_eq!(prepared.report.loose_vertices, 3);
    }

    #[test]
    fn drops_repeated_triangles_but_not_the_other_side() {
        // A tetrahedron's faces 1000 times over (each copy rotated), and one face reversed.
        let positions = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let faces: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        let mut polygons: Vec<Vec<usize>> = Vec::new();
        for copy in 0..1000 {
            for f in faces {
                polygons.push((0..3).map(|k| f[(k + copy) % 3]).collect());
            }
        }
        polygons.push(vec![0, 1, 2]);
        let prepared = prepare(&RawMesh { positions: positions.to_vec(), polygons }).unwrap();
        assert_eq!(prepared.mesh.faces, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2], [0, 1, 2]]);
        assert_eq!(prepared.report.duplicates_dropped, 3996);
        assert_eq!(prepared.report.triangles, 5);
    }

    #[test]
    fn normalizes_into_the_unit_sphere() {
        let positions = [[10.0, 20.0, 30.0], [14.0, 20.0, 30.0], [10.0, 26.0, 30.0], [10.0, 20.0, 31.0]];
        let prepared = prepare(&raw(&positions, &[&[0, 1, 2]])).unwrap();
        let (lo, hi) = bounding_box(&prepared.mesh.vertices).unwrap();
        for k in 0..3 {
            assert!((lo[k] + hi[k]).abs() < 1e-15);
        }
        let radius = prepared.mesh.vertices.iter().map(|&p| length(p)).fold(0.0, f64::max);
        assert!((radius - 1.0).abs() < 1e-15);
        assert_eq!(prepared.normalization.center, [12.0, 23.0, 30.5]);
    }

    #[test]
    fn a_single_point_or_coincident_points() {
        let one = prepare(&raw(&[[3.0, 4.0, 5.0]], &[])).unwrap();
        assert_eq!(one.mesh.vertices, vec![[0.0; 3]]);
        assert_eq!(one.normalization, Normalization { center: [3.0, 4.0, 5.0], scale: 1.0 });
        assert_eq!(one.report.loose_vertices, 1);
        let same = prepare(&raw(&[[1.0, 1.0, 1.0]; 3], &[&[0, 1, 2]])).unwrap();
        assert_eq!(same.mesh.vertices.len(), 1);
        assert_eq!(same.vertex_map, vec![0, 0, 0]);
        assert!(same.mesh.faces.is_empty());
        assert_eq!(same.report.degenerate_dropped, 1);
    }

    #[test]
    fn errors() {
        assert_eq!(invalid(&RawMesh::default()), "the mesh is empty (it has no vertices)");
        assert_eq!(
            invalid(&raw(&[[0.0; 3], [0.0, f64::NAN, 1.0]], &[])),
            "vertex 2 (counting from 1, in file order) has a non-finite coordinate (0, NaN, 1)"
        );
        assert_eq!(invalid(&raw(&[[0.0; 3]], &[&[0, 1, 2]])), "polygon 0 refers to vertex 1, but there are 1 vertices");
        assert!(invalid(&raw(&[[-f64::MAX, 0.0, 0.0], [f64::MAX, 0.0, 0.0]], &[])).contains("too large"));
    }

    #[test]
    fn huge_but_finite_coordinates_work() {
        let big = 1e300;
        let prepared = prepare(&raw(&[[0.0, 0.0, 0.0], [big, 0.0, 0.0], [0.0, big, 0.0]], &[&[0, 1, 2]])).unwrap();
        assert_eq!(prepared.mesh.faces.len(), 1);
        assert!(prepared.mesh.vertices.iter().flatten().all(|x| x.is_finite() && x.abs() <= 1.0));
    }
}
