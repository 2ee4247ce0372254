//! Images of meshes: the differentiable soft silhouette of the adversarial loss (the authors'
//! pytorch3d settings, as a candle custom op) with the cameras it is seen from; and pictures for
//! people: PNG output, text with a bundled font, the loss plot.

pub mod camera;
pub mod contact_sheet;
pub mod font;
pub mod image;
mod pixel_box;
pub mod plot;
pub mod preview;
pub mod silhouette;
pub(crate) mod soft_raster;

pub use camera::Camera;
pub use contact_sheet::contact_sheet;
pub use image::{write_png, Channels, Image};
pub use plot::plot_losses;
pub use preview::{Colouring, Preview};
pub use silhouette::SoftRasterizer;
