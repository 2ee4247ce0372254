//! Sizes that come from files and options, checked before anything is allocated for them:
//! against fixed limits far above any real use (so a corrupt count is caught even on a machine
//! with memory to spare), and against the memory this machine has free (so a real but too
//! large job is refused with a message instead of aborting the process).

use crate::{Error, Result};

/// Meta-handles of a model (the paper uses 15).
pub const MAX_HANDLES: usize = 1024;
/// Control points of a shape (the paper uses 50).
pub const MAX_CONTROL_POINTS: usize = 10_000;
/// Surface samples of a shape (the paper uses 2048 or 4096).
pub const MAX_POINTS: usize = 1 << 22;
/// Shapes in one training batch (the paper uses 8 to 32).
pub const MAX_BATCH: usize = 1024;

/// `value` of `what` (an option or metadata name) within 1..=`max`.
pub fn check_count(what: &str, value: usize, max: usize) -> Result<()> {
    if value == 0 || value > max {
        return Err(Error::InvalidArgument(format!("{what} is {value}: it must be between 1 and {max}")));
    }
    Ok(())
}

/// The memory the kernel says can be allocated without swapping (MemAvailable), in bytes; None
/// where /proc/meminfo does not say (not Linux).
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// Refuses `needed` bytes when more than `available`: "{what} needs about 24 GB; this machine
/// has 23 GB free; {advice}".
pub fn check_memory(what: &str, needed: u64, available: Option<u64>, advice: &str) -> Result<()> {
    match available {
        Some(free) if needed > free => Err(Error::OutOfMemory(format!(
            "{what} needs about {}; this machine has {} free; {advice}",
            human(needed),
            human(free)
        ))),
        _ => Ok(()),
    }
}

/// `check_memory` against this machine's free memory.
pub fn check_free_memory(what: &str, needed: u64, advice: &str) -> Result<()> {
    check_memory(what, needed, available_memory(), advice)
}

/// Bytes for people: "24 GB", "3.5 GB", "640 MB" (decimal units, as `free -h --si`).
pub fn human(bytes: u64) -> String {
    let gb = bytes as f64 / 1e9;
    if gb >= 10.0 {
        format!("{gb:.0} GB")
    } else if gb >= 1.0 {
        format!("{gb:.1} GB")
    } else {
        format!("{:.0} MB", (bytes as f64 / 1e6).max(1.0))
    }
}

/// A zeroed vector of `n` elements, or an error naming `what` where the allocator refuses (a
/// backstop under the estimates: a refused allocation would otherwise abort the process).
pub fn zeroed<T: Clone + Default>(what: &str, n: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        Error::OutOfMemory(format!(
            "{what} needs {}, which this machine cannot allocate",
            human((n as u64).saturating_mul(std::mem::size_of::<T>() as u64))
        ))
    })?;
    v.resize(n, T::default());
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts() {
        assert!(check_count("--points", 4096, MAX_POINTS).is_ok());
        assert_eq!(
            check_count("--points", 1_000_000_000, MAX_POINTS).unwrap_err().to_string(),
            "invalid argument: --points is 1000000000: it must be between 1 and 4194304"
        );
        assert!(check_count("handles", 0, MAX_HANDLES).is_err());
    }

    #[test]
    fn memory() {
        let gb = 1_000_000_000;
        assert!(check_memory("x", 2 * gb, Some(3 * gb), "").is_ok());
        assert!(check_memory("x", 2 * gb, None, "").is_ok());
        let e = check_memory("--resolution 128", 24 * gb, Some(23 * gb), "use 64 or less").unwrap_err();
        assert!(matches!(e, Error::OutOfMemory(_)));
        assert_eq!(e.to_string(), "--resolution 128 needs about 24 GB; this machine has 23 GB free; use 64 or less");
        assert_eq!(human(3_500_000_000), "3.5 GB");
        assert_eq!(human(640_000_000), "640 MB");
        let free = available_memory().expect("Linux has /proc/meminfo");
        assert!(free > 0);
        assert!(matches!(zeroed::<f64>("a test", usize::MAX / 8), Err(Error::OutOfMemory(_))));
        assert_eq!(zeroed::<f64>("a test", 3).unwrap(), vec![0.0; 3]);
    }
}
