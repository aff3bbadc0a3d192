//! Black-box tests of the camera flags (`--camera`, `--eye`, `--target`,
//! `--up`, `--fov`), scenes without a camera, `Tree(..)` sources and
//! turntables (`--orbit`).

use std::path::{Path, PathBuf};

mod common;
use common::{BOX_SCENE, fails, ok};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("cam", name)
}

fn png(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn setup(name: &str) -> PathBuf {
    let d = temp_dir(name);
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    ok(&d, &["build", "box.ron", "-o", "box.oct"]);
    d
}

#[test]
fn camera_flags_and_files_give_the_same_view() {
    let d = setup("flags");
    ok(&d, &["render", "box.ron", "-o", "scene.png"]);
    // The scene's own camera, given by flags, gives its image byte for byte.
    ok(
        &d,
        &[
            "render",
            "box.ron",
            "-o",
            "flags.png",
            "--eye",
            "2.5,2,3",
            "--target",
            "0.5,0.5,0.5",
            "--fov",
            "40",
        ],
    );
    assert_eq!(png(&d, "scene.png"), png(&d, "flags.png"));
    // Another view differs; the same view from a file and from flags agree, for a scene and for a tree.
    std::fs::write(
        d.join("side.ron"),
        "// a camera file\nCamera(eye: (-2.0, 0.7, 0.4), target: (0.5, 0.45, 0.5), up: (0, 1, 0), fov_y: 35)\n",
    )
    .unwrap();
    for input in ["box.ron", "box.oct"] {
        ok(&d, &["render", input, "-o", "file.png", "--camera", "side.ron"]);
        ok(
            &d,
            &[
                "render",
                input,
                "-o",
                "side.png",
                "--eye=-2,0.7,0.4",
                "--target",
                "0.5,0.45,0.5",
                "--fov",
                "35",
                "--width",
                if input == "box.ron" { "64" } else { "800" },
                "--height",
                if input == "box.ron" { "48" } else { "600" },
            ],
        );
        assert_eq!(png(&d, "file.png"), png(&d, "side.png"), "{input}");
        assert_ne!(png(&d, "file.png"), png(&d, "scene.png"), "{input}");
    }
    // A flag changes one field of the file's camera.
    ok(
        &d,
        &[
            "render", "box.ron", "-o", "wide.png", "--camera", "side.ron", "--fov", "60",
        ],
    );
    assert_ne!(png(&d, "wide.png"), png(&d, "file.png"));
}

#[test]
fn bad_cameras_name_the_flag_or_file_and_field() {
    let d = setup("bad");
    let r = |extra: &[&str], needles: &[&str]| {
        let mut args = vec!["render", "box.ron", "-o", "x.png"];
        args.extend_from_slice(extra);
        fails(&d, &args, needles);
        assert!(!d.join("x.png").exists());
    };
    r(&["--eye", "nan,0,0"], &["--eye", "finite"]);
    r(&["--target", "0,inf,0"], &["--target", "finite"]);
    r(&["--eye", "1,2"], &["--eye", "three numbers"]);
    r(&["--up", "0,1,x"], &["--up", "not a number"]);
    r(&["--eye", "0.5,0.5,0.5"], &["--eye 0.5,0.5,0.5", "coincide"]);
    r(&["--up", "-2,-1.5,-2.5"], &["--up", "parallel"]);
    r(&["--up", "0,0,0"], &["--up", "zero length"]);
    for fov in ["0", "180", "nan", "-5"] {
        r(&["--fov", fov], &["--fov"]);
    }
    r(&["--camera", "missing.ron"], &["--camera", "missing.ron"]);
    std::fs::write(
        d.join("c1.ron"),
        "Camera(eye: (1, 2, 3), target: (0, 0, 0), fov_y: \"wide\")",
    )
    .unwrap();
    r(&["--camera", "c1.ron"], &["c1.ron:1:", "fov_y"]);
    std::fs::write(d.join("c2.ron"), "Camera(eye: (1, 2, NaN), target: (0, 0, 0))").unwrap();
    r(&["--camera", "c2.ron"], &["c2.ron", "eye", "finite"]);
    std::fs::write(d.join("c3.ron"), "Camera(eye: (1, 2, 3), target: (1, 2, 3))").unwrap();
    r(&["--camera", "c3.ron"], &["--camera c3.ron", "coincide"]);
    std::fs::write(d.join("c4.ron"), "Camera(eye: (1, 2, 3), taget: (1, 2, 3))").unwrap();
    r(&["--camera", "c4.ron"], &["c4.ron", "taget"]);
}

#[test]
fn scenes_without_camera_and_tree_sources() {
    let d = setup("tree");
    // A Tree source with the box scene's camera renders the box scene's image, without building.
    std::fs::write(
        d.join("tree.ron"),
        "Scene(source: Tree((path: \"box.oct\")), \
         camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5), fov_y: 40), image: (width: 64, height: 48))",
    )
    .unwrap();
    ok(&d, &["render", "box.ron", "-o", "scene.png"]);
    let out = ok(&d, &["render", "tree.ron", "-o", "tree.png", "--json"]);
    assert_eq!(png(&d, "scene.png"), png(&d, "tree.png"));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["build_seconds"].as_f64().unwrap() < 5.0, "{out}");
    // Without a camera the scene box is framed: the same view as a bare .oct gets.
    std::fs::write(d.join("framed.ron"), "Scene(source: Tree((path: \"box.oct\")))").unwrap();
    ok(&d, &["render", "framed.ron", "-o", "framed.png"]);
    ok(&d, &["render", "box.oct", "-o", "oct.png"]);
    let (a, b) = (image_of(&d, "framed.png"), image_of(&d, "oct.png"));
    assert_eq!(a.dimensions(), b.dimensions());
    // Same view and tree; only the lights may differ (a scene's defaults against a bare tree's):
    // the hit/miss silhouettes agree.
    let bg_a = *a.get_pixel(0, 0);
    let bg_b = *b.get_pixel(0, 0);
    let mut hits = 0;
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        assert_eq!(*pa == bg_a, *pb == bg_b);
        hits += usize::from(*pa != bg_a);
    }
    assert!(hits > 800 * 600 / 20, "the framed box covers {hits} pixels");
    // A Tree source in a union, a clip box, a missing file: errors naming the field.
    std::fs::write(d.join("u.ron"), "Scene(source: Union([Tree((path: \"box.oct\"))]))").unwrap();
    fails(&d, &["render", "u.ron"], &["u.ron", "source.Union[0].Tree"]);
    std::fs::write(
        d.join("c.ron"),
        "Scene(source: Tree((path: \"box.oct\")), clip: Some((min: (0, 0, 0), max: (1, 1, 1))))",
    )
    .unwrap();
    fails(&d, &["render", "c.ron"], &["c.ron", "clip"]);
    std::fs::write(d.join("m.ron"), "Scene(source: Tree((path: \"nothing.oct\")))").unwrap();
    fails(&d, &["render", "m.ron"], &["m.ron", "source.Tree.path", "nothing.oct"]);
    std::fs::write(d.join("bad.oct"), b"OCTANT but not really").unwrap();
    std::fs::write(d.join("b.ron"), "Scene(source: Tree((path: \"bad.oct\")))").unwrap();
    fails(
        &d,
        &["render", "b.ron", "-o", "b.png"],
        &["b.ron", "source.Tree.path", "bad.oct"],
    );
    assert!(!d.join("b.png").exists());
}

