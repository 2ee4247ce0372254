#![no_main]
//! Every surface format in one target: the first byte picks the format (an index into
//! `Format::ALL`), the rest is read as a file of it, then whatever reads is prepared. Neither
//! may panic. A new format in `Format::ALL` is fuzzed without touching this file.

use libfuzzer_sys::fuzz_target;
use metahandles::mesh::{prepare, read_bytes, Format};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else { return };
    let format = Format::ALL[pick as usize % Format::ALL.len()];
    if let Ok(raw) = read_bytes(bytes, format) {
        let _ = prepare(&raw);
    }
});
