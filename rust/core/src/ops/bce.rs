//! Binary cross-entropy on logits, mean over all elements: the authors' BCELoss on the
//! discriminator's sigmoid, without its log clamp at -100 and stable for any logit:
//! per element softplus(x) - x t = max(x, 0) - x t + ln(1 + e^-|x|), gradient sigmoid(x) - t.

use super::storage as cpu;
use crate::geometry::sigmoid;
use crate::{Error, Result};
use candle_core::{CpuStorage, CustomOp2, Layout, Shape, Tensor};

struct Bce;

impl CustomOp2 for Bce {
    fn name(&self) -> &'static str {
        "metahandles-bce-with-logits"
    }

    fn cpu_fwd(
        &self,
        logits: &CpuStorage,
        logits_layout: &Layout,
        targets: &CpuStorage,
        targets_layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = cpu::read(logits, logits_layout, self.name())?;
        let t = cpu::read(targets, targets_layout, self.name())?;
        let y = x.iter().zip(&t).map(|(&x, &t)| x.max(0.0) - x * t + (-x.abs()).exp().ln_1p()).collect();
        Ok((cpu::write(y, cpu::dtype(logits)), logits_layout.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        t: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let f64s = |a: &Tensor| a.contiguous()?.to_dtype(candle_core::DType::F64)?.flatten_all()?.to_vec1::<f64>();
        let (xs, ts, gs) = (f64s(x)?, f64s(t)?, f64s(grad)?);
        let dx: Vec<f64> = xs.iter().zip(&ts).zip(&gs).map(|((&x, &t), &g)| g * (sigmoid(x) - t)).collect();
        let dt: Vec<f64> = xs.iter().zip(&gs).map(|(&x, &g)| -g * x).collect();
        let back =
            |v: Vec<f64>, like: &Tensor| Tensor::from_vec(v, like.shape(), like.device())?.to_dtype(like.dtype());
        Ok((Some(back(dx, x)?), Some(back(dt, t)?)))
    }
}

/// mean of -[t ln sigmoid(x) + (1 - t) ln(1 - sigmoid(x))] over logits and targets of one shape.
pub fn bce_with_logits(logits: &Tensor, targets: &Tensor) -> Result<Tensor> {
    if logits.dims() != targets.dims() || logits.elem_count() == 0 {
        return Err(Error::InvalidArgument(format!(
            "bce: logits {:?} and targets {:?} must have one non-empty shape",
            logits.dims(),
            targets.dims()
        )));
    }
    let targets = targets.to_dtype(logits.dtype())?;
    Ok(logits.contiguous()?.apply_op2(&targets.contiguous()?, Bce)?.mean_all()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{finite_difference_check, noise};
    use candle_core::{DType, Device, Var};

    #[test]
    fn values_by_hand_and_extreme_logits() {
        let x = Tensor::new(&[0.0f64, 2.0f64.ln(), -1000.0, 1000.0], &Device::Cpu).unwrap();
        let t = Tensor::new(&[1.0f64, 0.0, 0.0, 0.0], &Device::Cpu).unwrap();
        // ln 2; sigmoid(ln 2) = 2/3, -ln(1/3) = ln 3; ~0; 1000
        let per: Vec<f64> = (0..4)
            .map(|i| {
                bce_with_logits(&x.narrow(0, i, 1).unwrap(), &t.narrow(0, i, 1).unwrap())
                    .unwrap()
                    .to_scalar::<f64>()
                    .unwrap()
            })
            .collect();
        let e = [2f64.ln(), 3f64.ln(), 0.0, 1000.0];
        for (a, b) in per.iter().zip(e) {
            assert!((a - b).abs() < 1e-12, "{per:?}");
        }
        let mean = bce_with_logits(&x, &t).unwrap().to_scalar::<f64>().unwrap();
        assert!((mean - e.iter().sum::<f64>() / 4.0).abs() < 1e-12);
        // f32 stays finite where log(sigmoid) would give -inf
        let x = Tensor::new(&[-200.0f32, 200.0], &Device::Cpu).unwrap();
        let t = Tensor::new(&[1.0f32, 0.0], &Device::Cpu).unwrap();
        assert!((bce_with_logits(&x, &t).unwrap().to_scalar::<f32>().unwrap() - 200.0).abs() < 1e-3);
    }

    #[test]
    fn gradient_is_sigmoid_minus_target_even_at_zero() {
        let x = Var::from_tensor(&Tensor::new(&[0.0f32, 3.0], &Device::Cpu).unwrap()).unwrap();
        let t = Tensor::new(&[0.9f32, 0.05], &Device::Cpu).unwrap();
        let g = bce_with_logits(x.as_tensor(), &t).unwrap().backward().unwrap();
        let g = g.get(x.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        let s3 = 1.0 / (1.0 + (-3.0f32).exp());
        assert!((g[0] - (0.5 - 0.9) / 2.0).abs() < 1e-7 && (g[1] - (s3 - 0.05) / 2.0).abs() < 1e-7, "{g:?}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let x = noise(&[6, 1], 4.0, 21);
        let t = (noise(&[6, 1], 0.5, 22) + 0.5).unwrap();
        finite_difference_check(&[x, t], |v| bce_with_logits(&v[0], &v[1]), 1e-6);
        assert!(bce_with_logits(
            &Tensor::zeros(2, DType::F32, &Device::Cpu).unwrap(),
            &Tensor::zeros(3, DType::F32, &Device::Cpu).unwrap()
        )
        .is_err());
    }
}
