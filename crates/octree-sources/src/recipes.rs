//! The recipes of the committed fixture files that our own code writes:
//! a MagicaVoxel model, a DICOM CT series and enhanced file, and a LiDAR
//! variant of the city. `cargo run -p octree-sources --example fixtures --
//! fixtures/data` writes them; a test checks that the recipes still give
//! the committed bytes.
//!
//! Not here: reading (see `vox`, `dicom`, `las`).

use std::path::Path;

use dot_vox::{Color, Dict, DotVoxData, Model, SceneNode, ShapeModel, Size, Voxel};

/// The castle's palette: index -> RGBA (the rest grey).
const CASTLE_COLOURS: [(u8, [u8; 3]); 9] = [
    (1, [150, 150, 145]), // stone
    (2, [110, 110, 108]), // dark stone
    (3, [170, 60, 45]),   // roof
    (4, [120, 80, 45]),   // wood
    (5, [60, 140, 50]),   // leaves
    (6, [95, 160, 70]),   // grass
    (7, [60, 110, 190]),  // water
    (8, [230, 190, 40]),  // flag
    (9, [90, 60, 35]),    // trunk
];

/// A small castle on a lawn with a moat (model 0, 48 x 48 x 30) and a tree
/// (model 1, 9 x 9 x 14) placed three times by the scene graph (once
/// rotated by 90 degrees), as MagicaVoxel would save it.
pub fn castle_vox() -> Vec<u8> {
    let (w, h) = (48u8, 30u8);
    // A dense grid of file palette indices (0 = empty), later parts over earlier.
    let (wu, hu) = (usize::from(w), usize::from(h));
    let mut dense = vec![0u8; wu * wu * hu];
    let mut put = |x: u8, y: u8, z: u8, i: u8| {
        dense[usize::from(x) + wu * (usize::from(y) + wu * usize::from(z))] = i;
    };
    let c = 24i32;
    for x in 0..w {
        for y in 0..w {
            let (dx, dy) = (x as i32 - c, y as i32 - c);
            let r = dx.abs().max(dy.abs());
            // Lawn, a moat ring, and the courtyard.
            put(x, y, 0, if (17..=19).contains(&r) { 7 } else { 6 });
            // Curtain walls, 6 high, 2 thick, with crenellations.
            if (12..=13).contains(&r) {
                let top = if (x + y) % 2 == 0 { 8 } else { 7 };
                let gate = dy == -13 && dx.abs() <= 1 || dy == -12 && dx.abs() <= 1;
                for z in 1..top {
                    if gate && z < 4 {
                        continue;
                    }
                    put(x, y, z, 1);
                }
            }
            // Corner towers: radius 3, 12 high, red roofs.
            for (tx, ty) in [(-12, -12), (12, -12), (-12, 12), (12, 12)] {
                let (ex, ey) = (dx - tx, dy - ty);
                let d2 = ex * ex + ey * ey;
                if d2 <= 9 {
                    for z in 1..12 {
                        put(x, y, z, if z % 4 == 0 { 2 } else { 1 });
                    }
                }
                // A cone of roof above.
                for z in 12..17u8 {
                    let rr = 4 - (z as i32 - 12);
                    if d2 <= rr * rr {
                        put(x, y, z, 3);
                    }
                }
            }
            // The keep: 8 x 8, 16 high, a roof and a flag.
            if dx.abs() <= 4 && dy.abs() <= 4 {
                for z in 1..17 {
                    let window = z % 5 == 3 && (dx.abs() == 4) != (dy.abs() == 4) && (dx + dy) % 3 == 0;
                    if dx.abs() == 4 || dy.abs() == 4 || z == 16 {
                        put(x, y, z, if window { 4 } else { 2 });
                    }
                }
                for z in 17..22u8 {
                    let rr = 4 - (z as i32 - 17);
                    if dx.abs() <= rr && dy.abs() <= rr {
                        put(x, y, z, 3);
                    }
                }
            }
            if dx == 0 && dy == 0 {
                for z in 22..h {
                    put(x, y, z, 4);
                }
            }
            if (1..=4).contains(&dx) && dy == 0 {
                for z in 26..h - 1 {
                    put(x, y, z, 8);
                }
            }
        }
    }
    let mut castle: Vec<Voxel> = Vec::new();
    for (k, &i) in dense.iter().enumerate() {
        if i > 0 {
            let (x, y, z) = (k % wu, (k / wu) % wu, k / (wu * wu));
            // dot_vox holds the file index minus one.
            castle.push(Voxel {
                x: x as u8,
                y: y as u8,
                z: z as u8,
                i: i - 1,
            });
        }
    }
    let mut tree: Vec<Voxel> = Vec::new();
    for z in 0..14u8 {
        for x in 0..9u8 {
            for y in 0..9u8 {
                let (dx, dy, dz) = (x as i32 - 4, y as i32 - 4, z as i32 - 9);
                if dx == 0 && dy == 0 && z < 8 {
                    tree.push(Voxel { x, y, z, i: 8 });
                } else if dx * dx + dy * dy + dz * dz * 2 <= 18 && z >= 5 {
                    tree.push(Voxel { x, y, z, i: 4 });
                }
            }
        }
    }
    let mut palette = vec![
        Color {
            r: 128,
            g: 128,
            b: 128,
            a: 255
        };
        256
    ];
    for (i, rgb) in CASTLE_COLOURS {
        palette[i as usize - 1] = Color {
            r: rgb[0],
            g: rgb[1],
            b: rgb[2],
            a: 255,
        };
    }
    // One attribute per frame dict: `Dict` is a hash map, so two keys
    // would be written in a varying order (the rotation gets its own node).
    let frame = |k: &str, v: &str| {
        let mut f = Dict::new();
        f.insert(k.into(), v.into());
        vec![dot_vox::Frame::new(f)]
    };
    let tr = |child: u32, key: &str, v: &str| SceneNode::Transform {
        attributes: Dict::new(),
        frames: frame(key, v),
        child,
        layer_id: 0,
    };
    let shape = |m: u32| SceneNode::Shape {
        attributes: Dict::new(),
        models: vec![ShapeModel {
            model_id: m,
            attributes: Dict::new(),
        }],
    };
    // Rows (0, 1, 0), (-1, 0, 0), (0, 0, 1): a quarter turn about z.
    let quarter = (1 | (1 << 5)).to_string();
    let scenes = vec![
        tr(1, "_t", "0 0 0"),
        SceneNode::Group {
            attributes: Dict::new(),
            children: vec![2, 4, 6, 9],
        },
        // The castle's centre (24, 24, 15) at (0, 0, 15): its lawn at z = 0.
        tr(3, "_t", "0 0 15"),
        shape(0),
        // Trees in the courtyard, their centre (4, 4, 7) 8 up: trunks on the lawn.
        tr(5, "_t", "8 -8 8"),
        shape(1),
        tr(7, "_t", "-8 8 8"),
        tr(8, "_r", &quarter),
        shape(1),
        tr(10, "_t", "8 8 8"),
        shape(1),
    ];
    let data = DotVoxData {
        version: 150,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![
            Model {
                size: Size {
                    x: u32::from(w),
                    y: u32::from(w),
                    z: u32::from(h),
                },
                voxels: castle,
            },
            Model {
                size: Size { x: 9, y: 9, z: 14 },
                voxels: tree,
            },
        ],
        palette,
        materials: Vec::new(),
        scenes,
        layers: vec![dot_vox::Layer {
            attributes: Dict::new(),
        }],
    };
    let mut out = Vec::new();
    data.write_vox(&mut out).expect("writing to memory cannot fail");
    out
}