fn image_of(dir: &Path, name: &str) -> image::RgbImage {
    image::open(dir.join(name)).unwrap().to_rgb8()
}

#[test]
fn orbit_writes_numbered_frames_around_the_target() {
    let d = setup("orbit");
    let out = ok(
        &d,
        &["render", "box.ron", "-o", "turn.png", "--orbit", "4", "--threads", "1"],
    );
    assert!(out.contains("4 frames") && out.contains("ms per frame"), "{out}");
    // Frame 0 is the camera itself; frame 2 is the view from the opposite side.
    ok(&d, &["render", "box.ron", "-o", "scene.png"]);
    assert_eq!(png(&d, "turn-000.png"), png(&d, "scene.png"));
    ok(
        &d,
        &[
            "render",
            "box.ron",
            "-o",
            "back.png",
            "--eye",
            "-1.5,2,-2",
            "--threads",
            "1",
        ],
    );
    let (a, b) = (image_of(&d, "turn-002.png"), image_of(&d, "back.png"));
    // 180 degrees about (0, 1, 0) through (0.5, 0.5, 0.5) takes (2.5, 2, 3) to (-1.5, 2, -2), up to rounding
    // in the rotation: allow a few pixels along edges.
    let differ = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ <= 10, "{differ} pixels differ");
    assert_ne!(png(&d, "turn-001.png"), png(&d, "turn-003.png"));
    assert!(!d.join("turn-004.png").exists());
    let json = ok(&d, &["render", "box.ron", "-o", "j.png", "--orbit", "2", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["frames"], 2);
    assert_eq!(v["render_seconds"].as_array().unwrap().len(), 2);
    assert_eq!(v["outputs"][1], "j-001.png");
    fails(
        &d,
        &["render", "box.ron", "--orbit", "3", "--verify"],
        &["--orbit", "--verify"],
    );
    fails(
        &d,
        &["render", "box.ron", "--orbit", "3", "--depth-out", "d.raw"],
        &["--depth-out"],
    );
}

#[test]
fn framed_views_keep_the_box_off_the_image_edges_at_any_aspect() {
    let d = setup("aspect");
    std::fs::write(d.join("framed.ron"), "Scene(source: Tree((path: \"box.oct\")))").unwrap();
    for input in ["box.oct", "framed.ron"] {
        for (w, h) in [("200", "60"), ("60", "200"), ("80", "80")] {
            ok(&d, &["render", input, "-o", "a.png", "--width", w, "--height", h]);
            let img = image_of(&d, "a.png");
            let bg = *img.get_pixel(0, 0);
            let (iw, ih) = img.dimensions();
            let edge = (0..iw)
                .flat_map(|x| [(x, 0), (x, ih - 1)])
                .chain((0..ih).flat_map(|y| [(0, y), (iw - 1, y)]));
            for (x, y) in edge {
                assert_eq!(
                    *img.get_pixel(x, y),
                    bg,
                    "{input} {w}x{h}: the box reaches the edge at ({x}, {y})"
                );
            }
            let hits = img.pixels().filter(|p| **p != bg).count();
            assert!(
                hits * 10 > (iw * ih) as usize / 10,
                "{input} {w}x{h}: only {hits} pixels show the box"
            );
        }
    }
}
