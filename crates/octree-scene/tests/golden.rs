//! Golden images: the fixture scenes `fixtures/scenes/{default,sphere,box_sphere}.ron`
//! and the file-format scenes `{castle,ct_dicom,ct_enhanced,city_lidar}.ron`
//! (MagicaVoxel, DICOM series and enhanced file, LAZ) rendered at 160x120
//! with full tracing, against `fixtures/golden/`.
//!
//! - hit leaves must equal the reference exactly (`NAME.ids.png`: an RGBA8 PNG
//!   whose four bytes per pixel are the little-endian `u32` leaf index,
//!   `u32::MAX` for a miss);
//! - colours (`NAME.png`, RGB8) may differ by at most [`CHANNEL_TOLERANCE`]
//!   per channel, except on at most [`BAD_PIXEL_FRACTION`] of the pixels.
//!
//! On failure the test writes `NAME-got.png`, `NAME-want.png` and
//! `NAME-diff.png` (channel differences x16; hit-leaf mismatches in magenta)
//! under `target/golden-diff/`. `UPDATE_GOLDEN=1 cargo test -p octree-scene
//! --test golden` rewrites the references; commit them.

use std::path::{Path, PathBuf};

use octree_render::{FullSchedule, MISS, RenderOptions, RenderedFrame, render};
use octree_scene::Scene;

/// Largest accepted difference of one colour channel.
const CHANNEL_TOLERANCE: u8 = 2;
/// Largest accepted fraction of pixels beyond the channel tolerance (0.1%).
const BAD_PIXEL_FRACTION: f64 = 0.001;
const WIDTH: u32 = 160;
const HEIGHT: u32 = 120;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root().join("target"), PathBuf::from)
}

fn render_scene(name: &str, threads: usize) -> RenderedFrame {
    let path = root().join("fixtures/scenes").join(format!("{name}.ron"));
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let tree = scene.build(2, None, &|_| {}).unwrap_or_else(|e| panic!("{e}"));
    let camera = scene.view(&tree).with_size(WIDTH, HEIGHT).unwrap();
    let opts = RenderOptions {
        threads,
        want_depth: false,
        want_ids: true,
        surface: false,
        simd: None,
    };
    render(&tree, &camera, &scene.shading(), &FullSchedule, &opts).unwrap()
}

fn ids_to_rgba(ids: &[u32]) -> Vec<u8> {
    ids.iter().flat_map(|i| i.to_le_bytes()).collect()
}

fn save(path: &Path, w: u32, h: u32, bytes: &[u8], colour: image::ColorType) {
    // Write beside the target and rename, so a reference is never half written.
    let tmp = path.with_extension("png.tmp");
    image::save_buffer_with_format(&tmp, bytes, w, h, colour, image::ImageFormat::Png).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

fn check(name: &str) {
    let got = render_scene(name, 2);
    let ids = got.ids.as_ref().unwrap();
    let dir = root().join("fixtures/golden");
    let png = dir.join(format!("{name}.png"));
    let ids_png = dir.join(format!("{name}.ids.png"));
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(&dir).unwrap();
        save(&png, WIDTH, HEIGHT, &got.rgb, image::ColorType::Rgb8);
        save(&ids_png, WIDTH, HEIGHT, &ids_to_rgba(ids), image::ColorType::Rgba8);
        return;
    }
    let load = |p: &Path| {
        image::open(p).unwrap_or_else(|e| {
            panic!(
                "{}: {e}; run `UPDATE_GOLDEN=1 cargo test -p octree-scene --test golden` to create it",
                p.display()
            )
        })
    };
    let want_rgb = load(&png).to_rgb8().into_raw();
    let want_ids: Vec<u32> = load(&ids_png)
        .to_rgba8()
        .into_raw()
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(want_rgb.len(), got.rgb.len(), "{name}: reference size differs");
    assert_eq!(want_ids.len(), ids.len(), "{name}: reference id size differs");

    let n = ids.len();
    let mut diff = vec![0u8; 3 * n];
    let mut bad = 0usize;
    let mut leaf_mismatch = 0usize;
    let mut worst = 0u8;
    for i in 0..n {
        let mut over = false;
        for k in 0..3 {
            let d = got.rgb[3 * i + k].abs_diff(want_rgb[3 * i + k]);
            worst = worst.max(d);
            over |= d > CHANNEL_TOLERANCE;
            diff[3 * i + k] = d.saturating_mul(16);
        }
        bad += over as usize;
        if ids[i] != want_ids[i] {
            leaf_mismatch += 1;
            diff[3 * i..3 * i + 3].copy_from_slice(&[255, 0, 255]);
        }
    }
    let bad_fraction = bad as f64 / n as f64;
    if leaf_mismatch > 0 || bad_fraction > BAD_PIXEL_FRACTION {
        let out = target_dir().join("golden-diff");
        std::fs::create_dir_all(&out).unwrap();
        save(
            &out.join(format!("{name}-got.png")),
            WIDTH,
            HEIGHT,
            &got.rgb,
            image::ColorType::Rgb8,
        );
        save(
            &out.join(format!("{name}-want.png")),
            WIDTH,
            HEIGHT,
            &want_rgb,
            image::ColorType::Rgb8,
        );
        save(
            &out.join(format!("{name}-diff.png")),
            WIDTH,
            HEIGHT,
            &diff,
            image::ColorType::Rgb8,
        );
        panic!(
            "{name}: {leaf_mismatch} pixels hit another leaf, {bad} pixels ({:.3}%) differ by more than {CHANNEL_TOLERANCE} \
             (worst {worst}); see {}; if the change is intended, rerun with UPDATE_GOLDEN=1 and commit fixtures/golden/",
            100.0 * bad_fraction,
            out.display()
        );
    }
    // A reference must show something: the scenes are framed to be seen.
    assert!(
        want_ids.iter().filter(|&&i| i != MISS).count() > n / 10,
        "{name}: reference shows too little"
    );
}

#[test]
fn golden_default() {
    check("default");
}

#[test]
fn golden_sphere() {
    check("sphere");
}

#[test]
fn golden_box_sphere() {
    check("box_sphere");
}

#[test]
fn golden_castle() {
    check("castle");
}

#[test]
fn golden_ct_dicom() {
    check("ct_dicom");
}

#[test]
fn golden_ct_enhanced() {
    check("ct_enhanced");
}

#[test]
fn golden_city_lidar() {
    check("city_lidar");
}

#[test]
fn same_image_with_1_2_and_4_threads() {
    let a = render_scene("box_sphere", 1);
    for t in [2, 4] {
        let b = render_scene("box_sphere", t);
        assert_eq!(a.rgb, b.rgb, "{t} threads");
        assert_eq!(a.ids, b.ids, "{t} threads");
    }
}
