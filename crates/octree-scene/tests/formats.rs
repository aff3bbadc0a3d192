//! The file formats users bring, through scene files: MagicaVoxel `.vox`,
//! DICOM (series folder, enhanced file) and LiDAR LAZ. Each fixture scene
//! builds with the leaves its data calls for, and each bad input is a clear
//! error naming the scene file and the field.

use std::path::{Path, PathBuf};

use octree_scene::{Scene, SceneError, SceneErrorKind};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture_scene(name: &str) -> Scene {
    let p = root().join("fixtures/scenes").join(format!("{name}.ron"));
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("formats-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A scene around `source`, in the fixture scene folder (so `../data/..` resolves).
fn scene(source: &str, depth: u8) -> Result<Scene, SceneError> {
    let text = format!(
        "Scene(\n    source: {source},\n    depth: {depth},\n    camera: (eye: (0, 0, 500), target: (0, 0, 0)),\n)\n"
    );
    Scene::parse(&text, &root().join("fixtures/scenes/test.ron").display().to_string())
}

fn build_err(source: &str) -> (String, String) {
    let s = scene(source, 6).unwrap_or_else(|e| panic!("{e}"));
    match s.build(1, None, &|_| {}) {
        Err(e) => match e.kind() {
            SceneErrorKind::Data { field, file, .. } => {
                assert!(file.ends_with("test.ron"), "{e}");
                (field.clone(), e.to_string())
            }
            k => panic!("expected a data error, got {k:?}"),
        },
        Ok(_) => panic!("expected a build error for {source}"),
    }
}

fn invalid_field(source: &str) -> (String, String) {
    match scene(source, 6) {
        Err(e) => match e.kind() {
            SceneErrorKind::Invalid { field, .. } => (field.clone(), e.to_string()),
            k => panic!("expected an invalid value, got {k:?}"),
        },
        Ok(_) => panic!("expected an error for {source}"),
    }
}

#[test]
fn vox_voxels_are_the_leaves() {
    let s = fixture_scene("castle");
    let t = s.build(2, None, &|_| {}).unwrap();
    // The composed model, read directly: a filled voxel with an empty
    // neighbour among its 26 is a boundary leaf, at depth 6 (64 >= 48).
    let m = octree_sources::vox::read_vox(root().join("fixtures/data/castle.vox"), Default::default(), 1.0).unwrap();
    assert_eq!(m.dims(), [48, 48, 30]);
    let d = m.dims().map(|v| v as i64);
    let mut exposed = 0u64;
    for z in 0..d[2] {
        for y in 0..d[1] {
            for x in 0..d[0] {
                if m.voxel([x, y, z]).is_some() {
                    let open = (-1..=1i64)
                        .any(|a| (-1..=1i64).any(|b| (-1..=1i64).any(|c| m.voxel([x + a, y + b, z + c]).is_none())));
                    exposed += u64::from(open);
                }
            }
        }
    }
    let k = t.kind_counts();
    assert_eq!(k.boundary_voxel, exposed, "{k:?}");
    assert_eq!(k.boundary_term, 0);
    t.for_each_leaf(|cell, _, _| assert_eq!(cell.depth(), 6));
    // Palette colours, one byte a leaf.
    assert!(matches!(
        t.channels().colour,
        Some(octree_core::Colours::Palette { .. })
    ));
}

/// Boundary voxels of the CT phantom at `samples`^3 and depth `depth`, as
/// the `CtPhantom` source makes it (the reference the DICOM files encode).
fn phantom_boundary(samples: usize, depth: u8) -> u64 {
    let s = scene(&format!("CtPhantom((samples: {samples}, iso: 300.0))"), depth).unwrap();
    s.build(2, None, &|_| {}).unwrap().kind_counts().boundary_voxel
}

#[test]
fn dicom_series_and_enhanced_match_the_phantom_they_encode() {
    // The files hold the phantom rounded to 2 HU steps, at 0..320 mm instead
    // of centred: the same frame relative to the data, so nearly the same voxels.
    for (name, samples, depth) in [("ct_dicom", 48, 7), ("ct_enhanced", 32, 6)] {
        let t = fixture_scene(name).build(2, None, &|_| {}).unwrap();
        let got = t.kind_counts().boundary_voxel;
        let want = phantom_boundary(samples, depth);
        let diff = got.abs_diff(want) as f64 / want as f64;
        assert!(diff < 0.01, "{name}: {got} boundary voxels, the phantom gives {want}");
    }
}

#[test]
fn lidar_points_become_voxels_and_filter_by_class() {
    let all = fixture_scene("city_lidar");
    let t = all.build(2, None, &|_| {}).unwrap();
    let k = t.kind_counts();
    t.for_each_leaf(|cell, kind, _| {
        assert_eq!(cell.depth(), 8);
        assert!(kind.is_boundary());
    });
    // 296 x 323 ground and roof samples every 2 m, in 2.5 m voxels: at least
    // one voxel per 2.5 m column of the 592 x 647 m extent (trees add more).
    assert!(k.boundary_voxel > 230 * 250, "{k:?}");
    let roofs = scene(
        "PointCloud((path: \"../data/lidar/city_lidar.laz\", classes: Some([Building])))",
        8,
    )
    .unwrap()
    .build(2, None, &|_| {})
    .unwrap()
    .kind_counts();
    let trees = scene(
        "PointCloud((path: \"../data/lidar/city_lidar.laz\", classes: Some([Vegetation]), colour: Some((0, 255, 0))))",
        8,
    )
    .unwrap()
    .build(2, None, &|_| {})
    .unwrap();
    assert!(
        roofs.boundary_voxel > 1000 && roofs.boundary_voxel < k.boundary_voxel / 2,
        "{roofs:?}"
    );
    assert!(trees.n_leaves() > 100);
    let c = trees.channels().colour.as_ref().unwrap();
    assert!((0..trees.n_leaves() as usize).all(|i| c.get(i) == [0, 255, 0]));
}

#[test]
fn bad_vox_inputs_name_the_field() {
    let dir = temp_dir("vox");
    let garbage = dir.join("garbage.vox");
    std::fs::write(&garbage, b"VOX \x96\0\0\0MAIN garbage").unwrap();
    let (f, m) = build_err(&format!("Vox((path: {:?}))", garbage.display().to_string()));
    assert_eq!(f, "source.Vox.path", "{m}");
    assert!(m.contains("garbage.vox"), "{m}");
    let empty = dir.join("empty.vox");
    std::fs::write(
        &empty,
        octree_sources::vox::write_vox_bytes([8, 8, 8], &[], None).unwrap(),
    )
    .unwrap();
    let (f, m) = build_err(&format!("Vox((path: {:?}))", empty.display().to_string()));
    assert_eq!(f, "source.Vox.path", "{m}");
    assert!(m.contains("no voxels"), "{m}");
    let (f, m) = build_err("Vox((path: \"../data/castle.vox\", model: Some(7)))");
    assert_eq!(f, "source.Vox.model", "{m}");
    assert!(m.contains("2 model"), "{m}");
    let (f, _) = invalid_field("Vox((path: \"../data/castle.vox\", voxel_size: -1))");
    assert_eq!(f, "source.Vox.voxel_size");
    let (f, _) = invalid_field("Vox((path: \"../data/nope.vox\"))");
    assert_eq!(f, "source.Vox.path");
}

#[test]
fn bad_dicom_inputs_name_the_field() {
    // One slice of the series, alone.
    let (f, m) = build_err("Volume((file: Dicom(\"../data/dicom/ct_series/IMG0001.dcm\"), iso: 300))");
    assert_eq!(f, "source.Volume.file.Dicom", "{m}");
    assert!(m.contains("IMG0001.dcm") && m.contains("one slice"), "{m}");
    // Two series in one folder.
    let dir = temp_dir("dicom-mixed");
    let series = root().join("fixtures/data/dicom/ct_series");
    for k in [1, 2, 4] {
        let n = format!("IMG{k:04}.dcm");
        std::fs::copy(series.join(&n), dir.join(&n)).unwrap();
    }
    std::fs::copy(root().join("fixtures/data/dicom/ct_enhanced.dcm"), dir.join("enh.dcm")).unwrap();
    let src = |extra: &str| {
        format!(
            "Volume((file: Dicom({:?}), iso: 300{extra}))",
            dir.display().to_string()
        )
    };
    let (f, m) = build_err(&src(""));
    assert_eq!(f, "source.Volume.series", "{m}");
    assert!(m.contains("2 series"), "{m}");
    // A missing slice: the files copied hold slices 0, 7 and 21.
    let (f, m) = build_err(&src(", series: Some(\"1.2.826.0.1.3680043.10.1418.1\")"));
    assert_eq!(f, "source.Volume.file.Dicom", "{m}");
    assert!(m.contains("missing"), "{m}");
    let (f, _) =
        invalid_field("Volume((file: Nifti(\"../data/colin27_t1_2mm.nii.gz\"), iso: 40, series: Some(\"1.2\")))");
    assert_eq!(f, "source.Volume.series");
    let (f, _) = invalid_field("Volume((file: Dicom(\"../data/no-such-folder\"), iso: 40))");
    assert_eq!(f, "source.Volume.file.Dicom");
    // A truncated file in a copy of the series.
    let dir = temp_dir("dicom-trunc");
    for e in std::fs::read_dir(&series).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let f5 = dir.join("IMG0005.dcm");
    let bytes = std::fs::read(&f5).unwrap();
    std::fs::write(&f5, &bytes[..bytes.len() / 2]).unwrap();
    let (f, m) = build_err(&format!(
        "Volume((file: Dicom({:?}), iso: 300))",
        dir.display().to_string()
    ));
    assert_eq!(f, "source.Volume.file.Dicom", "{m}");
    assert!(m.contains("IMG0005.dcm"), "{m}");
}

#[test]
fn bad_point_cloud_inputs_name_the_field() {
    let laz = "../data/lidar/city_lidar.laz";
    let (f, m) = build_err(&format!(
        "PointCloud((path: {laz:?}, box: Some((min: (1000, 1000, 0), max: (1100, 1100, 100)))))"
    ));
    assert_eq!(f, "source.PointCloud.box", "{m}");
    assert!(m.contains("city_lidar.laz") && m.contains("no point"), "{m}");
    let (f, m) = build_err(&format!("PointCloud((path: {laz:?}, classes: Some([Water])))"));
    assert_eq!(f, "source.PointCloud.classes", "{m}");
    assert!(m.contains("2 ("), "lists the classes present: {m}");
    let (f, _) = invalid_field(&format!("PointCloud((path: {laz:?}, classes: Some([])))"));
    assert_eq!(f, "source.PointCloud.classes");
    let (f, _) = invalid_field(&format!(
        "PointCloud((path: {laz:?}, box: Some((min: (0, 0, 0), max: (0, 1, 1)))))"
    ));
    assert_eq!(f, "source.PointCloud.box.max");
    let dir = temp_dir("las");
    let cut = dir.join("cut.laz");
    let bytes = std::fs::read(root().join("fixtures/data/lidar/city_lidar.laz")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    let (f, m) = build_err(&format!("PointCloud((path: {:?}))", cut.display().to_string()));
    assert_eq!(f, "source.PointCloud.path", "{m}");
    assert!(m.contains("cut.laz"), "{m}");
}
