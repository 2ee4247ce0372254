//! Custom candle ops: forward and hand-written backward passes on the CPU storage, where
//! candle's own ops would be slow, hold too much memory or give NaN. The networks' layers, the
//! renderer and the losses call them through the safe functions each module exports; `storage`
//! is how every op reads and writes candle's CPU storage, `f32_op3` the one adapter of the
//! three-input f32 ops (BatchNorm, the fused units, the pair block) to candle, and `gemm` the raw
//! matmul kernel of the fused paths, `simd` the AVX2 build of their loops.

pub(crate) mod batch_norm;
pub(crate) mod bce;
pub(crate) mod f32_op3;
pub(crate) mod gemm;
pub(crate) mod im2col;
pub(crate) mod laplacian;
pub(crate) mod max_pool;
pub mod mesh_terms;
pub(crate) mod normal;
pub mod pair;
pub(crate) mod row_norm;
pub(crate) mod simd;
pub(crate) mod storage;
pub(crate) mod unit;
pub(crate) mod unit_max;