/// Slices per axis of the DICOM series (the CT phantom at 48^3).
pub const DICOM_SERIES_SAMPLES: usize = 48;
/// Samples per axis of the enhanced DICOM file (the CT phantom at 32^3).
pub const DICOM_ENHANCED_SAMPLES: usize = 32;

/// The file order of the series: slices shuffled (file names must not
/// decide the order), by a fixed permutation.
pub fn dicom_series_order(n: usize) -> Vec<usize> {
    let mut o: Vec<usize> = (0..n).collect();
    // A multiplicative permutation: k -> 7k mod n (n not a multiple of 7).
    if !n.is_multiple_of(7) {
        o = (0..n).map(|k| (7 * k) % n).collect();
    }
    o
}

/// Write the DICOM fixtures under `dir`: `ct_series/IMG0001.dcm ..` (the CT
/// phantom, 48 slices in shuffled order, int16 with slope 2 and intercept
/// -1024) and `ct_enhanced.dcm` (32 frames, placed by per-frame groups, in
/// the reverse order).
///
/// # Errors
/// What writing the files reports.
pub fn write_dicom(dir: &Path) -> std::io::Result<()> {
    use crate::dicom::write::{WriteOptions, write_enhanced, write_series};
    let g = crate::phantom::ct_phantom(DICOM_SERIES_SAMPLES);
    let o = WriteOptions {
        origin: g.origin(),
        ..WriteOptions::default()
    };
    write_series(
        &g,
        &dir.join("ct_series"),
        &o,
        &dicom_series_order(DICOM_SERIES_SAMPLES),
    )?;
    let g = crate::phantom::ct_phantom(DICOM_ENHANCED_SAMPLES);
    let o = WriteOptions {
        series_uid: format!("{}.2", WriteOptions::default().series_uid),
        origin: g.origin(),
        ..WriteOptions::default()
    };
    let rev: Vec<usize> = (0..DICOM_ENHANCED_SAMPLES).rev().collect();
    write_enhanced(&g, &dir.join("ct_enhanced.dcm"), &o, &rev)
}

