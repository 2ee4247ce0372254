//! Control points by farthest point sampling over graph distances on the mesh's edges, as the
//! authors do (sample_key_points.cpp), spread over every part of the shape.
//!
//! Each next point is the vertex farthest (shortest path over edges of Euclidean length) from
//! the points chosen so far, first index on ties. A part of the mesh that no chosen point can
//! reach counts as infinitely far, so every part gets a point before any part gets a second;
//! we take parts largest first (by area), which the authors leave to vertex order. Vertices no
//! face uses are never chosen: they are not part of the surface.

use crate::geometry::{cross, distance, norm, sub, Vec3};
use crate::{Error, Result};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

pub fn farthest_point_sampling(vertices: &[Vec3], faces: &[[usize; 3]], count: usize) -> Result<Vec<usize>> {
    let graph = EdgeGraph::new(vertices, faces);
    let candidates = graph.surface_vertex_count();
    if count > candidates {
        return Err(Error::InvalidArgument(format!(
            "{count} control points requested but the surface has only {candidates} vertices"
        )));
    }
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

fn farthest(dist: &[f64], graph: &EdgeGraph) -> usize {
    let mut best = usize::MAX;
    for (v, &d) in dist.iter().enumerate() {
        if graph.on_surface(v) && (best == usize::MAX || d > dist[best]) {
            best = v;
        }
    }
    best
}

/// Undirected edges of the faces, with Euclidean lengths, as adjacency lists.
struct EdgeGraph {
    ptr: Vec<usize>,
    neighbour: Vec<usize>,
    length: Vec<f64>,
}

impl EdgeGraph {
    fn new(vertices: &[Vec3], faces: &[[usize; 3]]) -> Self {
        let mut edges: Vec<(usize, usize)> = faces
            .iter()
            .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
            .flat_map(|(a, b)| [(a, b), (b, a)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let mut ptr = vec![0usize; vertices.len() + 1];
        for &(a, _) in &edges {
            ptr[a + 1] += 1;
        }
        for v in 0..vertices.len() {
            ptr[v + 1] += ptr[v];
        }
        let length = edges.iter().map(|&(a, b)| distance(vertices[a], vertices[b])).collect();
        EdgeGraph { ptr, neighbour: edges.into_iter().map(|e| e.1).collect(), length }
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
            for r in self.ptr[v]..self.ptr[v + 1] {
                let (u, nd) = (self.neighbour[r], d + self.length[r]);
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
        let mut parent: Vec<usize> = (0..vertices.len()).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for f in faces {
            for k in 1..3 {
                let (a, b) = (find(&mut parent, f[0]), find(&mut parent, f[k]));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let mut label = vec![usize::MAX; vertices.len()];
        let mut of_vertex = vec![usize::MAX; vertices.len()];
        let mut first_vertex = Vec::new();
        for v in 0..vertices.len() {
            let r = find(&mut parent, v);
            if label[r] == usize::MAX {
                label[r] = first_vertex.len();
                first_vertex.push(v);
            }
            of_vertex[v] = label[r];
        }
        let count = first_vertex.len();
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
}
