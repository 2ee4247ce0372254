//! Orientation: which way a mesh file has its up and front (frame.rs), telling it from the mesh
//! when the user does not say (detect.rs, by the model's shape prior, prior.rs, over a coarse
//! descriptor, descriptor.rs), measuring how well that works (evaluate.rs), and taking a mesh
//! into the models' frame and its results back (apply.rs).

pub mod apply;
pub mod descriptor;
pub mod detect;
pub mod evaluate;
pub mod frame;
pub mod prior;

pub use detect::{detect, Detection, Method};
pub use frame::{Axis, Frame, FrameRequest};
pub use prior::ShapePrior;

use crate::geometry::Vec3;
use crate::Result;

/// The descriptor of an upright mesh (models' frame), as the detector sees it: for priors.
pub fn upright_descriptor(vertices: &[Vec3], faces: &[[usize; 3]]) -> Result<Vec<f32>> {
    Ok(descriptor::describe(&detect::samples(vertices, faces)?))
}
