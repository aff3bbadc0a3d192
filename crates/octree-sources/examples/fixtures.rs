//! Write the fixture files that our own code makes (`octree_sources::recipes`):
//! `castle.vox`, `dicom/ct_series/*.dcm`, `dicom/ct_enhanced.dcm` and
//! `lidar/city_lidar.laz` (from the city fixture in `DIR/city`).
//!
//! `cargo run -p octree-sources --example fixtures -- fixtures/data`

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: fixtures DIR (e.g. fixtures/data)")?,
    );
    let vox = dir.join("castle.vox");
    let tmp = vox.with_extension("tmp");
    std::fs::write(&tmp, octree_sources::recipes::castle_vox())?;
    std::fs::rename(&tmp, &vox)?;
    octree_sources::recipes::write_dicom(&dir.join("dicom"))?;
    std::fs::create_dir_all(dir.join("lidar"))?;
    octree_sources::recipes::write_city_lidar(&dir.join("city"), &dir.join("lidar"))?;
    for p in [vox, dir.join("dicom/ct_enhanced.dcm"), dir.join("lidar/city_lidar.laz")] {
        println!("{} ({} bytes)", p.display(), std::fs::metadata(&p)?.len());
    }
    Ok(())
}
