//! Control points by farthest point sampling over graph distances on the mesh's edges, as the
//! authors do (sample_key_points.cpp), spread over every part of the shape.
//!
//! Each next point is the vertex farthest (shortest path over edges of Euclidean length) from
//! the points chosen so far, first index on ties. A part of the mesh that no chosen point can
//! reach counts as infinitely far, so every part gets a point before any part gets a second;
//! we take parts largest first (by area), which the authors leave to vertex order. Vertices no
//! face uses are never chosen: they are not part of the surface.

use crate::geometry::{cross, distance, norm, sub, Vec3};
use crate::mesh::components::edge_components;
use crate::{Error, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

pub fn farthest_point_sampling(vertices: &[Vec3], faces: &[[usize; 3]], count: usize) -> Result<Vec<usize>> {
    let graph = surface_graph(vertices, faces, count)?;
    let parts = Parts::new(vertices, faces);
    let mut dist = vec![f64::INFINITY; vertices.len()];
    let mut reached_part = vec![false; parts.count];
    let mut chosen = Vec::with_capacity(count);
    while chosen.len() < count {
        let next = match parts.largest_unreached(&reached_part) {
            Some(p) => parts.first_vertex[p],
            None => farthest(&dist, &graph),
        };
        reached_part[parts.of_vertex[next]] = true;
        graph.relax_from(next, &mut dist);
        chosen.push(next);
    }
    Ok(chosen)
}

/// The mesh's edge graph, once it is known to have `count` surface vertices to choose from.
fn surface_graph(vertices: &[Vec3], faces: &[[usize; 3]], count: usize) -> Result<EdgeGraph> {
    let graph = EdgeGraph::new(vertices, faces);
    let candidates = graph.surface_vertex_count();
    if count > candidates {
        return Err(Error::InvalidArgument(format!(
            "{count} control points requested but the surface has only {candidates} vertices"
        )));
    }
    Ok(graph)
}

/// Farthest point sampling in mirror pairs about the plane X = 0, for models whose handles are
/// mirror-symmetric: each point chosen brings the vertex nearest its mirror image, so every
/// point off the plane has a partner at (-x, y, z) on a symmetric mesh. A point whose nearest
/// mirror vertex is itself lies on the plane and comes alone; when one place is left, the
/// farthest such point takes it. An asymmetric mesh still gets `count` points (partners are then
/// only near mirror images). `mirror_partners` recovers the pairs from the positions.
pub fn mirror_pair_sampling(vertices: &[Vec3], faces: &[[usize; 3]], count: usize) -> Result<Vec<usize>> {
    let graph = surface_graph(vertices, faces, count)?;
    let surface: Vec<usize> = (0..vertices.len()).filter(|&v| graph.on_surface(v)).collect();
    let points: Vec<Vec3> = surface.iter().map(|&v| vertices[v]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&points)
        .map_err(|e| Error::InvalidArgument(format!("cannot index the surface's vertices: {e}")))?;
    let mirror_of = |v: usize| {
        let p = vertices[v];
        surface[tree.query(&[-p[0], p[1], p[2]]).nearest_one::<SquaredEuclidean<f64>>().execute().item as usize]
    };
    let parts = Parts::new(vertices, faces);
    let mut dist = vec![f64::INFINITY; vertices.len()];
    let mut chosen = Vec::with_capacity(count);
    let mut taken = vec![false; vertices.len()];
    let take = |v: usize, chosen: &mut Vec<usize>, dist: &mut [f64], taken: &mut [bool]| {
        taken[v] = true;
        graph.relax_from(v, dist);
        chosen.push(v);
    };
    while chosen.len() < count {
        let next = match parts.largest_unreached(&reached_of(&chosen, &parts)) {
            Some(p) => parts.first_vertex[p],
            None => farthest(&dist, &graph),
        };
        let partner = mirror_of(next);
        if partner == next || taken[partner] {
            take(next, &mut chosen, &mut dist, &mut taken);
        } else if chosen.len() + 2 <= count {
            take(next, &mut chosen, &mut dist, &mut taken);
            take(partner, &mut chosen, &mut dist, &mut taken);
        } else {
            // one place left: the farthest point on the plane, else the farthest point
            let on_plane = surface.iter().copied().filter(|&v| dist[v] > 0.0 && mirror_of(v) == v).fold(
                None,
                |best: Option<usize>, v| match best {
                    Some(b) if dist[b] >= dist[v] => Some(b),
                    _ => Some(v),
                },
            );
            take(on_plane.unwrap_or(next), &mut chosen, &mut dist, &mut taken);
        }
    }
    Ok(chosen)
}

/// Which parts hold a chosen point.
fn reached_of(chosen: &[usize], parts: &Parts) -> Vec<bool> {
    let mut reached = vec![false; parts.count];
    for &v in chosen {
        reached[parts.of_vertex[v]] = true;
    }
    reached
}

/// The mirror partner of each point about X = 0: j when j is the point nearest k's mirror image
/// and k the point nearest j's, both within `tolerance` (k itself for a point on the plane);
/// None for a point without one. The pairing is an involution.
pub fn mirror_partners(points: &[Vec3], tolerance: f64) -> Vec<Option<usize>> {
    let nearest_to_mirror = |k: usize| {
        let q = [-points[k][0], points[k][1], points[k][2]];
        let mut best = (f64::INFINITY, usize::MAX);
        for (j, p) in points.iter().enumerate() {
            let d = distance(q, *p);
            if d < best.0 {
                best = (d, j);
            }
        }
        best
    };
    let nearest: Vec<(f64, usize)> = (0..points.len()).map(nearest_to_mirror).collect();
    nearest.iter().enumerate().map(|(k, &(d, j))| (d <= tolerance && nearest[j].1 == k).then_some(j)).collect()
}

/// The surface vertex farthest from the points so far, the first one on ties (in parallel: the
/// reduction keeps the larger distance, then the smaller index, whatever the split).
fn farthest(dist: &[f64], graph: &EdgeGraph) -> usize {
    dist.par_iter()
        .enumerate()
        .filter(|&(v, _)| graph.on_surface(v))
        .map(|(v, &d)| (d, v))
        .reduce_with(|a, b| if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) { b } else { a })
        .map_or(usize::MAX, |(_, v)| v)
}

