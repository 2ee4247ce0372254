//! metahandles core: learned meta-handles (DeepMetaHandles, CVPR 2021) for meshes, without
//! Python. The bindings crate (rust/python) and the CLI (src/bin/metahandles) are thin layers
//! over this one; the design facts the code relies on are in docs/ at the repository root.
//!
//! The pipeline, in the order of the modules below:
//!
//! 1. [`mesh`]: read a surface mesh (every format of `mesh::Format::ALL`), weld, triangulate,
//!    normalize into the unit sphere.
//! 2. [`sampling`]: control points (farthest points over the edge graph) and area-uniform
//!    surface samples.
//! 3. [`embed`]: a volumetric tet embedding around the surface (lattice, or a given tet mesh).
//! 4. [`bihar`]: biharmonic coordinates on the embedding (the sparse solve).
//! 5. [`weights`]: the whole of 1-4 for one mesh: control points, W, surface samples and W_pc.
//! 6. [`synth`]: procedural chairs and tables with known generative parameters.
//! 7. [`data`]: dataset folders: importers, preprocessing through `weights`, the cache, `Dataset`.
//! 8. [`nets`]: the networks: `model` (trainable candle graphs), `io` (model files, checkpoint
//!    import), `infer` (the fast inference path for one shape).
//! 9. [`ops`]: custom candle ops with hand-written backward passes, for the layers, the
//!    renderer and the losses.
//! 10. [`render`]: the soft silhouettes the discriminator sees; previews, contact sheets, plots.
//! 11. [`train`]: the losses (typed `Term`s), Adam, the schedule, checkpoints, the training loop.
//! 12. [`eval`]: the paper's metrics on held-out shapes, what each handle does, reports.
//! 13. [`fit`]: a source fitted to a target: learned and global handles, Chamfer distance
//!     minimized inside the sliders' limits; and pull, slider values that bring dragged
//!     vertices to their targets.
//!
//! Beside the pipeline: [`orient`], a mesh file's frame (up and front among the 24 axis-aligned
//! ones), found by a model's shape prior when not given, with the category check; and
//! [`rigid_parts`], "keep parts rigid": handle fields projected onto each part's affine maps.
//!
//! Shared by all: [`geometry`] (3-D vector helpers), [`error`] (the one error type, mapped
//! once onto Python exceptions), [`files`] (regular-file reads bounded by size, atomic writes),
//! [`limits`] (counts and free memory, checked before allocating) and [`finite`] (outputs
//! checked finite before they are written or returned).
//!
//! Where things go: a mesh format is a reader in `mesh/` and a variant of `mesh::Format`; a loss
//! term is a function in `train/losses/` and a variant of `train::losses::Term`; a custom op
//! with its backward goes in `ops/`.

pub mod mesh;
pub mod sampling;
pub mod embed;
pub mod bihar;
pub mod weights;
pub mod synth;
pub mod data;
pub mod nets;
pub mod ops;
pub mod orient;
pub mod render;
pub mod rigid_parts;
pub mod train;
pub mod eval;
pub mod fit;
pub mod geometry;
pub mod error;
pub mod files;
pub mod limits;
pub mod finite;

pub use error::{Error, Result};
