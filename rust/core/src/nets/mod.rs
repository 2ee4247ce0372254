//! The three networks of DeepMetaHandles (CVPR 2021) in candle, with the authors' architecture
//! (docs/networks.md): the PointNet encoder, MetaHandleNet (meta-handles and their
//! coefficient ranges), DeformNet (coefficients that fit a source to a target) and the
//! discriminator; model files; and a fused inference path for one shape on the CPU.
//!
//! Layout: tensors are channel-last, (rows, channels), so the authors' kernel-1 Conv1d layers
//! are matmuls against the weight (out, in) and BatchNorm reduces over rows. Networks are f32,
//! geometry f64: callers convert at the boundary (infer/ does).

pub mod infer;
pub mod io;
pub mod model;

pub use infer::{FitResult, HandlesResult, ShapeInput};
pub use io::model_file::{Model, ModelMetadata, FORMAT_VERSION};
pub use model::generator::{Generator, GeneratorConfig, GeneratorOutput};
pub use model::handle_layout::HandleLayout;
pub use model::layers::Mode;

use crate::Error;

/// Tensor failures inside the networks are bugs or resource exhaustion, not user errors: they
/// are reported with candle's message.
impl From<candle_core::Error> for Error {
    fn from(e: candle_core::Error) -> Self {
        Error::Network(e.to_string())
    }
}
