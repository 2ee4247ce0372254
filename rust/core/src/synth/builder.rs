//! Multi-part meshes from boxes and cylinders, each part its own closed surface (not welded to
//! its neighbours), as artists model furniture. Quads and n-gon caps are left to the core's
//! triangulation.

use crate::data::objfile::Part;
use crate::geometry::{add, cross, dot, norm, scale, Vec3};
use crate::mesh::RawMesh;

/// Longest edge of the parts' quads (cm).
const MAX_EDGE: f64 = 4.0;

/// Quads along a side of this length.
fn divisions(length: f64) -> usize {
    ((length / MAX_EDGE).ceil() as usize).max(1)
}

#[derive(Default)]
pub struct MeshBuilder {
    pub mesh: RawMesh,
    pub parts: Vec<Part>,
}

pub fn unit(a: Vec3) -> Vec3 {
    scale(a, 1.0 / norm(a))
}

impl MeshBuilder {
    fn part(&mut self, name: &str, positions: Vec<Vec3>, polygons: Vec<Vec<usize>>) {
        let base = self.mesh.positions.len();
        let start = self.mesh.polygons.len();
        self.mesh.positions.extend(positions);
        self.mesh.polygons.extend(polygons.into_iter().map(|p| p.into_iter().map(|i| i + base).collect()));
        self.parts.push(Part { name: name.to_string(), polygons: start..self.mesh.polygons.len() });
    }

    /// A box: centre and three orthogonal half-extent vectors. Each face is a grid of quads no
    /// longer than MAX_EDGE, so that even a small part has vertices for control points to sit on
    /// and losses to act on, as real furniture meshes do.
    pub fn cuboid(&mut self, name: &str, center: Vec3, u: Vec3, v: Vec3, w: Vec3) {
        // Outward faces need a right-handed (u, v, w); flipping w keeps the same box.
        let w = if dot(cross(u, v), w) < 0.0 { scale(w, -1.0) } else { w };
        let n = [divisions(2.0 * norm(u)), divisions(2.0 * norm(v)), divisions(2.0 * norm(w))];
        let mut ids = std::collections::HashMap::new();
        let mut positions = Vec::new();
        let mut id = |i: usize, j: usize, k: usize| -> usize {
            *ids.entry((i, j, k)).or_insert_with(|| {
                let s = |a: usize, m: usize| 2.0 * a as f64 / m as f64 - 1.0;
                positions.push(add(add(add(center, scale(u, s(i, n[0]))), scale(v, s(j, n[1]))), scale(w, s(k, n[2]))));
                positions.len() - 1
            })
        };
        let mut polygons = Vec::new();
        let [nu, nv, nw] = n;
        for a in 0..nv {
            for b in 0..nw {
                polygons.push(vec![id(0, a, b), id(0, a, b + 1), id(0, a + 1, b + 1), id(0, a + 1, b)]);
                polygons.push(vec![id(nu, a, b), id(nu, a + 1, b), id(nu, a + 1, b + 1), id(nu, a, b + 1)]);
            }
        }
        for a in 0..nu {
            for b in 0..nw {
                polygons.push(vec![id(a, 0, b), id(a + 1, 0, b), id(a + 1, 0, b + 1), id(a, 0, b + 1)]);
                polygons.push(vec![id(a, nv, b), id(a, nv, b + 1), id(a + 1, nv, b + 1), id(a + 1, nv, b)]);
            }
        }
        for a in 0..nu {
            for b in 0..nv {
                polygons.push(vec![id(a, b, 0), id(a, b + 1, 0), id(a + 1, b + 1, 0), id(a + 1, b, 0)]);
                polygons.push(vec![id(a, b, nw), id(a + 1, b, nw), id(a + 1, b + 1, nw), id(a, b + 1, nw)]);
            }
        }
        self.part(name, positions, polygons);
    }

    /// An axis-aligned box from its min and max corners.
    pub fn aligned_box(&mut self, name: &str, lo: Vec3, hi: Vec3) {
        let c = std::array::from_fn(|k| (lo[k] + hi[k]) / 2.0);
        let h: Vec3 = std::array::from_fn(|k| (hi[k] - lo[k]) / 2.0);
        self.cuboid(name, c, [h[0], 0.0, 0.0], [0.0, h[1], 0.0], [0.0, 0.0, h[2]]);
    }

    /// A bar of square section `thickness` from `a` to `b` (ends square to the bar), its sides
    /// turned like the X-mirror-invariant frame of `ring_frame`.
    pub fn square_bar(&mut self, name: &str, a: Vec3, b: Vec3, thickness: f64) {
        let axis = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let (e1, e2) = ring_frame(unit(axis));
        let center = scale(add(a, b), 0.5);
        self.cuboid(name, center, scale(e1, thickness / 2.0), scale(e2, thickness / 2.0), scale(axis, 0.5));
    }

    /// A closed cylinder from `a` to `b`: rings of quads and two n-gon caps.
    /// Legs from seat or top height `bottom` to the floor, one per attachment point (x, y),
    /// leaning outwards by `splay` radians, each its own part "leg<i>".
    pub fn splayed_legs(
        &mut self,
        attach: &[[f64; 2]],
        bottom: f64,
        length: f64,
        splay: f64,
        thickness: f64,
        round: bool,
    ) {
        for (i, a) in attach.iter().enumerate() {
            let out = unit([a[0], a[1], 0.0]);
            let from = [a[0], a[1], bottom];
            let to = [a[0] + length * splay.sin() * out[0], a[1] + length * splay.sin() * out[1], 0.0];
            let name = format!("leg{i}");
            if round {
                self.cylinder(&name, from, to, thickness / 2.0);
            } else {
                self.square_bar(&name, from, to, thickness);
            }
        }
    }