/// Undirected edges of the faces, with Euclidean lengths, as adjacency lists (neighbour and
/// length side by side: Dijkstra reads them together).
struct EdgeGraph {
    ptr: Vec<usize>,
    edge: Vec<(usize, f64)>,
}

impl EdgeGraph {
    /// Each vertex's neighbours in increasing order (what sorting all directed edges gives),
    /// bucketed by vertex rather than sorted as one list: at millions of faces that sort and its
    /// list of pairs were most of the control points' time.
    fn new(vertices: &[Vec3], faces: &[[usize; 3]]) -> Self {
        let n = vertices.len();
        let mut ptr = vec![0usize; n + 1];
        for f in faces {
            for v in f {
                ptr[v + 1] += 2;
            }
        }
        for v in 0..n {
            ptr[v + 1] += ptr[v];
        }
        let mut fill = ptr.clone();
        let mut neighbour = vec![0usize; ptr[n]];
        for f in faces {
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                neighbour[fill[a]] = b;
                fill[a] += 1;
                neighbour[fill[b]] = a;
                fill[b] += 1;
            }
        }
        // Sort and dedup each vertex's bucket, compacting in place (the write position never
        // passes the read position).
        let mut write = 0;
        for v in 0..n {
            let (start, end) = (ptr[v], ptr[v + 1]);
            neighbour[start..end].sort_unstable();
            ptr[v] = write;
            let mut last = usize::MAX;
            for r in start..end {
                let u = neighbour[r];
                if u != last {
                    neighbour[write] = u;
                    write += 1;
                    last = u;
                }
            }
        }
        ptr[n] = write;
        neighbour.truncate(write);
        let edge = (0..n)
            .into_par_iter()
            .flat_map_iter(|a| {
                neighbour[ptr[a]..ptr[a + 1]].iter().map(move |&b| (b, distance(vertices[a], vertices[b])))
            })
            .collect();
        EdgeGraph { ptr, edge }
    }

    fn on_surface(&self, v: usize) -> bool {
        self.ptr[v + 1] > self.ptr[v]
    }

    fn surface_vertex_count(&self) -> usize {
        (0..self.ptr.len() - 1).filter(|&v| self.on_surface(v)).count()
    }

    /// Dijkstra from `source`, lowering `dist` where the new point is closer.
    fn relax_from(&self, source: usize, dist: &mut [f64]) {
        let mut heap = BinaryHeap::new();
        dist[source] = 0.0;
        heap.push(Entry(0.0, source));
        while let Some(Entry(d, v)) = heap.pop() {
            if d > dist[v] {
                continue;
            }
            for &(u, length) in &self.edge[self.ptr[v]..self.ptr[v + 1]] {
                let nd = d + length;
                if nd < dist[u] {
                    dist[u] = nd;
                    heap.push(Entry(nd, u));
                }
            }
        }
    }
}

