//! Black-box tests of the `octree` binary: every subcommand, the exact
//! `trace` / `export-leaves` formats on a known scene, and bad input (exit
//! status and message checked; never a panic).

use std::path::{Path, PathBuf};

mod common;
use common::{BOX_SCENE, fails, octree, ok, stderr};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("cli", name)
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    std::fs::write(dir.join(name), text).unwrap();
    name.to_string()
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

/// Build the box scene into `box.oct` in `dir`.
fn build_box(dir: &Path) {
    write(dir, "box.ron", BOX_SCENE);
    let out = ok(dir, &["build", "box.ron", "-o", "box.oct"]);
    assert!(out.contains("box.oct") && out.contains("depth 4"), "{out}");
}

#[test]
fn render_without_arguments_writes_the_default_scene() {
    let d = temp_dir("render-default");
    let out = ok(&d, &["render"]);
    assert!(out.contains("default.ron") && out.contains("800x600"), "{out}");
    assert!(is_png(&d.join("octant.png")));
    // No temporary files are left beside the output.
    let names: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn render_scene_with_stats_json_and_buffers() {
    let d = temp_dir("render-json");
    write(&d, "box.ron", BOX_SCENE);
    let out = ok(
        &d,
        &[
            "render",
            "box.ron",
            "-o",
            "b.png",
            "--width",
            "40",
            "--height",
            "30",
            "--threads",
            "2",
            "--json",
            "--depth-out",
            "b.depth",
            "--id-out",
            "b.ids",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let f = &v["frame"];
    assert_eq!(f["width"], 40);
    assert_eq!(f["height"], 30);
    assert_eq!(f["pixels"], 1200);
    assert_eq!(f["rays"], 1200);
    assert_eq!(f["threads"], 2);
    assert!(f["hits"].as_u64().unwrap() > 100, "{f}");
    assert!(f["effective_rays"].as_u64().unwrap() >= f["hits"].as_u64().unwrap());
    assert!(f["us_per_effective_ray"].as_f64().unwrap() > 0.0);
    assert!(is_png(&d.join("b.png")));
    let depth = std::fs::read(d.join("b.depth")).unwrap();
    let ids = std::fs::read(d.join("b.ids")).unwrap();
    assert_eq!((depth.len(), ids.len()), (4 * 1200, 4 * 1200));
    // The centre pixel looks at the box: a finite depth and a real leaf.
    let c = 4 * (15 * 40 + 20);
    let t = f32::from_le_bytes(depth[c..c + 4].try_into().unwrap());
    let id = u32::from_le_bytes(ids[c..c + 4].try_into().unwrap());
    assert!(t.is_finite() && t > 0.0 && id != u32::MAX, "{t} {id}");
    // A corner pixel sees the background.
    assert_eq!(u32::from_le_bytes(ids[0..4].try_into().unwrap()), u32::MAX);
    assert_eq!(f32::from_le_bytes(depth[0..4].try_into().unwrap()), f32::INFINITY);

    let text = ok(&d, &["render", "box.ron", "-o", "b.png", "--stats"]);
    for key in [
        "rays traced",
        "from a fork",
        "fallbacks",
        "effective rays",
        "nodes visited",
        "us per eff. ray",
    ] {
        assert!(text.contains(key), "--stats lacks {key}: {text}");
    }
}

#[test]
fn direct_renderer_with_verify() {
    let d = temp_dir("direct");
    write(&d, "box.ron", BOX_SCENE);
    let out = ok(
        &d,
        &["render", "box.ron", "-o", "d.png", "--direct", "--verify", "--json"],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["frame"]["schedule"], "direct");
    assert!(v["frame"]["leaves_drawn"].as_u64().unwrap() > 0);
    assert_eq!(v["full"]["schedule"], "full");
    let pct = v["verify"]["differing_pct"].as_f64().unwrap();
    assert!(pct < 2.0, "direct and ray casting differ in {pct}% of pixels");
    assert!(is_png(&d.join("d.png")));
    let text = ok(&d, &["render", "box.ron", "-o", "d.png", "--verify"]);
    assert!(text.contains("verify: 0 of 3072 pixels differ"), "{text}");
}

#[test]
fn coherence_schedules_render_and_verify() {
    let d = temp_dir("schedules");
    write(&d, "box.ron", BOX_SCENE);
    for s in ["linear", "area", "exact"] {
        let out = ok(
            &d,
            &[
                "render",
                "box.ron",
                "-o",
                "s.png",
                "--schedule",
                s,
                "--verify",
                "--json",
            ],
        );
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["frame"]["schedule"], s, "{out}");
        // The exact schedule resumes a ray only where the point before its
        // block's clearance lies inside the cube; on this shallow tree the
        // box's voxels reach the cube's faces, so its work shows as blocks
        // proven empty (`culled`) instead.
        let coherent = v["frame"]["fork_restarts"].as_u64().unwrap() + v["frame"]["culled"].as_u64().unwrap();
        assert!(coherent > 0, "{s}: {out}");
        assert!(v["verify"]["differing_pct"].as_f64().unwrap() < 5.0, "{s}: {out}");
        if s == "exact" {
            assert_eq!(v["verify"]["leaf_mismatches"], 0, "{out}");
        }
    }
    let out = ok(
        &d,
        &[
            "render",
            "box.ron",
            "-o",
            "s.png",
            "--schedule",
            "area",
            "--colour-tolerance",
            "8",
            "--stats",
        ],
    );
    assert!(out.contains("area+colour"), "{out}");
}

#[test]
fn build_info_export_and_render_an_oct() {
    let d = temp_dir("oct");
    build_box(&d);
    let info = ok(&d, &["info", "box.oct"]);
    for key in [
        "depth            4",
        "form             shell",
        "boundary voxels",
        "on disk",
        "scale",
    ] {
        assert!(info.contains(key), "info lacks {key}: {info}");
    }
    let v: serde_json::Value = serde_json::from_str(&ok(&d, &["info", "box.oct", "--json"])).unwrap();
    assert_eq!(v["depth"], 4);
    assert_eq!(v["form"], "shell");
    let bytes = std::fs::metadata(d.join("box.oct")).unwrap().len();
    assert_eq!(v["bytes_on_disk"], bytes);
    let scale = v["frame"]["scale"].as_f64().unwrap();
    assert!((scale - 16384.0 / 1.02).abs() < 1e-6, "{scale}");
    assert!((v["frame"]["offset"][0].as_f64().unwrap() + 0.01).abs() < 1e-12);
    let leaves = v["nodes"]["leaves"].as_u64().unwrap();
    assert!(v["nodes"]["boundary_voxel"].as_u64().unwrap() > 0);

    let export = ok(&d, &["export-leaves", "box.oct"]);
    let lines: Vec<&str> = export.lines().collect();
    assert_eq!(lines.len() as u64, leaves);
    for l in &lines {
        let f: Vec<&str> = l.split(' ').collect();
        assert_eq!(f.len(), 5, "{l}");
        let depth: u32 = f[0].parse().unwrap();
        assert!(depth <= 4);
        for c in &f[1..4] {
            assert!(c.parse::<u32>().unwrap() < 1 << depth, "{l}");
        }
        assert!(["boundary-voxel", "boundary-term"].contains(&f[4]), "{l}");
    }
    assert!(lines.contains(&"4 4 4 0 boundary-voxel"));

    let volume = ok(&d, &["build", "box.ron", "-o", "vol.oct", "--form", "volume"]);
    assert!(volume.contains("volume form"), "{volume}");
    let vinfo = ok(&d, &["info", "vol.oct"]);
    assert!(vinfo.contains("as shell (bytes)"), "{vinfo}");

    let out = ok(
        &d,
        &["render", "box.oct", "-o", "o.png", "--width", "32", "--height", "24"],
    );
    assert!(out.contains("32x24"), "{out}");
    assert!(is_png(&d.join("o.png")));
}

#[test]
fn trace_prints_the_exact_format() {
    let d = temp_dir("trace");
    build_box(&d);
    // Straight down +Z at (0.3, 0.3): integer x = y = 0.31 * 16384 / 1.02 =
    // 4979.5 -> cell 4 at depth 4; it enters the scene box (and the leaf
    // (4, 4, 0), which holds the face z = 0) at world z = -0.01, t = 4.99.
    let rays = "# ox oy oz dx dy dz\n\
                0.3 0.3 -5 0 0 1\n\
                \n\
                0.3 5 -5 0 0 1   # passes above the scene box\n\
                0.3 0.3 5 0 0 -1\n";
    write(&d, "rays.txt", rays);
    let out = ok(&d, &["trace", "box.oct", "--rays", "rays.txt"]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "{out}");
    let hit: Vec<&str> = lines[0].split(' ').collect();
    assert_eq!(&hit[..6], &["hit", "4", "4", "4", "0", "boundary-voxel"], "{out}");
    let t: f64 = hit[6].parse().unwrap();
    assert!((t - 4.99).abs() < 1e-6, "{t}");
    assert_eq!(lines[1], "miss");
    let back: Vec<&str> = lines[2].split(' ').collect();
    assert_eq!(&back[..6], &["hit", "4", "4", "4", "15", "boundary-voxel"], "{out}");

    write(&d, "int.txt", "5000 5000 -100 0 0 1\n5000 5000 -100 0 0 -1\n");
    let out = ok(&d, &["trace", "box.oct", "--rays", "int.txt", "--integer-frame"]);
    assert_eq!(out, "hit 4 4 4 0 boundary-voxel 100\nmiss\n");
}

#[test]
fn help_on_every_subcommand() {
    let d = temp_dir("help");
    let top = ok(&d, &["--help"]);
    for sub in ["render", "build", "info", "trace", "export-leaves", "csg"] {
        assert!(top.contains(sub), "{top}");
        let h = ok(&d, &[sub, "--help"]);
        assert!(h.contains("Usage: octree"), "{sub}: {h}");
    }
    assert!(ok(&d, &["trace", "--help"]).contains("hit DEPTH X Y Z KIND T"));
    assert!(ok(&d, &["render", "--help"]).contains("little-endian f32"));
    let csg = ok(&d, &["csg", "--help"]);
    for word in ["union", "intersection", "difference", "xor", "volume", "scene_box"] {
        assert!(csg.contains(word), "csg --help lacks {word}: {csg}");
    }
}

#[test]
fn bad_input_fails_cleanly() {
    let d = temp_dir("bad");
    build_box(&d);
    // Missing files.
    fails(&d, &["render", "nope.ron"], &["nope.ron", "cannot read"]);
    fails(&d, &["info", "nope.oct"], &["nope.oct"]);
    fails(&d, &["export-leaves", "nope.oct"], &["nope.oct"]);
    fails(&d, &["trace", "box.oct", "--rays", "nope.txt"], &["nope.txt"]);
    fails(&d, &["render", "scene.obj"], &["scene.obj", "unknown scene type"]);
    // Corrupt and truncated .oct files.
    write(&d, "junk.oct", "this is not an octree");
    fails(&d, &["info", "junk.oct"], &["junk.oct"]);
    fails(&d, &["render", "junk.oct"], &["junk.oct"]);
    let good = std::fs::read(d.join("box.oct")).unwrap();
    std::fs::write(d.join("short.oct"), &good[..good.len() / 2]).unwrap();
    fails(&d, &["trace", "short.oct", "--rays", "x"], &["short.oct"]);
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    std::fs::write(d.join("flipped.oct"), &flipped).unwrap();
    fails(&d, &["export-leaves", "flipped.oct"], &["flipped.oct"]);
    // Malformed scenes: file, line and field.
    let typo = BOX_SCENE.replace("fov_y: 40", "fov_y: \"wide\"");
    write(&d, "typo.ron", &typo);
    fails(&d, &["render", "typo.ron"], &["typo.ron:4:", "camera.fov_y"]);
    write(&d, "unknown.ron", &BOX_SCENE.replace("depth: 4", "detph: 4"));
    fails(
        &d,
        &["build", "unknown.ron", "-o", "x.oct"],
        &["unknown.ron:3:", "detph"],
    );
    write(
        &d,
        "open.ron",
        "Scene(\n  source: Box((min: (0, 0, 0), max: (1, 1, 1))),\n",
    );
    fails(&d, &["render", "open.ron"], &["open.ron:"]);
    // NaN and zero-length camera vectors, absurd sizes and depths.
    write(
        &d,
        "nan.ron",
        &BOX_SCENE.replace("eye: (2.5, 2.0, 3.0)", "eye: (NaN, 2.0, 3.0)"),
    );
    fails(&d, &["render", "nan.ron"], &["nan.ron", "camera", "eye", "not finite"]);
    write(
        &d,
        "up.ron",
        &BOX_SCENE.replace("fov_y: 40", "fov_y: 40, up: (0, 0, 0)"),
    );
    fails(&d, &["render", "up.ron"], &["up.ron", "camera", "up", "zero length"]);
    write(
        &d,
        "same.ron",
        &BOX_SCENE.replace("target: (0.5, 0.5, 0.5)", "target: (2.5, 2.0, 3.0)"),
    );
    fails(&d, &["render", "same.ron"], &["same.ron", "camera", "coincide"]);
    write(&d, "deep.ron", &BOX_SCENE.replace("depth: 4", "depth: 40"));
    fails(&d, &["build", "deep.ron", "-o", "x.oct"], &["deep.ron", "depth", "40"]);
    write(&d, "w0.ron", &BOX_SCENE.replace("width: 64", "width: 0"));
    fails(&d, &["render", "w0.ron"], &["w0.ron", "image.width"]);
    fails(&d, &["render", "box.ron", "--width", "0"], &["width 0"]);
    fails(&d, &["render", "box.oct", "--height", "40000"], &["height 40000"]);
    fails(
        &d,
        &["render", "box.ron", "--threads", "1", "-o", "no/such/dir/x.png"],
        &["no/such/dir/x.png"],
    );
    // Malformed rays: file, line and field.
    write(&d, "r1.txt", "# ok\n0 0 0 1 0 0\n0 0 zero 1 0 0\n");
    fails(
        &d,
        &["trace", "box.oct", "--rays", "r1.txt"],
        &["r1.txt:3:", "field oz", "zero"],
    );
    write(&d, "r2.txt", "0 0 0 1 0\n");
    fails(
        &d,
        &["trace", "box.oct", "--rays", "r2.txt"],
        &["r2.txt:1:", "6 numbers"],
    );
    write(&d, "r3.txt", "\n\n0 0 0 0 0 0\n");
    fails(
        &d,
        &["trace", "box.oct", "--rays", "r3.txt"],
        &["r3.txt:3:", "dx dy dz", "zero"],
    );
    write(&d, "r4.txt", "0 0 0 inf 0 0\n");
    fails(
        &d,
        &["trace", "box.oct", "--rays", "r4.txt"],
        &["r4.txt:1:", "field dx", "not finite"],
    );
    // Wrong usage is clap's business: status 2 with a usage message.
    let o = octree(&d, &["render", "--schedule", "sideways"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("sideways"));
}

/// A ball in the unit scene box, volume form: with `scene_box` and the
/// default margin the frame is [-0.01, 1.01]^3 whatever the source.
const CSG_BALL: &str = r#"Scene(
    source: Sphere((centre: (0.5, 0.5, 0.5), radius: 0.4, colour: (200, 40, 40))),
    depth: 5,
    form: Volume,
    scene_box: Some((min: (0, 0, 0), max: (1, 1, 1))),
    camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5)),
    image: (width: 32, height: 24),
)
"#;

