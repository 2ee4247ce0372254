//! Shaded previews of meshes for people (contact sheets of deformed shapes): a hard z-buffer,
//! flat Lambert shading from a light above the camera's left shoulder plus a little ambient,
//! two-sided (artists' meshes are often inconsistently oriented), on white, anti-aliased by
//! supersampling. Same cameras as the silhouettes.

use super::camera::{Camera, Projected};
use super::image::{Channels, Image};
use super::pixel_box::{extent, PixelBox};
use crate::geometry::{cross, dot, norm, sub, Vec3};
use crate::{Error, Result};
use rayon::prelude::*;

/// What colour each part of the mesh is, linear RGB in [0, 1].
#[derive(Debug, Clone, Copy)]
pub enum Colouring<'a> {
    Uniform([f64; 3]),
    /// One colour per vertex, interpolated over the faces.
    PerVertex(&'a [[f64; 3]]),
    PerFace(&'a [[f64; 3]]),
}

#[derive(Debug, Clone, Copy)]
pub struct Preview {
    /// Image side in pixels.
    pub size: usize,
    /// Samples per pixel side (anti-aliasing).
    pub supersample: usize,
    pub camera: Camera,
    /// Share of the light that reaches faces turned away from the lamp.
    pub ambient: f64,
}

/// A light grey that keeps the shading's contrast.
pub const DEFAULT_COLOUR: [f64; 3] = [0.72, 0.74, 0.78];

impl Default for Preview {
    /// A 3/4 view (front right, from a little above) that shows a chair's front, side and top.
    fn default() -> Self {
        Preview { size: 256, supersample: 3, camera: Camera::look_at(2.3, 20.0, 35.0), ambient: 0.25 }
    }
}

/// Rows of the supersampled image each rayon task fills.
const BAND: usize = 16;

struct ScreenTriangle {
    /// Pixel coordinates (column, row) in the supersampled image and 1 / depth.
    p: [[f64; 2]; 3],
    inv_z: [f64; 3],
    pixels: PixelBox,
    shade: f64,
}

impl Preview {
    pub fn render(&self, vertices: &[[f64; 3]], faces: &[[usize; 3]], colouring: Colouring) -> Result<Image> {
        self.check(vertices, faces, colouring)?;
        let n = self.size * self.supersample;
        let q: Vec<Projected> = vertices.iter().map(|&v| self.camera.project(v)).collect();
        // the lamp: up and to the left of the camera, towards the scene
        let lamp = {
            let [x, y, z] = self.camera.axes;
            let d: Vec3 = std::array::from_fn(|k| 0.5 * x[k] + 0.8 * y[k] - 0.6 * z[k]);
            let l = norm(d);
            d.map(|c| c / l)
        };
        let tris: Vec<Option<ScreenTriangle>> = faces
            .par_iter()
            .map(|f| {
                let t = f.map(|i| q[i]);
                if t.iter().any(|v| v.z.is_nan() || v.z <= 0.0) {
                    return None;
                }
                // NDC (+x left, +y up) to pixel (column right, row down)
                let p = t.map(|v| [(1.0 - v.x) * n as f64 / 2.0, (1.0 - v.y) * n as f64 / 2.0]);
                let area = edge(p[0], p[1], p[2]);
                if area.abs() < 1e-12 {
                    return None;
                }
                let normal = cross(sub(vertices[f[1]], vertices[f[0]]), sub(vertices[f[2]], vertices[f[0]]));
                let len = norm(normal);
                let lambert = if len > 0.0 { (dot(normal, lamp) / len).abs() } else { 0.0 };
                let (lo, hi) = extent(&p);
                let range = |a: f64, b: f64| {
                    let (a, b) = ((a - 0.5).ceil().max(0.0), (b - 0.5).floor().min(n as f64 - 1.0));
                    (a <= b).then_some((a as usize, b as usize))
                };
                Some(ScreenTriangle {
                    p,
                    inv_z: t.map(|v| 1.0 / v.z),
                    pixels: PixelBox { rows: range(lo[1], hi[1])?, cols: range(lo[0], hi[0])? },
                    shade: self.ambient + (1.0 - self.ambient) * lambert,
                })
            })
            .collect();
        let colour_at = |fi: usize, w: [f64; 3]| -> [f64; 3] {
            match colouring {
                Colouring::Uniform(c) => c,
                Colouring::PerFace(c) => c[fi],
                Colouring::PerVertex(c) => {
                    let f = faces[fi];
                    std::array::from_fn(|k| w[0] * c[f[0]][k] + w[1] * c[f[1]][k] + w[2] * c[f[2]][k])
                }
            }
        };
        // supersampled linear RGB; each band of rows is its own z-buffer
        let mut fine = vec![[1.0f64; 3]; n * n];
        fine.par_chunks_mut(BAND * n).enumerate().for_each(|(band, out)| {
            let (r0, r1) = (band * BAND, (band * BAND + out.len() / n).min(n));
            let mut depth = vec![f64::NEG_INFINITY; out.len()]; // 1 / z: larger is nearer
            for (fi, t) in tris.iter().enumerate() {
                let Some(t) = t else { continue };
                let Some(band) = t.pixels.within(r0..r1, 0..n) else { continue };
                let area = edge(t.p[0], t.p[1], t.p[2]);
                for row in band.rows.0..=band.rows.1 {
                    for col in band.cols.0..=band.cols.1 {
                        let s = [col as f64 + 0.5, row as f64 + 0.5];
                        let b = [
                            edge(t.p[1], t.p[2], s) / area,
                            edge(t.p[2], t.p[0], s) / area,
                            edge(t.p[0], t.p[1], s) / area,
                        ];
                        if b.iter().any(|&x| x < 0.0) {
                            continue;
                        }
                        let iz = b[0] * t.inv_z[0] + b[1] * t.inv_z[1] + b[2] * t.inv_z[2];
                        let at = (row - r0) * n + col;
                        if iz > depth[at] {
                            depth[at] = iz;
                            // perspective-correct weights for the colour
                            let w = [b[0] * t.inv_z[0] / iz, b[1] * t.inv_z[1] / iz, b[2] * t.inv_z[2] / iz];
                            out[at] = colour_at(fi, w).map(|c| c * t.shade);
                        }
                    }
                }
            }
        });
        Ok(self.downsample(&fine))
    }

    fn downsample(&self, fine: &[[f64; 3]]) -> Image {
        let (s, k) = (self.size, self.supersample);
        let n = s * k;
        let data = (0..s * s)
            .into_par_iter()
            .flat_map_iter(|i| {
                let (row, col) = (i / s, i % s);
                let mut acc = [0.0; 3];
                for dy in 0..k {
                    for dx in 0..k {
                        let c = fine[(row * k + dy) * n + col * k + dx];
                        (0..3).for_each(|j| acc[j] += c[j]);
                    }
                }
                acc.map(|a| to_srgb(a / (k * k) as f64))
            })
            .collect();
        Image { width: s, height: s, channels: Channels::Rgb, data }
    }

    fn check(&self, vertices: &[[f64; 3]], faces: &[[usize; 3]], colouring: Colouring) -> Result<()> {
        if self.size == 0 || self.supersample == 0 || self.size * self.supersample > 8192 {
            return Err(Error::InvalidArgument(format!(
                "a preview needs size >= 1 and supersample >= 1 with size x supersample <= 8192, got {} x {}",
                self.size, self.supersample
            )));
        }
        if let Some((i, f)) = faces.iter().enumerate().find(|(_, f)| f.iter().any(|&v| v >= vertices.len())) {
            return Err(Error::InvalidMesh(format!("face {i} {f:?} indexes past the {} vertices", vertices.len())));
        }
        if let Some(i) = vertices.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(Error::InvalidMesh(format!("vertex {i} is not finite ({:?})", vertices[i])));
        }
        let (what, len, want) = match colouring {
            Colouring::Uniform(_) => return Ok(()),
            Colouring::PerVertex(c) => ("vertex", c.len(), vertices.len()),
            Colouring::PerFace(c) => ("face", c.len(), faces.len()),
        };
        if len != want {
            return Err(Error::InvalidArgument(format!("{len} {what} colours for {want} {what}s")));
        }
        Ok(())
    }
}

fn edge(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Linear [0, 1] to an sRGB byte, so that the shading's steps look even.
fn to_srgb(c: f64) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0).round() as u8
}
