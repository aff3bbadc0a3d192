//! Builds every committed fixture at a low depth and checks that the tree
//! has a plausible number of boundary voxels.

use std::path::PathBuf;

use octree_core::{BuildOptions, Form, Solid, build};
use octree_sources::field::{IsoOptions, Isosurface};

fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/data")
        .join(rel)
}

/// Build `solid` at `depth` and check its boundary voxel count is in `range`.
fn check(name: &str, solid: &dyn Solid, depth: u8, range: std::ops::RangeInclusive<u64>) {
    let opts = BuildOptions {
        depth,
        form: Form::Shell,
        ..BuildOptions::default()
    };
    let tree = build(solid, &opts, &|_| {}).unwrap_or_else(|e| panic!("{name}: {e}"));
    let n = tree.kind_counts().boundary_voxel;
    eprintln!("{name} at depth {depth}: {n} boundary voxels");
    assert!(
        range.contains(&n),
        "{name} at depth {depth}: {n} boundary voxels, expected {range:?}"
    );
}

#[test]
fn molecule_1a28() {
    let m = octree_sources::pdb::read_pdb(fixture("1a28.pdb.gz")).unwrap();
    assert_eq!(m.atoms().len(), 4262);
    // A compact molecule fills a good part of the cube: its surface at 32^3
    // is a few thousand cells (area of a 32-cube ball ~ 3000).
    check("1a28", &m, 5, 1_000..=20_000);
}

#[test]
fn mri_colin27() {
    let v = octree_sources::nifti::read_nifti(fixture("colin27_t1_2mm.nii.gz")).unwrap();
    assert_eq!(v.grid.dims(), [91, 109, 91]);
    assert_eq!(v.element, "uint8");
    let s = Isosurface::new(&v.grid, &IsoOptions::above(40.0), "colin27").unwrap();
    // The head's surface at 32^3: about its area in cells.
    check("mri", &s, 5, 1_000..=20_000);
}

#[test]
fn ct_phantom_bone() {
    let g = octree_sources::phantom::ct_phantom(64);
    let s = Isosurface::new(&g, &IsoOptions::above(300.0), "ct").unwrap();
    check("ct", &s, 6, 2_000..=60_000);
}

#[test]
fn ocean_sea_of_japan() {
    use octree_sources::field::Side;
    use octree_sources::levitus::{GridOptions, Quantity, SEA_OF_JAPAN, read_levitus};
    let o = read_levitus(fixture("levitus_sea_of_japan.nc"), &SEA_OF_JAPAN).unwrap();
    assert_eq!((o.lon().len(), o.lat().len(), o.depth().len()), (17, 21, 20));
    let (lo, hi) = o.range(Quantity::SoundSpeed);
    assert!(lo > 1440.0 && hi < 1560.0, "sound speed {lo}..{hi}");
    let opts = GridOptions {
        refine: [2; 3],
        ..GridOptions::default()
    };
    for (q, iso) in [
        (Quantity::Temperature, 10.0),
        (Quantity::SoundSpeed, 1470.0),
        (Quantity::Salinity, 34.2),
    ] {
        let s = o.isosurface(q, iso, Side::Above, [0; 3], &opts).unwrap();
        check(&format!("ocean {q:?}"), &s, 6, 1_000..=30_000);
    }
}

#[test]
fn city_bubenec() {
    let fp = octree_sources::city::read_buildings(fixture("city/buildings.geojson")).unwrap();
    assert_eq!(fp.len(), 144);
    let city = octree_sources::city::read_city(fixture("city"), (5, 6)).unwrap();
    // Terrain at 32^2 columns (its top, about 1,000 cells, plus the slab's
    // sides) and building walls and roofs at 64^3.
    check("city", &city, 6, 1_500..=40_000);
}