/// Sample spacing of the city LiDAR fixture, metres.
pub const LIDAR_SPACING: f64 = 2.0;

/// A synthetic airborne survey of the city fixture (`city_dir`): ground
/// points every [`LIDAR_SPACING`] m on the heightmap (class 2) in the
/// texture's colour, roof points on the building footprints at their roof
/// height (class 6, roof colour from the texture), and trees (class 5,
/// green) at fixed pseudo-random places on open ground; all on one return.
///
/// # Errors
/// The city readers' errors.
pub fn city_lidar_points(city_dir: &Path) -> Result<Vec<crate::las::SurveyPoint>, crate::Error> {
    use crate::city::{TerrainSpec, read_buildings, read_heightmap, read_texture};
    let spec = TerrainSpec::read_json(city_dir.join("terrain.json"))?;
    let hm = read_heightmap(city_dir.join("heightmap.png"), &spec)?;
    let tex = read_texture(city_dir.join("texture.png"))?;
    let fps = read_buildings(city_dir.join("buildings.geojson"))?;
    let [x0, y0, x1, y1] = spec.extent;
    let (w, h) = hm.size();
    let (dx, dy) = ((x1 - x0) / w as f64, (y1 - y0) / h as f64);
    let height = |x: f64, y: f64| {
        let i = (((x - x0) / dx).floor().max(0.0) as usize).min(w - 1);
        let j = (((y1 - y) / dy).floor().max(0.0) as usize).min(h - 1);
        f64::from(hm.at(i, j))
    };
    let inside = |p: [f64; 2], ring: &[[f64; 2]]| {
        let mut c = false;
        for k in 0..ring.len().saturating_sub(1) {
            let (a, b) = (ring[k], ring[k + 1]);
            if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                c = !c;
            }
        }
        c
    };
    let in_fp = |p: [f64; 2], f: &crate::city::Footprint| {
        f.polygons
            .iter()
            .any(|poly| inside(p, &poly[0]) && !poly[1..].iter().any(|hole| inside(p, hole)))
    };
    // Roof heights: the highest terrain sample under each footprint plus its height.
    let mut roof = vec![f64::NEG_INFINITY; fps.len()];
    let mut grid = Vec::new();
    let nx = ((x1 - x0) / LIDAR_SPACING) as usize;
    let ny = ((y1 - y0) / LIDAR_SPACING) as usize;
    for j in 0..ny {
        for i in 0..nx {
            let p = [
                x0 + (i as f64 + 0.5) * LIDAR_SPACING,
                y0 + (j as f64 + 0.5) * LIDAR_SPACING,
            ];
            let b = fps.iter().position(|f| in_fp(p, f));
            if let Some(b) = b {
                roof[b] = roof[b].max(height(p[0], p[1]));
            }
            grid.push((p, b));
        }
    }
    let colour = |p: [f64; 2]| tex.sample((p[0] - x0) / (x1 - x0), (p[1] - y0) / (y1 - y0));
    let mut out = Vec::with_capacity(grid.len());
    let mut open = Vec::new();
    for &(p, b) in &grid {
        match b {
            Some(b) => out.push(([p[0], p[1], roof[b] + fps[b].height], 6, Some(colour(p)))),
            None => {
                out.push(([p[0], p[1], height(p[0], p[1])], 2, Some(colour(p))));
                open.push(p);
            }
        }
    }
    // Trees: every 97th open sample (a fixed stride through the grid) that
    // lies at least 6 m from any building sample, a canopy of radius 3 m
    // centred 7 m up, sampled every metre on its upper half.
    let near_building = |p: [f64; 2]| {
        grid.iter()
            .any(|&(q, b)| b.is_some() && (q[0] - p[0]).abs() < 6.0 && (q[1] - p[1]).abs() < 6.0)
    };
    for (k, &p) in open.iter().enumerate() {
        if k % 97 != 13 || near_building(p) {
            continue;
        }
        let base = height(p[0], p[1]);
        let shade = [40 + (k % 5) as u8 * 8, 110 + (k % 7) as u8 * 6, 40];
        for a in -3i32..=3 {
            for b in -3i32..=3 {
                let r2 = f64::from(a * a + b * b);
                if r2 <= 9.0 {
                    let z = base + 7.0 + (9.0 - r2).sqrt();
                    out.push(([p[0] + f64::from(a), p[1] + f64::from(b), z], 5, Some(shade)));
                }
            }
        }
    }
    Ok(out)
}

