//! How every custom op reads and writes candle's CPU storage. The networks' ops work on f32 in
//! place (`f32s`); the losses' ops compute in f64 for f32 and f64 tensors alike (`read`,
//! `write`: f64 lets the tests check gradients by finite differences).

use candle_core::{bail, CpuStorage, DType, Layout, Result, Storage};

/// The values of a contiguous f32 storage, borrowed; `what` names the input in errors.
pub fn f32s<'a>(s: &'a CpuStorage, l: &Layout, op: &str, what: &str) -> Result<&'a [f32]> {
    let CpuStorage::F32(data) = s else { bail!("{op}: {what} must be f32") };
    let Some((a, b)) = l.contiguous_offsets() else { bail!("{op}: {what} must be contiguous") };
    Ok(&data[a..b])
}

/// The values of a contiguous f32 tensor's storage, which must be on the CPU, borrowed.
pub fn cpu_f32s<'a>(s: &'a Storage, l: &Layout, op: &str, what: &str) -> Result<&'a [f32]> {
    match s {
        Storage::Cpu(cpu) => f32s(cpu, l, op, what),
        _ => bail!("{op}: {what} must be on the CPU"),
    }
}

/// The values of a contiguous f32 or f64 storage, as f64.
pub fn read(s: &CpuStorage, l: &Layout, op: &str) -> Result<Vec<f64>> {
    let Some((a, b)) = l.contiguous_offsets() else { bail!("{op}: input must be contiguous") };
    match s {
        CpuStorage::F32(v) => Ok(v[a..b].iter().map(|&x| x as f64).collect()),
        CpuStorage::F64(v) => Ok(v[a..b].to_vec()),
        _ => bail!("{op}: input must be f32 or f64"),
    }
}

/// Storage of the given dtype (f32 or f64) holding `v`.
pub fn write(v: Vec<f64>, dtype: DType) -> CpuStorage {
    match dtype {
        DType::F64 => CpuStorage::F64(v),
        _ => CpuStorage::F32(v.into_iter().map(|x| x as f32).collect()),
    }
}

/// The dtype of a storage the ops accept (read() refuses the others).
pub fn dtype(s: &CpuStorage) -> DType {
    match s {
        CpuStorage::F64(_) => DType::F64,
        _ => DType::F32,
    }
}
