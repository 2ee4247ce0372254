//! metahandles core: mesh input, control points, biharmonic coordinates on a volumetric
//! embedding. No Python here: the bindings crate (rust/python) is a thin layer over this one.

pub mod bihar;
pub mod data;
pub mod embed;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod mesh;
pub mod nets;
pub mod ops;
pub mod render;
pub mod rigid_parts;
pub mod sampling;
pub mod synth;
pub mod train;
pub mod weights;

pub use error::{Error, Result};
