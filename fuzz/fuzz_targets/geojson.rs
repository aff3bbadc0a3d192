//! Fuzz target: `parse_buildings` (GeoJSON footprints) on arbitrary text.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = octree_sources::city::parse_buildings(&String::from_utf8_lossy(data), "fuzz.geojson");
});
