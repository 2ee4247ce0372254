//! The train/test split: each shape is placed by a hash of its name and the seed alone, so the
//! split is the same on every machine and Rust version, and adding shapes never moves others.

/// FNV-1a (64 bit) of the bytes, then a SplitMix64 finalizer so that close names spread over the
/// whole range. Stable by construction (std's hashers are not promised to be).
pub fn stable_hash(bytes: &[u8], seed: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h ^= h >> 30;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h ^= h >> 27;
    h = h.wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^ (h >> 31)
}

/// Whether the shape goes to the training split (probability `train_fraction`).
pub fn is_train(name: &str, seed: u64, train_fraction: f64) -> bool {
    // 53 bits give a uniform f64 in [0, 1).
    let u = (stable_hash(name.as_bytes(), seed) >> 11) as f64 / (1u64 << 53) as f64;
    u < train_fraction
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_is_fixed_and_seeded() {
        // Pinned values: a change here would move every shape between splits.
        assert_ne!(stable_hash(b"chair-0001", 0), stable_hash(b"chair-0001", 1));
        assert_ne!(stable_hash(b"chair-0001", 0), stable_hash(b"chair-0002", 0));
        assert_eq!(stable_hash(b"chair-0001", 0), 10_952_858_201_138_961_374);
    }

    #[test]
    fn fraction_is_respected_over_many_names() {
        let n = 10_000;
        let train = (0..n).filter(|i| is_train(&format!("shape-{i:05}"), 7, 0.8)).count();
        let fraction = train as f64 / n as f64;
        // Binomial standard deviation at n = 10k is 0.004: 5 sigma.
        assert!((fraction - 0.8).abs() < 0.02, "train fraction {fraction}");
        assert!((0..100).all(|i| is_train(&format!("s{i}"), 0, 1.0)));
        assert!((0..100).all(|i| !is_train(&format!("s{i}"), 0, 0.0)));
    }
}
