//! `octree render --gpu` end to end. With the `gpu` feature (`.ci/run` runs
//! `cargo test -p octree-cli --features gpu` on Mesa's lavapipe): the surfel
//! frame is written and verified against full tracing. Without it: the flag
//! is a clear error.

use std::path::{Path, PathBuf};
#[cfg(feature = "gpu")]
use std::process::Command;

mod common;
#[cfg(feature = "gpu")]
use common::BIN;
use common::octree;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("gpu", name)
}

fn scene() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/scenes/sphere.ron")
        .display()
        .to_string()
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_cubes_verify_against_full_tracing() {
    let d = temp_dir("verify");
    let sc = scene();
    let o = octree(
        &d,
        &[
            "render", &sc, "--gpu", "--verify", "--json", "--id-out", "ids.bin", "-o", "g.png",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frame"]["schedule"], "gpu-cube");
    let pixels = v["verify"]["pixels"].as_u64().unwrap();
    let leaf = v["verify"]["leaf_mismatches"].as_u64().unwrap();
    assert_eq!(pixels, 160 * 120);
    assert!(leaf * 200 < pixels, "{leaf} of {pixels} pixels hit another leaf");
    assert!(v["frame"]["hits"].as_u64().unwrap() > pixels / 10);
    assert!(std::fs::metadata(d.join("g.png")).unwrap().len() > 0);
    assert_eq!(std::fs::metadata(d.join("ids.bin")).unwrap().len(), 4 * pixels);
    assert!(err.contains("surfels"), "the upload line: {err}");
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_flag_combinations_are_errors() {
    let d = temp_dir("flags");
    let sc = scene();
    for (args, needle) in [
        (vec!["--gpu", "--direct"], "--gpu and --direct"),
        (vec!["--gpu", "--schedule", "exact"], "--gpu and --schedule exact"),
        (vec!["--surfel", "disc"], "--surfel disc: only --gpu"),
    ] {
        let mut a = vec!["render", sc.as_str()];
        a.extend(args);
        let o = octree(&d, &a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{a:?}: {err}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_without_an_adapter_is_a_clear_error() {
    let d = temp_dir("noadapter");
    // The Vulkan loader finds no driver when pointed at none.
    let o = Command::new(BIN)
        .args(["render", &scene(), "--gpu", "-o", "g.png"])
        .env("VK_ICD_FILENAMES", d.join("none.json"))
        .env("VK_DRIVER_FILES", d.join("none.json"))
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("no GPU adapter"), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "the hint: {err}");
    assert!(!d.join("g.png").exists(), "nothing written");
}

#[cfg(not(feature = "gpu"))]
#[test]
fn gpu_without_the_feature_says_how_to_get_it() {
    let d = temp_dir("nofeature");
    let o = octree(&d, &["render", &scene(), "--gpu", "-o", "g.png"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--features gpu"), "{err}");
    assert!(!d.join("g.png").exists(), "nothing written");
}
