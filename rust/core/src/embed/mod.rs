//! Volumetric embeddings: tet meshes around a surface, on which biharmonic coordinates are
//! computed and then interpolated to the surface's vertices.
//!
//! - `grid`: the regular grid of cells, its Kuhn tetrahedra and point location in them.
//! - `voxelize`: which cells the lattice keeps (the surface band, the inside, bridges).
//! - `lattice`: the default embedding, end to end (any mesh: open, non-manifold, many parts).
//! - `memory`: what a lattice will need, estimated before it is built.
//! - `tet`: a tet mesh given by the caller (e.g. fTetWild), with the surface vertices in it.

pub mod grid;
pub mod lattice;
pub mod memory;
pub mod tet;
mod voxelize;
