//! Fuzz target: `parse_pdb` (PDB ATOM/HETATM records) on arbitrary text.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = octree_sources::pdb::parse_pdb(&String::from_utf8_lossy(data), "fuzz.pdb");
});
