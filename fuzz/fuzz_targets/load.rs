//! Fuzz target: `Tree::from_bytes` on arbitrary bytes, and on two repaired
//! copies of them (see `octree_fuzz`). It must never panic, and any tree it
//! accepts must survive `to_bytes` and a reload unchanged.

#![no_main]

use libfuzzer_sys::fuzz_target;
use octree_core::Tree;

fuzz_target!(|data: &[u8]| {
    load(data);
    if let Some(b) = octree_fuzz::reseal(data) {
        load(&b);
    }
    if let Some(b) = octree_fuzz::recompress(data) {
        load(&b);
    }
});

fn load(bytes: &[u8]) {
    if let Ok(tree) = Tree::from_bytes(bytes) {
        let written = tree.to_bytes();
        let back = Tree::from_bytes(&written).expect("bytes from to_bytes load");
        assert!(back == tree, "a loaded tree changed through to_bytes and back");
        assert!(back.to_bytes() == written, "to_bytes is not deterministic");
    }
}
