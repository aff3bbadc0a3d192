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
