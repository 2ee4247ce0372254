//! What the mesh losses need of a source mesh, computed once per shape in f64 and without
//! gradient: its faces, vertices, face normals, and the authors' cotangent Laplacian
//! (laplacian.py, "cot") as a sparse matrix.

use crate::{Error, Result};
use candle_core::{Device, Tensor};
use std::sync::Arc;

/// The cotangent Laplacian as the authors build it, in CSR form: L_ij = cot a_ij + cot b_ij over
/// the (one or two) faces of edge ij, without the usual 1/2 and without a diagonal.
pub struct CotLaplacian {
    /// Row r's entries are cols/vals[offsets[r]..offsets[r + 1]], columns ascending.
    pub offsets: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
    /// 1 / row sum where the row sum is positive; the raw row sum otherwise (their quirk:
    /// a vertex with no face gets 0, so its offset enters the loss as -d).
    pub row_scale: Vec<f64>,
}

impl CotLaplacian {
    pub fn new(vertices: &[[f64; 3]], faces: &[[usize; 3]]) -> CotLaplacian {
        let n = vertices.len();
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for f in faces {
            let cot = face_cotangents(vertices, f);
            // cot[c] is the angle at corner c, opposite the edge of the two other corners
            for c in 0..3 {
                let (i, j) = (f[(c + 1) % 3], f[(c + 2) % 3]);
                rows[i].push((j, cot[c]));
                rows[j].push((i, cot[c]));
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let (mut cols, mut vals, mut row_scale) = (Vec::new(), Vec::new(), Vec::with_capacity(n));
        offsets.push(0);
        for mut row in rows {
            row.sort_by_key(|&(j, _)| j);
            let mut sum = 0.0;
            for (j, v) in row {
                sum += v;
                if cols.len() > *offsets.last().unwrap_or(&0) && cols.last() == Some(&j) {
                    *vals.last_mut().expect("a column has its value") += v;
                } else {
                    cols.push(j);
                    vals.push(v);
                }
            }
            offsets.push(cols.len());
            row_scale.push(if sum > 0.0 { 1.0 / sum } else { sum });
        }
        CotLaplacian { offsets, cols, vals, row_scale }
    }

    pub fn rows(&self) -> usize {
        self.row_scale.len()
    }

    /// y = L x for x (n, 3) row-major.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for (r, out) in y.chunks_exact_mut(3).enumerate() {
            for e in self.offsets[r]..self.offsets[r + 1] {
                let (j, w) = (self.cols[e], self.vals[e]);
                for d in 0..3 {
                    out[d] += w * x[j * 3 + d];
                }
            }
        }
        y
    }
}

