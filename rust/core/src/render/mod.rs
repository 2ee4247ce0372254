//! Images of meshes: the differentiable soft silhouette of the adversarial loss (the authors'
//! pytorch3d settings, as a candle custom op) with the cameras it is seen from, and PNG output.

pub mod camera;
pub mod image;
pub mod silhouette;
mod soft_raster;

pub use camera::Camera;
pub use image::{write_png, Channels, Image};
pub use silhouette::{discriminator_images, SoftRasterizer};
