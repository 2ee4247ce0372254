//! The hand-written loops of the ops, compiled a second time for AVX2 and picked when the CPU
//! has it. The crate is built for baseline x86-64, whose SSE2 registers hold 4 floats; AVX2's
//! hold 8. Only the register width changes: FMA is not enabled and Rust never reorders float
//! operations, so both versions do the same IEEE operations in the same order and give the same
//! bits (a training run does not depend on which one ran).

/// Runs `f` inlined into a function compiled with AVX2 when the CPU has it, else as it is.
/// Call it inside each parallel task (closures passed to rayon are separate functions).
#[inline(always)]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            #[target_feature(enable = "avx2")]
            fn avx2<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { avx2(f) };
        }
    }
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wide_version_gives_the_bits_of_the_plain_one() {
        // a loop of the ops' kind: per-column f64 sums of f32 products, and a ReLU'd affine map
        let (rows, c) = (37, 19);
        let x: Vec<f32> = (0..rows * c).map(|i| ((i * 7919 % 1000) as f32 - 500.0) * 1e-3).collect();
        let s: Vec<f32> = (0..c).map(|j| 1.0 + j as f32 * 0.1).collect();
        let kernel = || {
            let mut sums = vec![0.0f64; c];
            let mut y = vec![0.0f32; rows * c];
            for (yr, xr) in y.chunks_exact_mut(c).zip(x.chunks_exact(c)) {
                for j in 0..c {
                    yr[j] = (xr[j] * s[j] + 0.25).max(0.0);
                    sums[j] += (xr[j] * yr[j]) as f64;
                }
            }
            (sums, y)
        };
        let (plain, wide) = (kernel(), wide(kernel));
        assert_eq!(
            plain.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            wide.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(
            plain.1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            wide.1.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