/// Min-heap entry on distance.
struct Entry(f64, usize);
impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Edge-connected parts of the surface, with their areas.
struct Parts {
    of_vertex: Vec<usize>,
    first_vertex: Vec<usize>,
    area: Vec<f64>,
    count: usize,
}

impl Parts {
    fn new(vertices: &[Vec3], faces: &[[usize; 3]]) -> Self {
        let (of_vertex, count) = edge_components(vertices.len(), faces);
        let mut first_vertex = vec![usize::MAX; count];
        for (v, &part) in of_vertex.iter().enumerate().rev() {
            first_vertex[part] = v;
        }
        let mut area = vec![0.0; count];
        for f in faces {
            let [a, b, c] = f.map(|v| vertices[v]);
            area[of_vertex[f[0]]] += 0.5 * norm(cross(sub(b, a), sub(c, a)));
        }
        Parts { of_vertex, first_vertex, area, count }
    }

    /// The largest part (by area; parts without faces never) no point has reached yet.
    fn largest_unreached(&self, reached: &[bool]) -> Option<usize> {
        (0..self.count).filter(|&p| !reached[p] && self.area[p] > 0.0).fold(None, |best: Option<usize>, p| match best {
            Some(b) if self.area[b] >= self.area[p] => Some(b),
            _ => Some(p),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::grid_faces;

    fn strip(n: usize, offset: f64) -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let mut v = Vec::new();
        let mut f = Vec::new();
        for i in 0..n {
            v.push([i as f64, offset, 0.0]);
            v.push([i as f64, offset + 1.0, 0.0]);
            if i > 0 {
                let b = 2 * i;
                f.push([b - 2, b, b - 1]);
                f.push([b - 1, b, b + 1]);
            }
        }
        (v, f)
    }

    #[test]
    fn edge_graph_is_the_sorted_list_of_directed_edges() {
        // Shared edges, a repeated face, a face with a repeated vertex and a loose vertex.
        let (mut v, mut f) = strip(5, 0.0);
        f.push(f[3]);
        f.push([0, 0, 2]);
        v.push([9.0, 9.0, 9.0]);
        let mut edges: Vec<(usize, usize)> = f
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .flat_map(|(a, b)| [(a, b), (b, a)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let g = EdgeGraph::new(&v, &f);
        let listed: Vec<(usize, usize)> =
            (0..v.len()).flat_map(|a| g.edge[g.ptr[a]..g.ptr[a + 1]].iter().map(move |&(b, _)| (a, b))).collect();
        assert_eq!(listed, edges);
        for (&(a, b), &(_, length)) in edges.iter().zip(&g.edge) {
            assert_eq!(length, distance(v[a], v[b]));
        }
        assert!(!g.on_surface(v.len() - 1));
    }

    #[test]
    fn farthest_points_on_a_strip() {
        let (v, f) = strip(11, 0.0);
        let c = farthest_point_sampling(&v, &f, 3).unwrap();
        assert_eq!(c[0], 0);
        // the far end of the strip, then the middle
        assert!(v[c[1]][0] == 10.0);
        assert!((v[c[2]][0] - 5.0).abs() <= 1.0);
    }

    #[test]
    fn every_part_gets_a_point_largest_first() {
        let (mut v, mut f) = strip(3, 0.0);
        let (v2, f2) = strip(6, 10.0);
        let off = v.len();
        v.extend(v2);
        f.extend(f2.iter().map(|t| t.map(|i| i + off)));
        v.push([100.0, 100.0, 100.0]); // loose: never chosen
        let c = farthest_point_sampling(&v, &f, 2).unwrap();
        assert_eq!(c[0], off); // the larger strip first
        assert!(c[1] < off);
        let all = farthest_point_sampling(&v, &f, v.len() - 1).unwrap();
        assert!(!all.contains(&(v.len() - 1)));
        assert!(farthest_point_sampling(&v, &f, v.len()).is_err());
    }

    /// A bumpy grid spanning x in [-1, 1], mirror-symmetric about x = 0, not triangulated
    /// symmetrically (every cell cut along the same diagonal).
    fn symmetric_grid(n: usize) -> (Vec<Vec3>, Vec<[usize; 3]>) {
        let mut v = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let x = -1.0 + 2.0 * i as f64 / (n - 1) as f64;
                let y = j as f64 / (n - 1) as f64;
                v.push([x, y, 0.2 * (3.0 * y).sin() * x * x]);
            }
        }
        (v, grid_faces(n, n))
    }

    #[test]
    fn mirror_pairs_on_a_symmetric_mesh_are_exact() {
        let (v, f) = symmetric_grid(9);
        for count in [8, 9, 20] {
            let c = mirror_pair_sampling(&v, &f, count).unwrap();
            assert_eq!(c.len(), count);
            let unique: std::collections::HashSet<_> = c.iter().collect();
            assert_eq!(unique.len(), count);
            let positions: Vec<Vec3> = c.iter().map(|&i| v[i]).collect();
            let partners = mirror_partners(&positions, 1e-9);
            for (k, p) in partners.iter().enumerate() {
                let j = p.unwrap_or_else(|| panic!("{count} points: point {k} at {:?} has no partner", positions[k]));
                assert_eq!(partners[j], Some(k));
                assert_eq!(positions[j], [-positions[k][0], positions[k][1], positions[k][2]]);
            }
        }
        // plain farthest point sampling leaves points without a mirror image
        let plain: Vec<Vec3> = farthest_point_sampling(&v, &f, 9).unwrap().iter().map(|&i| v[i]).collect();
        assert!(mirror_partners(&plain, 1e-9).iter().any(Option::is_none));
    }

    #[test]
    fn an_asymmetric_mesh_still_gets_its_points() {
        let (mut v, f) = symmetric_grid(7);
        for p in v.iter_mut().filter(|p| p[0] > 0.0) {
            p[2] += 0.3 * p[0];
        }
        let c = mirror_pair_sampling(&v, &f, 11).unwrap();
        assert_eq!(c.iter().collect::<std::collections::HashSet<_>>().len(), 11);
        assert!(mirror_pair_sampling(&v, &f, v.len() + 1).is_err());
    }

    #[test]
    fn partners_are_mutual_nearest_within_the_tolerance() {
        let p = [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [-0.52, 0.0, 0.0], [0.001, 1.0, 0.0], [0.3, 2.0, 0.0]];
        let partners = mirror_partners(&p, 0.05);
        assert_eq!(partners, vec![Some(1), Some(0), None, Some(3), None]);
    }
}
