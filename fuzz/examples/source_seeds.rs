//! Seeds of the parser fuzz targets, from the fixtures:
//! `cargo run --manifest-path fuzz/Cargo.toml --example source_seeds -- fuzz/corpus`
//! writes `fuzz/corpus/{scene,nifti,pdb,netcdf,geojson}/`.

use std::io::Read;
use std::path::{Path, PathBuf};

fn gunzip(p: &Path) -> Vec<u8> {
    let mut out = Vec::new();
    let f = std::fs::File::open(p).expect("fixture");
    flate2::read::MultiGzDecoder::new(f).read_to_end(&mut out).expect("gzip fixture");
    out
}

fn main() {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "fuzz/corpus".into()));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let d = out.join(target);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), bytes).unwrap();
    };
    for e in std::fs::read_dir(root.join("fixtures/scenes")).unwrap() {
        let p = e.unwrap().path();
        put("scene", &p.file_name().unwrap().to_string_lossy(), &std::fs::read(&p).unwrap());
    }
    let nii = gunzip(&root.join("fixtures/data/colin27_t1_2mm.nii.gz"));
    put("nifti", "colin27_head", &nii[..4096.min(nii.len())]);
    let small: Vec<u8> = (0..24).map(|i| (i * 37 % 200) as u8).collect();
    put("nifti", "small_u8", &octree_sources::nifti::encode_nifti([4, 3, 2], [1.0, 2.0, 0.5], &octree_sources::nifti::NiftiData::U8(&small)));
    let pdb = String::from_utf8(gunzip(&root.join("fixtures/data/1a28.pdb.gz"))).unwrap();
    let head: String = pdb.lines().take(80).map(|l| format!("{l}\n")).collect();
    put("pdb", "1a28_head", head.as_bytes());
    put("netcdf", "levitus", &std::fs::read(root.join("fixtures/data/levitus_sea_of_japan.nc")).unwrap());
    put("geojson", "buildings", &std::fs::read(root.join("fixtures/data/city/buildings.geojson")).unwrap());
}
