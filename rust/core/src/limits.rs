//! Sizes that come from files and options, checked before anything is allocated for them:
//! against fixed limits far above any real use (so a corrupt count is caught even on a machine
//! with memory to spare), and against the memory this process can still get (so a real but too
//! large job is refused with a message instead of aborting the process): the machine's free
//! memory, or less where the process has a limit of its own (`ulimit -v`, a cgroup's
//! memory.max, as containers and job schedulers set).

use crate::{Error, Result};
use std::path::Path;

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

/// The memory this process can still allocate, in bytes: the least of what the kernel says can
/// be allocated without swapping (MemAvailable) and what the process's own limits leave. None
/// where none of them can be read (not Linux).
pub fn available_memory() -> Option<u64> {
    [machine_free(), limit_left()].into_iter().flatten().min()
}

/// MemAvailable of /proc/meminfo.
fn machine_free() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// What the process's own limits leave it: its address-space limit (RLIMIT_AS, `ulimit -v`)
/// less the address space it uses, and its cgroup's memory.max (and its parents') less their
/// memory.current. None when it has neither.
fn limit_left() -> Option<u64> {
    [address_space_left(), cgroup_left()].into_iter().flatten().min()
}

fn address_space_left() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let soft: u64 =
        limits.lines().find(|l| l.starts_with("Max address space"))?.split_whitespace().nth(3)?.parse().ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let used_kib: u64 = status.lines().find(|l| l.starts_with("VmSize:"))?.split_whitespace().nth(1)?.parse().ok()?;
    Some(soft.saturating_sub(used_kib.saturating_mul(1024)))
}

/// The least limit - usage over this process's memory cgroup and its ancestors: memory.max -
/// memory.current under cgroup v2, memory.limit_in_bytes - memory.usage_in_bytes under v1.
fn cgroup_left() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let v1 = text.lines().find_map(|l| l.split_once(":memory:").map(|(_, path)| path));
    let (root, path, files) = match v1 {
        Some(path) => ("/sys/fs/cgroup/memory", path, ["memory.limit_in_bytes", "memory.usage_in_bytes"]),
        None => ("/sys/fs/cgroup", text.lines().find_map(|l| l.strip_prefix("0::"))?, ["memory.max", "memory.current"]),
    };
    let root = Path::new(root);
    let mut folder = root.join(path.trim_start_matches('/'));
    let mut least: Option<u64> = None;
    loop {
        let read = |name: &str| std::fs::read_to_string(folder.join(name)).ok()?.trim().parse::<u64>().ok();
        // "max" (no limit) does not parse; v1's "no limit" is a number near 2^63.
        if let (Some(max), Some(current)) = (read(files[0]), read(files[1])) {
            let left = max.saturating_sub(current);
            least = Some(least.map_or(left, |l| l.min(left)));
        }
        if folder == root || !folder.pop() {
            return least;
        }
    }
}

/// "this machine has 23 GB free", or where a limit of the process's own leaves it less, "this
/// process's memory limit leaves it 2.1 GB" (the limit, not the machine, is what to change).
pub fn free_phrase(free: u64) -> String {
    match limit_left() {
        Some(left) if machine_free().is_none_or(|m| left < m) => {
            format!("this process's memory limit (ulimit -v or its cgroup) leaves it {}", human(free))
        }
        _ => format!("this machine has {} free", human(free)),
    }
}

/// Refuses `needed` bytes when more than `available`: "{what} needs about 24 GB; this machine
/// has 23 GB free; {advice}".
pub fn check_memory(what: &str, needed: u64, available: Option<u64>, advice: &str) -> Result<()> {
    match available {
        Some(free) if needed > free => {
            Err(Error::OutOfMemory(format!("{what} needs about {}; {}; {advice}", human(needed), free_phrase(free))))
        }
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