/// A box over the upper half in x (x = 0.5 is integer 8192: a cell boundary).
fn csg_box() -> String {
    CSG_BALL.replace(
        "Sphere((centre: (0.5, 0.5, 0.5), radius: 0.4, colour: (200, 40, 40)))",
        "Box((min: (0.5, 0.0, 0.0), max: (1.0, 1.0, 1.0), colour: (40, 40, 200)))",
    )
}

/// Leaves of `tree` as (depth, x, kind) from `export-leaves`.
fn leaves_x(dir: &Path, tree: &str) -> Vec<(u32, u32, String)> {
    ok(dir, &["export-leaves", tree])
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(' ').collect();
            (f[0].parse().unwrap(), f[1].parse().unwrap(), f[4].to_string())
        })
        .collect()
}

#[test]
fn csg_combines_volume_trees() {
    let d = temp_dir("csg");
    write(&d, "ball.ron", CSG_BALL);
    write(&d, "box.ron", &csg_box());
    ok(&d, &["build", "ball.ron", "-o", "ball.oct"]);
    ok(&d, &["build", "box.ron", "-o", "box.oct"]);
    let mut leaves = std::collections::HashMap::new();
    for op in ["union", "intersection", "difference", "xor"] {
        let out_name = format!("{op}.oct");
        let out = ok(&d, &["csg", op, "ball.oct", "box.oct", "-o", &out_name]);
        assert!(
            out.contains(&format!("ball.oct {op} box.oct -> {op}.oct")) && out.contains("volume form"),
            "{out}"
        );
        let v: serde_json::Value = serde_json::from_str(&ok(&d, &["info", &out_name, "--json"])).unwrap();
        assert_eq!(v["form"], "volume");
        assert_eq!(v["depth"], 5);
        assert!(v["nodes"]["boundary_voxel"].as_u64().unwrap() > 100, "{op}: {v}");
        leaves.insert(op, leaves_x(&d, &out_name));
    }
    // In cells of 1/32 of the scene box: x = 0.5 is the start of cell 16.
    let x_range = |op: &str| {
        let l = &leaves[op];
        let lo = l.iter().map(|(dep, x, _)| x << (5 - dep)).min().unwrap();
        let hi = l.iter().map(|(dep, x, _)| (x + 1) << (5 - dep)).max().unwrap();
        (lo, hi)
    };
    // The ball covers cells 3..29 in x; the box 16..32 (its face at 1.0 lies in cell 31).
    assert_eq!(x_range("difference").1, 17, "only the cut layer reaches past x = 0.5");
    assert_eq!(x_range("intersection").0, 16);
    assert_eq!(x_range("union"), (3, 32));
    assert_eq!(x_range("xor"), (3, 32));
    // Difference leaves cut surfaces on the ball's side only; the xor keeps the box's far half.
    assert!(
        leaves["difference"]
            .iter()
            .any(|(dep, x, k)| *dep == 5 && *x == 16 && k == "boundary-voxel")
    );

    // A shell result renders; JSON output.
    let out = ok(
        &d,
        &[
            "csg",
            "difference",
            "ball.oct",
            "box.oct",
            "-o",
            "cut.oct",
            "--form",
            "shell",
            "--json",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(v["op"], "difference");
    assert_eq!(v["form"], "shell");
    assert_eq!(v["bytes_on_disk"], std::fs::metadata(d.join("cut.oct")).unwrap().len());
    ok(
        &d,
        &["render", "cut.oct", "-o", "cut.png", "--width", "32", "--height", "24"],
    );
    assert!(is_png(&d.join("cut.png")));
    // A scene with a Csg source builds the same tree as the command.
    let csg_scene = CSG_BALL.replace(
        "Sphere((centre: (0.5, 0.5, 0.5), radius: 0.4, colour: (200, 40, 40)))",
        "Csg((op: Difference, a: Sphere((centre: (0.5, 0.5, 0.5), radius: 0.4, colour: (200, 40, 40))), \
         b: Box((min: (0.5, 0.0, 0.0), max: (1.0, 1.0, 1.0), colour: (40, 40, 200)))))",
    );
    write(&d, "cut.ron", &csg_scene);
    ok(&d, &["build", "cut.ron", "-o", "scene_cut.oct"]);
    assert_eq!(leaves_x(&d, "scene_cut.oct"), leaves["difference"]);
    // No temporary files are left.
    assert!(
        std::fs::read_dir(&d)
            .unwrap()
            .all(|e| !e.unwrap().file_name().to_string_lossy().contains("tmp")),
    );
}

#[test]
fn csg_bad_input_fails_cleanly() {
    let d = temp_dir("csg-bad");
    write(&d, "ball.ron", CSG_BALL);
    ok(&d, &["build", "ball.ron", "-o", "ball.oct"]);
    ok(&d, &["build", "ball.ron", "-o", "shell.oct", "--form", "shell"]);
    // A shell operand, named, with the way out.
    fails(
        &d,
        &["csg", "union", "ball.oct", "shell.oct", "-o", "x.oct"],
        &["shell.oct", "shell tree", "--form volume"],
    );
    fails(
        &d,
        &["csg", "xor", "shell.oct", "ball.oct", "-o", "x.oct"],
        &["shell.oct", "volume trees"],
    );
    // Different frames: the same ball fitted to its own bounds.
    write(
        &d,
        "own.ron",
        &CSG_BALL.replace("    scene_box: Some((min: (0, 0, 0), max: (1, 1, 1))),\n", ""),
    );
    ok(&d, &["build", "own.ron", "-o", "own.oct"]);
    fails(
        &d,
        &["csg", "intersection", "ball.oct", "own.oct", "-o", "x.oct"],
        &["ball.oct", "own.oct", "different frames", "scene_box"],
    );
    // Different channels.
    write(
        &d,
        "f32.ron",
        &CSG_BALL.replace(
            "form: Volume,",
            "form: Volume,\n    channels: (normal: Some(F32x3), colour: None),",
        ),
    );
    ok(&d, &["build", "f32.ron", "-o", "f32.oct"]);
    fails(
        &d,
        &["csg", "difference", "ball.oct", "f32.oct", "-o", "x.oct"],
        &["csg difference ball.oct f32.oct", "different channels"],
    );
    // Missing and corrupt operands; an output in a missing folder.
    fails(
        &d,
        &["csg", "union", "nope.oct", "ball.oct", "-o", "x.oct"],
        &["nope.oct"],
    );
    write(&d, "junk.oct", "not a tree");
    fails(
        &d,
        &["csg", "union", "ball.oct", "junk.oct", "-o", "x.oct"],
        &["junk.oct"],
    );
    fails(
        &d,
        &["csg", "union", "ball.oct", "ball.oct", "-o", "no/such/dir/x.oct"],
        &["no/such/dir/x.oct"],
    );
    assert!(!d.join("x.oct").exists());
    // Usage errors are clap's: status 2.
    let o = octree(&d, &["csg", "subtract", "ball.oct", "ball.oct", "-o", "x.oct"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("subtract"));
    let o = octree(&d, &["csg", "union", "ball.oct", "ball.oct"]);
    assert_eq!(o.status.code(), Some(2));
}

/// A sphere deep enough for level of detail to matter.
const SPHERE_SCENE: &str = r#"Scene(
    source: Sphere((centre: (0.0, 0.0, 0.0), radius: 1.0, colour: (200, 80, 40))),
    depth: 7,
    camera: (eye: (0.0, 0.5, 3.0), target: (0.0, 0.0, 0.0), fov_y: 40),
    image: (width: 96, height: 64),
)
"#;

#[test]
fn lod_max_depth_and_progressive_files() {
    let d = temp_dir("lod");
    write(&d, "s.ron", SPHERE_SCENE);
    ok(&d, &["build", "s.ron", "-o", "plain.oct"]);
    let out = ok(&d, &["build", "s.ron", "-o", "prog.oct", "--progressive", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["progressive"], true, "{out}");
    let size = std::fs::metadata(d.join("prog.oct")).unwrap().len();
    let plain = std::fs::metadata(d.join("plain.oct")).unwrap().len();
    assert!(size > plain, "the levels cost disk: {size} vs {plain}");
    // `info` reads a progressive file as its whole tree.
    let info = ok(&d, &["info", "prog.oct", "--json"]);
    let plain_info = ok(&d, &["info", "plain.oct", "--json"]);
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&info).unwrap(),
        serde_json::from_str(&plain_info).unwrap(),
    );
    assert_eq!(a["nodes"]["leaves"], b["nodes"]["leaves"], "{info}");
    assert_eq!(a["levels"].as_array().map(|l| l.len()), Some(8), "{info}");
    assert!(b.get("levels").is_none(), "{plain_info}");

    // --max-depth on a progressive file reads only a prefix, and more for
    // a deeper level; at the full depth it renders the same image.
    let mut last = 0;
    for depth in ["3", "5", "7"] {
        let out = ok(
            &d,
            &["render", "prog.oct", "--max-depth", depth, "-o", "p.png", "--json"],
        );
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let read = v["bytes_read"].as_u64().unwrap();
        assert!(read > last && read <= size, "depth {depth}: read {read} of {size}");
        if depth != "7" {
            assert!(read < size / 2, "depth {depth}: read {read} of {size}");
        }
        last = read;
    }
    ok(&d, &["render", "plain.oct", "-o", "plain.png"]);
    ok(&d, &["render", "prog.oct", "--max-depth", "7", "-o", "p7.png"]);
    let same = |a: &str, b: &str| std::fs::read(d.join(a)).unwrap() == std::fs::read(d.join(b)).unwrap();
    assert!(same("plain.png", "p7.png"), "the whole depth renders the whole tree");
    // The same truncation from a progressive and from a plain file (an .oct
    // gets a camera that frames the tree, so images of the scene differ).
    ok(&d, &["render", "prog.oct", "--max-depth", "4", "-o", "p4.png"]);
    ok(&d, &["render", "plain.oct", "--max-depth", "4", "-o", "q4.png"]);
    assert!(same("p4.png", "q4.png"), "progressive and plain truncations differ");
    assert!(!same("p4.png", "plain.png"), "depth 4 is coarser");

    // --lod 0 is exact; a threshold visits fewer nodes than a tiny one (both
    // walk from the root; full tracing starts below the top grid, so its node
    // count is not the comparison) and is verified against full tracing.
    ok(&d, &["render", "s.ron", "-o", "exact.png"]);
    ok(&d, &["render", "s.ron", "--lod", "0", "-o", "lod0.png"]);
    assert!(same("exact.png", "lod0.png"), "--lod 0 is not exact");
    let tiny = ok(&d, &["render", "s.ron", "--lod", "0.001", "-o", "tiny.png", "--json"]);
    let tiny: serde_json::Value = serde_json::from_str(&tiny).unwrap();
    let out = ok(
        &d,
        &["render", "s.ron", "--lod", "4", "-o", "lod4.png", "--json", "--verify"],
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(
        v["frame"]["nodes_per_ray"].as_f64().unwrap() < tiny["frame"]["nodes_per_ray"].as_f64().unwrap(),
        "{out}"
    );
    assert!(v["verify"]["leaf_mismatches"].as_u64().unwrap() > 0, "{out}");

    // Bad values: a clean error naming the option, no panic.
    fails(&d, &["render", "s.ron", "--lod=-1", "-o", "x.png"], &["--lod"]);
    fails(&d, &["render", "s.ron", "--lod", "NaN", "-o", "x.png"], &["--lod"]);
    fails(
        &d,
        &[
            "render",
            "s.ron",
            "--schedule",
            "exact",
            "--colour-tolerance",
            "8",
            "-o",
            "x.png",
        ],
        &["--colour-tolerance", "exact"],
    );
    let o = octree(&d, &["render", "s.ron", "--max-depth", "15", "-o", "x.png"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--max-depth"),
        "{}",
        stderr(&o)
    );
    // A damaged progressive file: an error naming the file.
    let mut b = std::fs::read(d.join("prog.oct")).unwrap();
    b[20] ^= 0xff;
    std::fs::write(d.join("bad.oct"), &b).unwrap();
    fails(
        &d,
        &["render", "bad.oct", "--max-depth", "3", "-o", "x.png"],
        &["bad.oct"],
    );
    fails(&d, &["info", "bad.oct"], &["bad.oct"]);
    b.truncate(b.len() / 2);
    std::fs::write(d.join("cut.oct"), &b).unwrap();
    fails(&d, &["render", "cut.oct", "-o", "x.png"], &["cut.oct"]);
    assert!(!d.join("x.png").exists(), "nothing written on failure");
}

/// `octree info --cpu` names every path of the packet kernel and which this
/// CPU has; OCTANT_SIMD forces a path the CPU has (the frame's statistics
/// say which ran), every path renders the same PNG, and a path that is not
/// one is a warning, not a failure.
#[test]
fn simd_paths_are_listed_forced_and_render_the_same_image() {
    use std::process::Command;
    let d = temp_dir("simd");
    write(&d, "box.ron", BOX_SCENE);
    let v: serde_json::Value = serde_json::from_str(&ok(&d, &["info", "--cpu", "--json"])).unwrap();
    let paths = v["paths"].as_array().unwrap();
    let names: Vec<&str> = paths.iter().map(|p| p["path"].as_str().unwrap()).collect();
    assert_eq!(names, ["scalar", "avx2", "avx512"], "{v}");
    assert_eq!(paths[0]["available"], true);
    let mut pngs = Vec::new();
    for p in paths.iter().filter(|p| p["available"] == true) {
        let name = p["path"].as_str().unwrap();
        let png = format!("{name}.png");
        let o = Command::new(common::BIN)
            .args([
                "render", "box.ron", "-o", &png, "--json", "--width", "61", "--height", "47",
            ])
            .env("OCTANT_SIMD", name)
            .current_dir(&d)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let f: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(f["frame"]["simd"], name, "{f}");
        pngs.push(std::fs::read(d.join(&png)).unwrap());
    }
    assert!(pngs.windows(2).all(|w| w[0] == w[1]), "the paths' images differ");
    let o = Command::new(common::BIN)
        .args(["info", "--cpu"])
        .env("OCTANT_SIMD", "avx3")
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(stderr(&o).contains("OCTANT_SIMD=avx3: not a path"), "{}", stderr(&o));
}
