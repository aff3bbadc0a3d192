//! Data sources, boolean combinations and the clip box in scene files: each
//! fixture scene parses and builds at a low depth (`with_depth(5)`) with a
//! plausible number of boundary voxels; each new source, malformed, is
//! reported with the file, line and field; bad values and missing files name
//! their field; a `Csg` scene is built end to end.

use std::path::{Path, PathBuf};

use octree_core::{Form, KindCounts, NodeKind, Tree};
use octree_scene::{Scene, SceneError, SceneErrorKind};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture_scene(name: &str) -> Scene {
    let p = root().join("fixtures/scenes").join(format!("{name}.ron"));
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn build(scene: &Scene) -> Tree {
    scene.build(2, None, &|_| {}).unwrap_or_else(|e| panic!("{e}"))
}

/// Build the fixture `name` at `depth` and check its boundary voxel count.
fn check(name: &str, depth: u8, range: std::ops::RangeInclusive<u64>) -> KindCounts {
    let scene = fixture_scene(name).with_depth(depth).unwrap();
    assert_eq!(scene.def().depth, depth);
    let k = build(&scene).kind_counts();
    eprintln!("{name} at depth {depth}: {k:?}");
    assert!(
        range.contains(&k.boundary_voxel),
        "{name} at depth {depth}: {} boundary voxels, expected {range:?}",
        k.boundary_voxel
    );
    k
}

/// A fresh directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("scene-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A scene around `source` (one line), the camera on the last line.
fn scene_text(source: &str, extra: &str) -> String {
    format!(
        "Scene(\n    source: {source},\n    depth: 5,{extra}\n    camera: (eye: (0, 0, 500), target: (0, 0, 0)),\n)\n"
    )
}

/// Parse a scene placed in the fixture scene folder (so `../data/...` resolves).
fn parse_fixture_text(text: &str) -> Result<Scene, SceneError> {
    Scene::parse(text, &root().join("fixtures/scenes/test.ron").display().to_string())
}

fn syntax_err(text: &str) -> (usize, String, String) {
    match parse_fixture_text(text) {
        Err(e) => match e.kind() {
            SceneErrorKind::Syntax { line, field, .. } => (*line, field.clone(), e.to_string()),
            k => panic!("expected a syntax error, got {k:?}"),
        },
        Ok(_) => panic!("expected an error for {text}"),
    }
}

fn invalid_field(text: &str) -> (String, String) {
    match parse_fixture_text(text) {
        Err(e) => match e.kind() {
            SceneErrorKind::Invalid { field, .. } => (field.clone(), e.to_string()),
            k => panic!("expected an invalid value, got {k:?}"),
        },
        Ok(_) => panic!("expected an error for {text}"),
    }
}

/// The field and message of a scene that loads but fails to build.
fn build_err(text: &str) -> (String, String) {
    let s = parse_fixture_text(text).unwrap_or_else(|e| panic!("{e}"));
    match s.build(1, None, &|_| {}) {
        Err(e) => match e.kind() {
            SceneErrorKind::Data { field, .. } | SceneErrorKind::Invalid { field, .. } => {
                (field.clone(), e.to_string())
            }
            k => panic!("expected a data error, got {k:?}"),
        },
        Ok(_) => panic!("expected a build error for {text}"),
    }
}

#[test]
fn molecule_fixture() {
    check("molecule", 5, 1_000..=20_000);
    // One colour for every atom instead of CPK.
    let s = parse_fixture_text(&scene_text(
        r#"Molecule((path: "../data/1a28.pdb.gz", colour: Some((9, 8, 7))))"#,
        "",
    ))
    .unwrap();
    let t = build(&s);
    let c = t.channels().colour.as_ref().unwrap();
    assert!((0..t.n_leaves() as usize).all(|i| c.get(i) == [9, 8, 7]));
}

#[test]
fn ocean_fixtures() {
    // The Sea of Japan at 32 cells across its 20 degrees of latitude.
    for name in ["ocean_t", "ocean_v", "ocean_s"] {
        check(name, 5, 300..=10_000);
    }
}

#[test]
fn mri_fixture() {
    check("mri", 5, 1_000..=30_000);
}

#[test]
fn ct_fixture() {
    check("ct", 5, 1_000..=20_000);
}

#[test]
fn city_fixture() {
    let k = check("city", 5, 1_000..=20_000);
    // Buildings finer than the terrain: more boundary voxels, terrain unchanged elsewhere.
    let s = fixture_scene("city").with_depths(4, 6).unwrap();
    assert_eq!(s.def().depth, 6);
    let k2 = build(&s).kind_counts();
    assert!(k2.boundary_voxel > k.boundary_voxel / 2, "{k2:?} vs {k:?}");
    assert!(fixture_scene("city").with_depth(0).is_err());
}

#[test]
fn raw_volume_resolves_relative_to_the_scene() {
    let d = temp_dir("raw");
    std::fs::create_dir_all(d.join("data")).unwrap();
    // A 20^3 big-endian i16 ball of radius 7 (1000 inside, 0 outside), 2 mm spacing, 4 header bytes.
    let n = 20usize;
    let mut bytes = vec![0u8; 4];
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let r2 = [x, y, z].iter().map(|&c| (c as f64 - 9.5).powi(2)).sum::<f64>();
                let v: i16 = if r2 < 49.0 { 1000 } else { 0 };
                bytes.extend_from_slice(&v.to_be_bytes());
            }
        }
    }
    std::fs::write(d.join("data/ball.raw"), &bytes).unwrap();
    let src = r#"Volume((file: Raw((path: "data/ball.raw", dims: (20, 20, 20), type: I16, byte_order: Big, spacing: (2, 2, 2), header_bytes: 4)), iso: 500))"#;
    std::fs::write(d.join("ball.ron"), scene_text(src, "")).unwrap();
    let s = Scene::load(&d.join("ball.ron")).unwrap_or_else(|e| panic!("{e}"));
    let t = build(&s);
    let k = t.kind_counts();
    // A ball filling most of a 32^3 box: its surface is about 4 pi 13^2 cells.
    assert!((1_000..=6_000).contains(&k.boundary_voxel), "{k:?}");
    // The world box is the grid's: 19 spacings of 2 mm, centred on 19 mm.
    let f = t.frame();
    assert!((f.to_world([8192.0; 3])[0] - 19.0).abs() < 1e-9);
    // The same text parsed from elsewhere does not find the file.
    let (field, msg) = invalid_field(&scene_text(src, ""));
    assert_eq!(field, "source.Volume.file.Raw.path");
    assert!(msg.contains("ball.raw") && msg.contains("test.ron"), "{msg}");
}