    pub fn cylinder(&mut self, name: &str, a: Vec3, b: Vec3, radius: f64) {
        let (e1, e2) = ring_frame(unit([b[0] - a[0], b[1] - a[1], b[2] - a[2]]));
        self.elliptic_cylinder(name, a, b, scale(e1, radius), scale(e2, radius));
    }

    /// A cylinder whose section is the ellipse of semi-axes `r1`, `r2` (orthogonal to b - a).
    pub fn elliptic_cylinder(&mut self, name: &str, a: Vec3, b: Vec3, r1: Vec3, r2: Vec3) {
        let axis = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        // Counter-clockwise around the axis, so that the side quads face outwards.
        let r2 = if dot(cross(r1, r2), axis) < 0.0 { scale(r2, -1.0) } else { r2 };
        // A multiple of 4: a mirrored cylinder has the mirrored vertex set, and the section's
        // vertices include the ends of both its axes (so its extents are the diameters).
        let n = (divisions(std::f64::consts::PI * (norm(r1) + norm(r2))).div_ceil(4) * 4).clamp(12, 48);
        let rings = divisions(norm(axis));
        let mut positions = Vec::with_capacity(n * (rings + 1));
        for m in 0..=rings {
            let c = add(a, scale(axis, m as f64 / rings as f64));
            positions.extend((0..n).map(|j| {
                let t = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
                add(add(c, scale(r1, t.cos())), scale(r2, t.sin()))
            }));
        }
        let mut polygons: Vec<Vec<usize>> = Vec::with_capacity(n * rings + 2);
        for m in 0..rings {
            let (lo, hi) = (m * n, (m + 1) * n);
            polygons.extend((0..n).map(|j| vec![lo + j, lo + (j + 1) % n, hi + (j + 1) % n, hi + j]));
        }
        polygons.push((0..n).rev().collect());
        polygons.push((rings * n..(rings + 1) * n).collect());
        self.part(name, positions, polygons);
    }
}

/// Two unit vectors orthogonal to `axis` whose construction commutes with the X mirror (up to
/// the order of a ring's points): the projection of X (or of Y, for an axis along X) and
/// axis x that.
pub fn ring_frame(axis: Vec3) -> (Vec3, Vec3) {
    let reference = if axis[0].abs() > 0.9 { [0.0, 1.0, 0.0] } else { [1.0, 0.0, 0.0] };
    let e1 = unit([
        reference[0] - dot(reference, axis) * axis[0],
        reference[1] - dot(reference, axis) * axis[1],
        reference[2] - dot(reference, axis) * axis[2],
    ]);
    (e1, cross(axis, e1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::prepare;

    fn volume(mesh: &RawMesh) -> f64 {
        // Divergence theorem over fan triangles of each polygon: positive for outward faces.
        mesh.polygons
            .iter()
            .map(|p| {
                (1..p.len() - 1)
                    .map(|k| {
                        let (a, b, c) = (mesh.positions[p[0]], mesh.positions[p[k]], mesh.positions[p[k + 1]]);
                        dot(a, cross(b, c)) / 6.0
                    })
                    .sum::<f64>()
            })
            .sum()
    }

    #[test]
    fn parts_are_closed_outward_and_separate() {
        let mut b = MeshBuilder::default();
        b.aligned_box("box", [0.0, 0.0, 0.0], [2.0, 3.0, 4.0]);
        assert!((volume(&b.mesh) - 24.0).abs() < 1e-12);
        let mut c = MeshBuilder::default();
        c.cylinder("cyl", [1.0, 2.0, 0.0], [1.5, 2.0, 10.0], 1.0);
        // A regular 12-gon of radius 1 has area 3; the axis has length sqrt(100.25).
        assert!((volume(&c.mesh) - 3.0 * 100.25f64.sqrt()).abs() < 1e-9, "{}", volume(&c.mesh));
        let mut both = MeshBuilder::default();
        both.aligned_box("a", [0.0; 3], [1.0; 3]);
        both.square_bar("b", [1.0, 0.0, 0.0], [1.0, 0.0, 5.0], 0.5);
        assert_eq!(both.parts.len(), 2);
        // The 5-long bar is cut in two along its length (quads of at most MAX_EDGE).
        assert_eq!(both.parts[1].polygons, 6..16);
        // Touching parts stay apart: no vertex is shared.
        let prepared = prepare(&both.mesh).unwrap();
        assert_eq!(prepared.mesh.vertices.len(), 8 + 12);
        assert_eq!(prepared.mesh.faces.len(), 32);
    }

    #[test]
    fn mirrored_cylinders_have_mirrored_vertices() {
        let mut b = MeshBuilder::default();
        b.cylinder("r", [10.0, -3.0, 40.0], [14.0, -5.0, 0.0], 1.5);
        b.cylinder("l", [-10.0, -3.0, 40.0], [-14.0, -5.0, 0.0], 1.5);
        let half = b.mesh.positions.len() / 2;
        let (r, l) = b.mesh.positions.split_at(half);
        for p in r {
            let best = l
                .iter()
                .map(|q| (q[0] + p[0]).abs() + (q[1] - p[1]).abs() + (q[2] - p[2]).abs())
                .fold(f64::MAX, f64::min);
            assert!(best < 1e-12, "no mirror image of {p:?}");
        }
    }
}
