#![no_main]
//! Reads arbitrary bytes as Stl, then prepares whatever reads: neither may panic.

use libfuzzer_sys::fuzz_target;
use metahandles::mesh::{prepare, read_bytes, Format};

fuzz_target!(|data: &[u8]| {
    if let Ok(raw) = read_bytes(data, Format::Stl) {
        let _ = prepare(&raw);
    }
});