#[test]
fn csg_end_to_end() {
    // A ball with its upper-x half cut away by a box, in the volume and the shell form.
    let csg = |op: &str| {
        scene_text(
            &format!(
                "Csg((op: {op}, a: Sphere((centre: (0, 0, 0), radius: 100, colour: (200, 0, 0))), \
                 b: Box((min: (0, -200, -200), max: (200, 200, 200), colour: (0, 0, 200)))))"
            ),
            "\n    form: Volume,",
        )
    };
    let s = parse_fixture_text(&csg("Difference")).unwrap();
    let vol = build(&s);
    assert_eq!(vol.form(), Form::Volume);
    let k = vol.kind_counts();
    assert!(
        k.boundary_voxel > 500 && k.interior_term + k.interior_voxel > 0,
        "{k:?}"
    );
    // Nothing is left on the box's side but the one layer of cut surface
    // voxels at x = 0 (a cell boundary: the scene box is [-102, 102]^3).
    let f = *vol.frame();
    let mut max_x = f64::NEG_INFINITY;
    vol.for_each_leaf(|cell, _, _| {
        let b = f.cell_to_world(&cell);
        max_x = max_x.max(b.min[0]);
    });
    assert!(max_x.abs() < 1e-9, "{max_x}");
    // The shell form is the volume's shell.
    let shell = s.build(2, Some(Form::Shell), &|_| {}).unwrap();
    assert_eq!(shell.form(), Form::Shell);
    assert_eq!(shell.to_bytes(), vol.to_shell().to_bytes());
    // Cut surfaces face +x with the ball's colour.
    let normals = shell.channels().normal.as_ref().unwrap();
    let colours = shell.channels().colour.as_ref().unwrap();
    let mut cut = 0;
    shell.for_each_leaf(|cell, kind, i| {
        let b = f.cell_to_world(&cell);
        if kind == NodeKind::BoundaryVoxel && b.min[0].abs() < 1e-9 && b.max[1].abs() < 50.0 && b.max[2].abs() < 50.0 {
            assert!(normals.get(i as usize)[0] > 0.9, "{:?}", normals.get(i as usize));
            assert_eq!(colours.get(i as usize), [200, 0, 0]);
            cut += 1;
        }
    });
    assert!(cut > 20, "{cut}");
    // Every operation builds: union and xor reach the box's far side at
    // x = 200, the intersection keeps only x >= 0.
    for op in ["Union", "Intersection", "Xor"] {
        let t = build(&parse_fixture_text(&csg(op)).unwrap());
        let f = *t.frame();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        t.for_each_leaf(|cell, _, _| {
            let b = f.cell_to_world(&cell);
            lo = lo.min(b.min[0]);
            hi = hi.max(b.max[0]);
        });
        assert!(t.kind_counts().boundary_voxel > 500, "{op}");
        if op == "Intersection" {
            // (x = 0 is inside a cell there: this frame is fitted to [0, 100] x [-100, 100]^2.)
            assert!(lo > -204.0 / 32.0 && hi < 101.0 + 204.0 / 32.0, "{op}: {lo}..{hi}");
        } else {
            assert!(lo < -99.0 && hi > 199.0, "{op}: {lo}..{hi}");
        }
    }
    // Csg inside a union is refused, naming the field.
    let nested = scene_text(
        "Union([Sphere((centre: (0, 0, 0), radius: 1)), Csg((op: Union, a: Sphere((centre: (0, 0, 0), radius: 1)), b: Sphere((centre: (1, 0, 0), radius: 1))))])",
        "",
    );
    let (field, _) = invalid_field(&nested);
    assert_eq!(field, "source.Union[1].Csg");
    // A Csg scene has no single solid.
    assert!(s.solid().is_err());
}

