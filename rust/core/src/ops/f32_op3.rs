//! The one adapter between candle's three-input custom ops and the networks' fused f32 ops
//! (BatchNorm, the conv -> BN -> ReLU unit, the pair block): it unpacks and checks candle's
//! storages and builds the gradient tensors, so each op is written on plain slices in both
//! directions.

use super::storage;
use crate::Result;
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use std::sync::Arc;

pub(crate) trait F32Op3: Send + Sync {
    /// The op's name in candle's graph and in errors.
    const NAME: &'static str;
    /// The three inputs' names, for errors.
    const INPUTS: [&'static str; 3];

    /// The output and its shape from the inputs' values (contiguous, row major) and shapes.
    fn forward(&self, inputs: [&[f32]; 3], shapes: [&Shape; 3]) -> Result<(Vec<f32>, Shape)>;

    /// Each input's gradient (as many values as the input) from the output's gradient.
    fn backward(&self, inputs: [&[f32]; 3], shapes: [&Shape; 3], grad: &[f32]) -> Result<[Vec<f32>; 3]>;
}

/// Applies `op` to three tensors (made contiguous), with its backward pass in the graph.
pub(crate) fn apply<T: F32Op3 + 'static>(op: T, a: &Tensor, b: &Tensor, c: &Tensor) -> Result<Tensor> {
    Ok(a.contiguous()?.apply_op3_arc(&b.contiguous()?, &c.contiguous()?, Arc::new(Box::new(Adapter(op))))?)
}

struct Adapter<T>(T);

fn candle_error(e: crate::Error) -> candle_core::Error {
    candle_core::Error::Msg(e.to_string())
}

impl<T: F32Op3> CustomOp3 for Adapter<T> {
    fn name(&self) -> &'static str {
        T::NAME
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let [n1, n2, n3] = T::INPUTS;
        let inputs = [
            storage::f32s(s1, l1, T::NAME, n1)?,
            storage::f32s(s2, l2, T::NAME, n2)?,
            storage::f32s(s3, l3, T::NAME, n3)?,
        ];
        let (y, shape) = self.0.forward(inputs, [l1.shape(), l2.shape(), l3.shape()]).map_err(candle_error)?;
        Ok((CpuStorage::F32(y), shape))
    }

    fn bwd(
        &self,
        a: &Tensor,
        b: &Tensor,
        c: &Tensor,
        _out: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        // the inputs and the gradient are read in place (a contiguous tensor's contiguous() is a
        // handle to the same storage), not copied out as candle's to_vec would
        let tensors = [a.contiguous()?, b.contiguous()?, c.contiguous()?, grad.contiguous()?];
        let [sa, sb, sc, sg] = tensors.each_ref().map(|t| t.storage_and_layout());
        let [n1, n2, n3] = T::INPUTS;
        let (va, vb, vc, g) = (
            storage::cpu_f32s(&sa.0, sa.1, T::NAME, n1)?,
            storage::cpu_f32s(&sb.0, sb.1, T::NAME, n2)?,
            storage::cpu_f32s(&sc.0, sc.1, T::NAME, n3)?,
            storage::cpu_f32s(&sg.0, sg.1, T::NAME, "gradient")?,
        );
        let [da, db, dc] = self.0.backward([va, vb, vc], [a.shape(), b.shape(), c.shape()], g).map_err(candle_error)?;
        let dev = a.device();
        Ok((
            Some(Tensor::from_vec(da, a.shape(), dev)?),
            Some(Tensor::from_vec(db, b.shape(), dev)?),
            Some(Tensor::from_vec(dc, c.shape(), dev)?),
        ))
    }
}
