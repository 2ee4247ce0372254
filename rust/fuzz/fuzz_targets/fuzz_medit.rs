#![no_main]
//! Reads arbitrary bytes as a MEDIT tet mesh, then prepares its tetrahedra's faces as a surface
//! (indices, welding, degenerate faces): neither may panic.

use libfuzzer_sys::fuzz_target;
use metahandles::mesh::{prepare, read_medit_bytes, RawMesh};

fuzz_target!(|data: &[u8]| {
    if let Ok(tets) = read_medit_bytes(data) {
        let polygons = tets
            .tets
            .iter()
            .flat_map(|&[a, b, c, d]| [vec![a, b, c], vec![a, c, d], vec![a, d, b], vec![b, d, c]])
            .collect();
        let _ = prepare(&RawMesh { positions: tets.vertices, polygons });
    }
});
