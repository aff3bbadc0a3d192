//! Fuzz target: `Scene::parse` (RON scene files) on arbitrary text. It must
//! never panic; data paths resolve against `fixtures/scenes`.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/scenes/fuzz.ron");
    let _ = octree_scene::Scene::parse(&String::from_utf8_lossy(data), file);
});
