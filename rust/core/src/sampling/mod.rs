//! Where the networks look at a shape: control points on the mesh, and points sampled on its
//! surface.

pub mod control_points;
pub mod surface;

pub use control_points::{farthest_point_sampling, mirror_pair_sampling, mirror_partners};
pub use surface::{sample_surface, SurfaceSamples};