#[test]
fn clip_box_makes_boundary_terms() {
    // A cube inside a ball: every cut face lies on the scene box, so the
    // whole clipped solid is boundary terms, no voxel at all.
    let ball = "Sphere((centre: (0, 0, 0), radius: 10))";
    let cube = "\n    clip: Some((min: (-5, -5, -5), max: (5, 5, 5))),";
    let k = build(&parse_fixture_text(&scene_text(ball, cube)).unwrap()).kind_counts();
    assert_eq!(k.boundary_voxel, 0, "{k:?}");
    assert!(k.boundary_term > 0, "{k:?}");
    // A slab: its x and z faces are the scene box's (terms), its y faces cut (voxels).
    let slab = "\n    clip: Some((min: (-5, -2, -5), max: (5, 2, 5))),";
    let s = parse_fixture_text(&scene_text(ball, slab)).unwrap();
    let t = build(&s);
    let k = t.kind_counts();
    assert!(k.boundary_term > 0 && k.boundary_voxel > 0, "{k:?}");
    let f = *t.frame();
    t.for_each_leaf(|cell, kind, _| {
        let b = f.cell_to_world(&cell);
        assert!(
            b.min[1] >= -2.0 - 1e-9 - 10.0 / 32.0 && b.max[1] <= 2.0 + 1e-9 + 10.0 / 32.0,
            "{b:?}"
        );
        if kind == NodeKind::BoundaryTerm {
            assert!(cell.touches_root_face());
        }
    });
    // A data source clipped inside its grid: the CT phantom's soft tissue.
    let ct = "CtPhantom((samples: 32, iso: 0))";
    let clip = "\n    clip: Some((min: (-60, -60, -60), max: (60, 60, 60))),";
    let k = build(&parse_fixture_text(&scene_text(ct, clip)).unwrap()).kind_counts();
    assert!(k.boundary_term > 0, "{k:?}");
    // The blobs field: a closed surface inside its grid, so no boundary terms.
    let k = build(&parse_fixture_text(&scene_text("Blobs((samples: 24))", "")).unwrap()).kind_counts();
    assert!(k.boundary_voxel > 0 && k.boundary_term == 0, "{k:?}");
    // A clip box that misses the source.
    let s = parse_fixture_text(&scene_text(
        ball,
        "\n    clip: Some((min: (20, 20, 20), max: (30, 30, 30))),",
    ));
    match s {
        Err(e) => assert!(
            matches!(e.kind(), SceneErrorKind::Invalid { field, .. } if field == "clip"),
            "{e}"
        ),
        Ok(_) => panic!("a clip box outside the source must be refused"),
    }
}