/// Cotangents of a face's angles as laplacian.py computes them: (b^2 + c^2 - a^2) / (4 area),
/// area by Heron's formula with its radicand clamped at 1e-12.
pub fn face_cotangents(v: &[[f64; 3]], f: &[usize; 3]) -> [f64; 3] {
    let len = |i: usize, j: usize| dist(&v[f[i]], &v[f[j]]);
    // side c is opposite corner c
    let s = [len(1, 2), len(2, 0), len(0, 1)];
    let p = 0.5 * (s[0] + s[1] + s[2]);
    let area = (p * (p - s[0]) * (p - s[1]) * (p - s[2])).max(1e-12).sqrt();
    let sq = s.map(|x| x * x);
    std::array::from_fn(|c| (sq[(c + 1) % 3] + sq[(c + 2) % 3] - sq[c]) / area / 4.0)
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Un-normalized face normal (B - A) x (C - A): its length is twice the face's area.
pub fn face_normal(v: &[[f64; 3]], f: &[usize; 3]) -> [f64; 3] {
    let (a, b, c) = (v[f[0]], v[f[1]], v[f[2]]);
    let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
}

/// A source mesh's faces with their un-normalized normals, for the normal loss.
pub struct SourceFaces {
    /// Face corners, flattened (3F).
    pub corners: Vec<u32>,
    /// (B - A) x (C - A) per face.
    pub normals: Vec<[f64; 3]>,
    /// Their lengths (twice the face areas).
    pub lengths: Vec<f64>,
}

/// Per-mesh data of the normal and Laplacian losses.
pub struct MeshTerms {
    /// Source vertices (n, 3), f64.
    pub vertices: Tensor,
    pub faces: Arc<SourceFaces>,
    pub laplacian: Arc<CotLaplacian>,
}

impl MeshTerms {
    pub fn new(vertices: &[[f64; 3]], faces: &[[usize; 3]], device: &Device) -> Result<MeshTerms> {
        let n = vertices.len();
        if n == 0 || faces.is_empty() {
            return Err(Error::InvalidMesh(format!(
                "mesh losses need vertices and faces ({n} vertices, {} faces)",
                faces.len()
            )));
        }
        if n > u32::MAX as usize {
            return Err(Error::InvalidMesh(format!("{n} vertices is too many for the mesh losses")));
        }
        if let Some(p) = vertices.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(Error::InvalidMesh(format!("vertex {p} is not finite: {:?}", vertices[p])));
        }
        if let Some(f) = faces.iter().position(|f| f.iter().any(|&i| i >= n)) {
            return Err(Error::InvalidMesh(format!(
                "face {f} {:?} refers to a vertex beyond the {n} vertices",
                faces[f]
            )));
        }
        let normals: Vec<[f64; 3]> = faces.iter().map(|f| face_normal(vertices, f)).collect();
        let lengths = normals.iter().map(|m| (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt()).collect();
        Ok(MeshTerms {
            vertices: Tensor::from_iter(vertices.iter().flatten().copied(), device)?.reshape((n, 3))?,
            faces: Arc::new(SourceFaces {
                corners: faces.iter().flatten().map(|&i| i as u32).collect(),
                normals,
                lengths,
            }),
            laplacian: Arc::new(CotLaplacian::new(vertices, faces)),
        })
    }

    pub fn vertex_count(&self) -> usize {
        self.laplacian.rows()
    }

    pub fn face_count(&self) -> usize {
        self.faces.normals.len()
    }
}

/// Deformed meshes must pair one to one with their source terms, (n_i, 3) each, one dtype.
pub(crate) fn check_meshes(deformed: &[Tensor], meshes: &[&MeshTerms], what: &str) -> Result<()> {
    if deformed.is_empty() || deformed.len() != meshes.len() {
        return Err(Error::InvalidArgument(format!(
            "{what}: {} deformed meshes for {} sources",
            deformed.len(),
            meshes.len()
        )));
    }
    for (i, (v, m)) in deformed.iter().zip(meshes).enumerate() {
        if v.dims() != [m.vertex_count(), 3] || v.dtype() != deformed[0].dtype() {
            return Err(Error::InvalidArgument(format!(
                "{what}: mesh {i} deformed as {:?} {:?}, its source has {} vertices",
                v.dims(),
                v.dtype(),
                m.vertex_count()
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_triangle_cotangents() {
        // legs 3 and 4: the right angle has cot 0; at (3, 0, 0) the adjacent leg is 3 and the
        // opposite 4, cot 3/4; at (0, 4, 0), 4/3
        let v = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 4.0, 0.0]];
        let c = face_cotangents(&v, &[0, 1, 2]);
        let e = [0.0, 3.0 / 4.0, 4.0 / 3.0];
        for (a, b) in c.iter().zip(e) {
            assert!((a - b).abs() < 1e-12, "{c:?}");
        }
    }

    #[test]
    fn two_triangles_share_an_edge_without_half_and_diagonal() {
        // unit square split along 1-2: every angle is 90 or 45 degrees
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [5.0, 5.0, 5.0]];
        let l = CotLaplacian::new(&v, &[[0, 1, 2], [1, 3, 2]]);
        let row = |r: usize| -> Vec<(usize, f64)> {
            (l.offsets[r]..l.offsets[r + 1]).map(|e| (l.cols[e], l.vals[e])).collect()
        };
        // the shared diagonal edge sees the two right angles: cot 90 + cot 90 = 0
        // the outer edges see one 45-degree angle each: cot 45 = 1, with no 1/2
        let close = |a: &[(usize, f64)], b: &[(usize, f64)]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.0 == y.0 && (x.1 - y.1).abs() < 1e-12)
        };
        assert!(close(&row(0), &[(1, 1.0), (2, 1.0)]), "{:?}", row(0));
        assert!(close(&row(1), &[(0, 1.0), (2, 0.0), (3, 1.0)]), "{:?}", row(1));
        assert!(close(&row(3), &[(1, 1.0), (2, 1.0)]), "{:?}", row(3));
        assert!((l.row_scale[0] - 0.5).abs() < 1e-12);
        // the loose vertex has no entries and keeps its raw (zero) row sum
        assert!(row(4).is_empty());
        assert_eq!(l.row_scale[4], 0.0);
    }

    #[test]
    fn row_sums_are_never_negative_and_zero_ones_stay_raw() {
        // a face adds cot_j + cot_k = s_i^2 / (2 area) to row i (s_i the side opposite i), so
        // row sums are >= 0: the "row sum <= 0" branch is hit by vertices with no face, or whose
        // faces have their two other corners at one place
        let s = 3f64.sqrt();
        let v = [[0.0, 0.0, 0.0], [s, 0.0, 0.0], [s / 2.0, 0.5, 0.0]];
        let l = CotLaplacian::new(&v, &[[0, 1, 2]]);
        // 30-30-120 triangle of area sqrt3/4; row 0 sees the side 1-2 of length 1
        let sum0: f64 = l.vals[l.offsets[0]..l.offsets[1]].iter().sum();
        assert!((sum0 - 1.0 / (2.0 * s / 4.0)).abs() < 1e-12, "{sum0}");
        assert!((l.row_scale[0] - 1.0 / sum0).abs() < 1e-12);
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let l = CotLaplacian::new(&v, &[[0, 1, 2]]);
        let sum0: f64 = l.vals[l.offsets[0]..l.offsets[1]].iter().sum();
        assert_eq!(sum0, 0.0);
        assert_eq!(l.row_scale[0], 0.0);
    }

    #[test]
    fn bad_meshes_are_refused() {
        let d = Device::Cpu;
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert!(MeshTerms::new(&v, &[], &d).is_err());
        assert!(MeshTerms::new(&v, &[[0, 1, 3]], &d).is_err());
        assert!(MeshTerms::new(&[[0.0, f64::NAN, 0.0], v[1], v[2]], &[[0, 1, 2]], &d).is_err());
        let t = MeshTerms::new(&v, &[[0, 1, 2]], &d).unwrap();
        assert_eq!((t.vertex_count(), t.face_count()), (3, 1));
    }
}
