//! Polygons to triangles. Triangles stay as they are; larger polygons are ear-clipped (earcut,
//! the mapbox algorithm) after projection onto the plane of their Newell normal, so concave
//! polygons come out right, and each triangle is turned to the polygon's own winding. A
//! polygon earcut cannot cut (one with no area) becomes a fan, whose degenerate triangles the
//! caller drops.

use crate::geometry::{cross, dot};
use earcut::Earcut;

/// earcut addresses its nodes with u32 byte offsets and panics past that (about 10^8 corners);
/// far larger than any real polygon, which gets a fan instead.
const EARCUT_LIMIT: usize = 1 << 24;

pub(crate) struct Triangulator {
    earcut: Earcut<f64>,
    flat: Vec<[f64; 2]>,
    cut: Vec<usize>,
}

impl Triangulator {
    pub(crate) fn new() -> Self {
        Triangulator { earcut: Earcut::new(), flat: Vec::new(), cut: Vec::new() }
    }

    /// Appends the triangles of `polygon`, indices into `vertices`, to `out`.
    pub(crate) fn triangulate(&mut self, polygon: &[usize], vertices: &[[f64; 3]], out: &mut Vec<[usize; 3]>) {
        let point = |i: usize| vertices.get(i).copied().unwrap_or_default();
        match polygon {
            [] | [_] | [_, _] => return,
            &[a, b, c] => return out.push([a, b, c]),
            _ => {}
        }
        let Some((u, v)) = plane(polygon.iter().map(|&i| point(i))).filter(|_| polygon.len() <= EARCUT_LIMIT) else {
            return fan(polygon, out);
        };
        self.flat.clear();
        self.flat.extend(polygon.iter().map(|&i| {
            let p = point(i);
            [dot(p, u), dot(p, v)]
        }));
        self.earcut.earcut(self.flat.iter().copied(), &[] as &[usize], &mut self.cut);
        if self.cut.is_empty() {
            return fan(polygon, out);
        }
        for t in self.cut.chunks_exact(3) {
            let (Some(&a), Some(&b), Some(&c)) = (polygon.get(t[0]), polygon.get(t[1]), polygon.get(t[2])) else {
                continue;
            };
            let [pa, pb, pc] = [t[0], t[1], t[2]].map(|k| self.flat.get(k).copied().unwrap_or_default());
            // In the (u, v) plane the polygon winds counter-clockwise; so must its triangles.
            let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
            out.push(if area < 0.0 { [a, c, b] } else { [a, b, c] });
        }
    }
}

fn fan(polygon: &[usize], out: &mut Vec<[usize; 3]>) {
    if let Some((&hub, rim)) = polygon.split_first() {
        out.extend(rim.windows(2).map(|e| [hub, e[0], e[1]]));
    }
}

/// An orthonormal basis (u, v) of the polygon's plane with u x v along its Newell normal (which
/// points where the polygon winds counter-clockwise), or None for a polygon with no area.
fn plane(points: impl Iterator<Item = [f64; 3]> + Clone) -> Option<([f64; 3], [f64; 3])> {
    let next = points.clone().cycle().skip(1);
    let mut normal = [0.0; 3];
    for (p, q) in points.zip(next) {
        normal[0] += (p[1] - q[1]) * (p[2] + q[2]);
        normal[1] += (p[2] - q[2]) * (p[0] + q[0]);
        normal[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
    let n = normalized(normal)?;
    // Any axis not along the normal gives a first in-plane direction.
    let axis = if n[0].abs() < 0.6 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let u = normalized(cross(axis, n))?;
    Some((u, cross(n, u)))
}

fn normalized(a: [f64; 3]) -> Option<[f64; 3]> {
    let length = dot(a, a).sqrt();
    (length > 0.0 && length.is_finite()).then(|| a.map(|x| x / length))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(vertices: &[[f64; 3]], t: [usize; 3]) -> [f64; 3] {
        let [a, b, c] = t.map(|i| vertices[i]);
        cross(std::array::from_fn(|k| b[k] - a[k]), std::array::from_fn(|k| c[k] - a[k])).map(|x| x / 2.0)
    }

    /// Triangulates and checks: n - 2 triangles, each turned along `normal`, total area `expected`.
    fn check(vertices: &[[f64; 3]], normal: [f64; 3], expected: f64) -> Vec<[usize; 3]> {
        let polygon: Vec<usize> = (0..vertices.len()).collect();
        let mut out = Vec::new();
        Triangulator::new().triangulate(&polygon, vertices, &mut out);
        assert_eq!(out.len(), vertices.len() - 2);
        let mut total = 0.0;
        for &t in &out {
            let along = dot(area(vertices, t), normal);
            assert!(along > 0.0, "triangle {t:?} is turned against the polygon");
            total += along;
        }
        assert!((total - expected).abs() < 1e-12, "area {total}, expected {expected}");
        out
    }

    #[test]
    fn concave_polygon_covers_exactly_its_area() {
        // An L in the xy plane, counter-clockwise seen from +z: area 3. A fan from vertex 0
        // would not do: its triangle (0, 3, 4) lies partly outside.
        let l = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 2.0, 0.0]];
        check(&l, [0.0, 0.0, 1.0], 3.0);
        // The same L wound the other way is turned the other way.
        let reversed: Vec<_> = l.iter().rev().copied().collect();
        check(&reversed, [0.0, 0.0, -1.0], 3.0);
    }

    #[test]
    fn concave_polygon_in_a_tilted_plane() {
        // An arrowhead (concave at vertex 2) rotated into the plane x = y.
        let flat = [[0.0, 0.0], [4.0, 0.0], [2.0, 1.0], [2.0, 4.0]];
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let tilted: Vec<[f64; 3]> = flat.iter().map(|&[a, b]| [a * s, a * s, b]).collect();
        // Shoelace area of the arrowhead: 5.
        check(&tilted, [s, -s, 0.0], 5.0);
    }

    #[test]
    fn quad_and_triangle() {
        let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        check(&quad, [0.0, 0.0, 1.0], 1.0);
        let mut out = Vec::new();
        Triangulator::new().triangulate(&[2, 0, 1], &quad, &mut out);
        assert_eq!(out, vec![[2, 0, 1]]);
    }

    #[test]
    fn polygon_without_area_becomes_a_fan() {
        let line = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let mut out = Vec::new();
        Triangulator::new().triangulate(&[0, 1, 2, 3], &line, &mut out);
        assert_eq!(out, vec![[0, 1, 2], [0, 2, 3]]);
    }
}
