//! Fuzz target: `read_levitus` (netCDF-3 through our header check and the
//! netcdf3 crate) on arbitrary bytes, written to a per-process file first
//! (the reader takes a path).

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = std::env::temp_dir().join(format!("octant-fuzz-{}.nc", std::process::id()));
    if std::fs::write(&p, data).is_ok() {
        let _ = octree_sources::levitus::read_levitus(&p, &octree_sources::levitus::SEA_OF_JAPAN);
    }
});
