//! The soft silhouette of the adversarial loss as a candle custom op: forward rasterizes
//! (render/soft_raster.rs) and keeps the fragments; backward is hand-written from them, through the
//! perspective projection to the vertex positions.

use super::camera::Camera;
use super::soft_raster::{pixel_ndc, rasterize, signed_distance_gradient, Fragments, RasterSettings};
use crate::ops::storage;
use crate::{Error, Result};
use candle_core::{CpuStorage, CustomOp1, DType, Layout, Shape, Tensor};
use rayon::prelude::*;
use std::sync::{Arc, OnceLock};

/// The authors' silhouettes' side in pixels, which the discriminator takes.
pub const SIZE: usize = 128;

/// The sigmoid probability at the blur radius: the authors' blur_radius = ln(1/p - 1) sigma.
const EDGE_PROBABILITY: f64 = 1e-4;

/// pytorch3d's SoftSilhouetteShader behind a MeshRasterizer, with the authors' settings by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftRasterizer {
    /// Image side in pixels.
    pub size: usize,
    /// Sharpness of the edge, in squared NDC units.
    pub sigma: f64,
    /// How many faces, nearest in depth, blend at a pixel.
    pub faces_per_pixel: usize,
}

impl Default for SoftRasterizer {
    fn default() -> Self {
        SoftRasterizer { size: SIZE, sigma: 1e-4, faces_per_pixel: 40 }
    }
}

impl SoftRasterizer {
    /// ln(1/1e-4 - 1) sigma: faces farther than this (squared NDC distance) add under 1e-4.
    pub fn blur_radius(&self) -> f64 {
        (1.0 / EDGE_PROBABILITY - 1.0).ln() * self.sigma
    }

    /// Soft silhouette (S, S) in [0, 1], row 0 at the top, of the mesh (vertices (n, 3) f32,
    /// differentiable) seen by `camera`. Empty faces give a zero image.
    pub fn silhouette(&self, vertices: &Tensor, faces: &Arc<Vec<[u32; 3]>>, camera: &Camera) -> Result<Tensor> {
        let settings = self.settings()?;
        let (n, three) = vertices
            .dims2()
            .map_err(|_| Error::InvalidArgument(format!("vertices must be (n, 3), got {:?}", vertices.dims())))?;
        if three != 3 || vertices.dtype() != DType::F32 {
            return Err(Error::InvalidArgument(format!(
                "vertices must be (n, 3) f32, got {:?} {:?}",
                vertices.dims(),
                vertices.dtype()
            )));
        }
        if let Some((i, f)) = faces.iter().enumerate().find(|(_, f)| f.iter().any(|&v| v as usize >= n)) {
            return Err(Error::InvalidMesh(format!("face {i} {f:?} indexes past the {n} vertices")));
        }
        let op = SilhouetteOp { settings, faces: faces.clone(), camera: *camera, fragments: OnceLock::new() };
        // a strided view (transposed, narrowed) is copied in the graph, so the op reads rows
        Ok(vertices.contiguous()?.apply_op1(op)?)
    }

    fn settings(&self) -> Result<RasterSettings> {
        if self.size == 0 || self.faces_per_pixel == 0 || !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "the soft rasterizer needs size >= 1, faces_per_pixel >= 1 and a finite sigma > 0, got {self:?}"
            )));
        }
        Ok(RasterSettings {
            size: self.size,
            sigma: self.sigma,
            blur_radius: self.blur_radius(),
            faces_per_pixel: self.faces_per_pixel,
        })
    }
}

struct SilhouetteOp {
    settings: RasterSettings,
    faces: Arc<Vec<[u32; 3]>>,
    camera: Camera,
    /// Set by the forward pass, read by the backward pass of the same graph node.
    fragments: OnceLock<Fragments>,
}

impl CustomOp1 for SilhouetteOp {
    fn name(&self) -> &'static str {
        "soft-silhouette"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let flat = storage::f32s(storage, layout, "soft silhouette", "vertices")?;
        let vertices: Vec<[f64; 3]> = flat.chunks_exact(3).map(|c| [c[0] as f64, c[1] as f64, c[2] as f64]).collect();
        if let Some(i) = vertices.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            candle_core::bail!("soft silhouette: vertex {i} is not finite ({:?})", vertices[i]);
        }
        let fragments = rasterize(&self.settings, &self.camera, &vertices, &self.faces);
        let alpha: Vec<f32> = fragments.alpha.iter().map(|&a| a as f32).collect();
        if self.fragments.set(fragments).is_err() {
            candle_core::bail!("soft silhouette: one op instance ran forward twice");
        }
        let s = self.settings.size;
        Ok((CpuStorage::F32(alpha), Shape::from((s, s))))
    }

    fn bwd(&self, vertices: &Tensor, _alpha: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let Some(frags) = self.fragments.get() else {
            candle_core::bail!("soft silhouette: backward before forward");
        };
        let grad: Vec<f32> = grad.to_dtype(DType::F32)?.flatten_all()?.to_vec1()?;
        let s = self.settings.size;
        // per (pixel, face) pair, its three vertices' NDC gradients; gathered in a fixed order
        // so that the sums below are the same on every run
        let contributions: Vec<(u32, [[f64; 2]; 3])> = frags
            .pairs
            .par_iter()
            .filter_map(|pf| {
                let g = grad[pf.pixel as usize] as f64 * pf.dalpha_ddist;
                if g == 0.0 {
                    return None;
                }
                let f = self.faces[pf.face as usize];
                let v = f.map(|i| [frags.projected[i as usize].x, frags.projected[i as usize].y]);
                let (row, col) = (pf.pixel as usize / s, pf.pixel as usize % s);
                let dd = signed_distance_gradient(v, [pixel_ndc(col, s), pixel_ndc(row, s)], pf.nearest);
                Some((pf.face, dd.map(|d| [g * d[0], g * d[1]])))
            })
            .collect();
        let n = frags.projected.len();
        let mut ndc = vec![[0.0f64; 2]; n];
        for (face, g) in contributions {
            for (k, &vi) in self.faces[face as usize].iter().enumerate() {
                ndc[vi as usize][0] += g[k][0];
                ndc[vi as usize][1] += g[k][1];
            }
        }
        let out: Vec<f32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let g = ndc[i];
                let p = if g == [0.0, 0.0] { [0.0; 3] } else { self.camera.pull_back(frags.projected[i], g[0], g[1]) };
                p.map(|x| x as f32)
            })
            .collect();
        Ok(Some(Tensor::from_vec(out, (n, 3), vertices.device())?))
    }
}