#[test]
fn malformed_sources_name_line_and_field() {
    let cases: [(&str, &str); 8] = [
        (r#"Molecule((path: 5))"#, "path"),
        (
            r#"Ocean((path: "../data/levitus_sea_of_japan.nc", field: Q, iso: 10))"#,
            "field",
        ),
        (
            r#"Ocean((path: "../data/levitus_sea_of_japan.nc", field: T, iso: 10, refine: Some(-2)))"#,
            "refine",
        ),
        (
            r#"Volume((file: Nifti("../data/colin27_t1_2mm.nii.gz"), iso: "skin"))"#,
            "iso",
        ),
        (
            r#"Volume((file: Raw((path: "x.raw", dims: (4, 4), type: U8)), iso: 1))"#,
            "dims",
        ),
        (r#"CtPhantom((samples: 32, iso: 300, colour: (1, 2)))"#, "colour"),
        (
            r#"City((terrain: "t.json", heightmap: "h.png", terrain_depth: -1))"#,
            "terrain_depth",
        ),
        (
            r#"Csg((op: Subtract, a: Sphere((centre: (0, 0, 0), radius: 1)), b: Sphere((centre: (0, 0, 0), radius: 1))))"#,
            "op",
        ),
    ];
    for (src, field) in cases {
        let (line, f, msg) = syntax_err(&scene_text(src, ""));
        assert_eq!(line, 2, "{src}: {msg}");
        assert!(f.starts_with("source.") && f.contains(field), "{src}: field {f}: {msg}");
        assert!(msg.contains("test.ron:2:"), "{msg}");
    }
    let (line, f, _) = syntax_err(&scene_text(
        "Sphere((centre: (0, 0, 0), radius: 1))",
        "\n    clip: Some((min: (0, 0), max: (1, 1, 1))),",
    ));
    assert_eq!((line, f.as_str()), (4, "clip.min"));
}

#[test]
fn bad_values_and_files_name_the_field() {
    let nc = r#"path: "../data/levitus_sea_of_japan.nc""#;
    let invalid = [
        (r#"Molecule((path: "../data/no-such.pdb"))"#.to_string(), "source.Molecule.path"),
        (format!("Ocean(({nc}, field: T, iso: NaN))"), "source.Ocean.iso"),
        (format!("Ocean(({nc}, field: T, iso: 10, level_height: 0))"), "source.Ocean.level_height"),
        (format!("Ocean(({nc}, field: T, iso: 10, refine: Some(40)))"), "source.Ocean.refine"),
        (
            format!("Ocean(({nc}, field: T, iso: 10, clip: Some((min: (1, 1, 1), max: (0, 2, 2)))))"),
            "source.Ocean.clip.max",
        ),
        (r#"Volume((file: Nifti("../data"), iso: 40))"#.to_string(), "source.Volume.file.Nifti"),
        (
            r#"Volume((file: Raw((path: "../data/1a28.pdb.gz", dims: (1, 4, 4), type: U8)), iso: 1))"#.to_string(),
            "source.Volume.file.Raw.dims",
        ),
        ("CtPhantom((samples: 1, iso: 300))".to_string(), "source.CtPhantom.samples"),
        ("Blobs((samples: 2))".to_string(), "source.Blobs.samples"),
        ("Blobs((samples: 16, iso: NaN))".to_string(), "source.Blobs.iso"),
        (
            r#"City((terrain: "../data/city/terrain.json", heightmap: "../data/city/heightmap.png", building_depth: Some(9)))"#
                .to_string(),
            "source.City.building_depth",
        ),
        (
            r#"City((terrain: "../data/city/terrain.json", heightmap: "../data/city/nope.png"))"#.to_string(),
            "source.City.heightmap",
        ),
    ];
    for (src, field) in &invalid {
        let (f, msg) = invalid_field(&scene_text(src, ""));
        assert_eq!(&f, field, "{msg}");
        assert!(msg.contains("test.ron: field `"), "{msg}");
    }
    // Values that only the data can refute are reported when building.
    let data = [
        (
            format!("Ocean(({nc}, field: S, iso: 40))"),
            "source.Ocean.iso",
            "data range",
        ),
        (
            format!("Ocean(({nc}, field: T, iso: 10, region: Some((lon: (0, 1), lat: (0, 1)))))"),
            "source.Ocean.region",
            "region",
        ),
        (
            r#"Volume((file: Nifti("../data/colin27_t1_2mm.nii.gz"), iso: 400))"#.to_string(),
            "source.Volume.iso",
            "data range",
        ),
        (
            r#"Volume((file: Nifti("../data/1a28.pdb.gz"), iso: 4))"#.to_string(),
            "source.Volume.file.Nifti",
            "1a28.pdb.gz",
        ),
        (
            "Blobs((samples: 16, iso: 9))".to_string(),
            "source.Blobs.iso",
            "data range",
        ),
        (
            "CtPhantom((samples: 8, iso: 2000))".to_string(),
            "source.CtPhantom.iso",
            "data range",
        ),
        (
            "CtPhantom((samples: 8, iso: 0, clip: Some((min: (400, 400, 400), max: (500, 500, 500)))))".to_string(),
            "source.CtPhantom.clip",
            "clip box",
        ),
        (
            r#"Molecule((path: "../data/city/terrain.json"))"#.to_string(),
            "source.Molecule.path",
            "no ATOM",
        ),
        (
            r#"City((terrain: "../data/city/buildings.geojson", heightmap: "../data/city/heightmap.png"))"#.to_string(),
            "source.City.terrain",
            "extent",
        ),
        (
            r#"City((terrain: "../data/city/terrain.json", heightmap: "../data/city/texture.png"))"#.to_string(),
            "source.City.heightmap",
            "16-bit",
        ),
    ];
    for (src, field, needle) in &data {
        let (f, msg) = build_err(&scene_text(src, ""));
        assert_eq!(&f, field, "{msg}");
        assert!(msg.contains("test.ron: field `") && msg.contains(needle), "{msg}");
    }
}
