//! Fuzz target: `decode_nifti` (NIfTI-1 single files) on arbitrary bytes.
//! It must never panic nor allocate what the header claims beyond the bytes.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = octree_sources::nifti::decode_nifti(data, "fuzz.nii");
});
