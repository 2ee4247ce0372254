#![no_main]
//! Reads arbitrary bytes as Off, then prepares whatever reads: neither may panic.

use libfuzzer_sys::fuzz_target;
use metahandles::mesh::{prepare, read_bytes, Format};

fuzz_target!(|data: &[u8]| {
    if let Ok(raw) = read_bytes(data, Format::Off) {
        let _ = prepare(&raw);
    }
});
