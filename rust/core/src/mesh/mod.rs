//! Mesh input: readers for each file format (one module per format), and the preparation
//! every mesh goes through before any geometry is computed on it.
//!
//! Data flow: `read` (file, in its own order) -> `RawMesh` -> `prepare` (weld, triangulate,
//! drop degenerate faces, keep loose vertices, normalize into the unit sphere) -> `PreparedMesh`.

pub mod components;
mod format;
mod gltf;
mod lexer;
mod medit;
mod normalize;
mod obj;
mod off;
mod ply;
mod prepare;
mod stl;
mod triangulate;
mod weld;

pub use format::{read, read_bytes, Format, MEDIT_EXTENSION};
pub use medit::{read_medit, read_medit_bytes, write_medit, TetMesh};
pub use prepare::{load, prepare, prepare_triangles, PrepareReport, PreparedMesh};

/// A mesh as the file has it: positions in file order, polygons (any size >= 3) indexing them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawMesh {
    pub positions: Vec<[f64; 3]>,
    pub polygons: Vec<Vec<usize>>,
}

/// A triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[usize; 3]>,
}

/// The similarity that maps file coordinates into the unit sphere: `normalized = (x - center) / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalization {
    pub center: [f64; 3],
    pub scale: f64,
}

impl Normalization {
    pub const IDENTITY: Normalization = Normalization { center: [0.0; 3], scale: 1.0 };

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| (p[k] - self.center[k]) / self.scale)
    }

    pub fn invert(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| p[k] * self.scale + self.center[k])
    }
}
