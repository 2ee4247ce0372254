//! metahandles core: learned meta-handles (DeepMetaHandles, CVPR 2021) for meshes, without
//! Python. The bindings crate (rust/python) and the CLI (src/bin/metahandles) are thin layers
//! over this one; the design facts the code relies on are in docs/ at the repository root.
//!
//! The modules are declared in layers: each uses only modules declared above it
//! (`tests/architecture.rs` checks it, and that no modules import each other in a circle).
//!
//! Shared by all: [`geometry`] (3-D vector helpers, bounding boxes), [`error`] (the one error
//! type, mapped once onto Python exceptions), [`files`] (regular-file reads bounded by size,
//! atomic writes), [`limits`] (counts and free memory, checked before allocating) and
//! [`finite`] (outputs checked finite before they are written or returned).
//!
//! The pipeline:
//!
//! 1. [`mesh`]: read a surface mesh (every format of `mesh::Format::ALL`), weld, triangulate,
//!    normalize into the unit sphere.
//! 2. [`sampling`]: control points (farthest points over the edge graph) and area-uniform
//!    surface samples.
//! 3. [`bihar`]: biharmonic coordinates on a tet embedding (the sparse solve).
//! 4. [`embed`]: the volumetric tet embedding around the surface (lattice, or a given tet mesh).
//! 5. [`weights`]: the whole of 1-4 for one mesh: control points, W, surface samples and W_pc.
//!    [`floor`]: floor contacts kept by construction (handles' vertical offsets projected).
//! 6. [`data`]: dataset folders: importers, preprocessing through `weights`, the cache, `Dataset`.
//! 7. [`synth`]: procedural chairs and tables with known generative parameters.
//! 8. [`rigid_parts`]: "keep parts rigid": handle fields projected onto each part's affine maps.
//! 9. [`orient`]: a mesh file's frame (up and front among the 24 axis-aligned ones), found by a
//!    shape prior when not given, with the category check.
//! 10. [`fit`]: a source fitted to a target: learned and global handles, Chamfer distance
//!     minimized inside the sliders' limits; and pull, slider values that bring dragged
//!     vertices to their targets (one bounded quadratic solver for both).
//! 11. [`ops`]: custom candle ops with hand-written backward passes, for the layers and the
//!     losses.
//! 12. [`render`]: the soft silhouettes the discriminator sees (a custom op of its own);
//!     previews, contact sheets, plots.
//! 13. [`nets`]: the networks: `model` (trainable candle graphs), `io` (model files: `Model`
//!     with its networks, metadata and shape prior; the shipped ones; checkpoint import),
//!     `infer` (the fast inference path for one shape, fits).
//! 14. [`train`]: the losses (typed `Term`s), Adam, the schedule, checkpoints, the training loop.
//! 15. [`eval`]: the paper's metrics on held-out shapes, what each handle does, reports.
//!
//! Where things go: a mesh format is a reader in `mesh/` and a variant of `mesh::Format`; a loss
//! term is a function in `train/losses/` and a variant of `train::losses::Term`; a custom op
//! with its backward goes in `ops/`.

pub mod geometry;
pub mod error;
pub mod files;
pub mod limits;
pub mod finite;
pub mod mesh;
pub mod sampling;
pub mod bihar;
pub mod embed;
pub mod weights;
pub mod floor;
pub mod data;
pub mod synth;
pub mod rigid_parts;
pub mod orient;
pub mod fit;
pub mod ops;
pub mod render;
pub mod nets;
pub mod train;
pub mod eval;
#[cfg(test)]
mod test_util;

pub use error::{Error, Result};