/// Write `city_lidar.laz` under `dir` from the city fixture in `city_dir`.
///
/// # Errors
/// The city readers' errors, or what writing reports (as `Io`).
pub fn write_city_lidar(city_dir: &Path, dir: &Path) -> Result<(), crate::Error> {
    let pts = city_lidar_points(city_dir)?;
    let path = dir.join("city_lidar.laz");
    crate::las::write_las(&path, &pts).map_err(|e| crate::Error::file(&path, crate::ErrorKind::Io(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/data")
    }

    #[test]
    fn committed_vox_is_the_recipe() {
        let want = std::fs::read(data().join("castle.vox")).expect("fixtures/data/castle.vox");
        assert!(
            castle_vox() == want,
            "castle.vox differs from recipes::castle_vox(): regenerate the fixtures"
        );
    }

    #[test]
    fn committed_dicom_is_the_recipe() {
        let tmp = std::env::temp_dir().join(format!("octant-recipes-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        write_dicom(&tmp).unwrap();
        let mut files = vec![std::path::PathBuf::from("ct_enhanced.dcm")];
        for k in 1..=DICOM_SERIES_SAMPLES {
            files.push(Path::new("ct_series").join(format!("IMG{k:04}.dcm")));
        }
        for f in files {
            let got = std::fs::read(tmp.join(&f)).unwrap();
            let want = std::fs::read(data().join("dicom").join(&f)).unwrap();
            assert!(got == want, "{} differs from recipes::write_dicom", f.display());
        }
    }

    #[test]
    fn committed_lidar_is_the_recipe() {
        let tmp = std::env::temp_dir().join(format!("octant-recipes-las-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).unwrap();
        write_city_lidar(&data().join("city"), &tmp).unwrap();
        let got = std::fs::read(tmp.join("city_lidar.laz")).unwrap();
        let want = std::fs::read(data().join("lidar/city_lidar.laz")).unwrap();
        assert!(got == want, "city_lidar.laz differs from recipes::write_city_lidar");
    }
}
