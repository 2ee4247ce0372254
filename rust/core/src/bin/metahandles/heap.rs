//! Freed memory stays in the process. Each training step allocates its activations and
//! gradients anew (candle makes a tensor per op, 10 to 130 MB each at the paper's sizes) and
//! frees them at the step's end. glibc hands blocks above its mmap threshold (adaptive, at most
//! 32 MB) straight to and from the kernel, so every step faulted in and zeroed the same memory
//! again: 3.3 million page faults in three anchor steps. Raising both thresholds lets freed
//! blocks be reused from the heap (0.6 million faults); the peak resident size grows about 6 %.

pub fn keep_freed_memory() {
    // SAFETY: mallopt only sets allocator parameters; it is called before any thread starts.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}
