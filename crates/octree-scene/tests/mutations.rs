//! The parsers on hostile bytes (issue 14, fuzzing beyond the `.oct`
//! loader), on the stable toolchain: every committed crash input of the
//! cargo-fuzz targets (`fixtures/fuzz/TARGET/`) and a bounded number of
//! mutations of seeds made from the fixtures, for each of the scene RON,
//! NIfTI, PDB, netCDF-3 (Levitus) and GeoJSON parsers. Each input must give
//! `Ok` or a typed error, never a panic (an allocation abort or a hang
//! fails the run too).
//!
//! The mutations are those of a byte fuzzer (bit flips, interesting bytes
//! and numbers, insertions, deletions, repeats, truncation), drawn from a
//! fixed seed so that a failure repeats; `OCTANT_MUTATIONS=N` draws N per
//! target instead of the default. The fuzz targets themselves
//! (`fuzz/fuzz_targets/`) run the same calls for as long as one likes.

use std::io::Read;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use octree_sources::{city, levitus, nifti, pdb};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn gunzip(path: &Path) -> Vec<u8> {
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_end(&mut out)
        .unwrap();
    out
}

/// xorshift64*: a small, fixed generator (the mutations must repeat).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-300",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e6",
    "-1e6",
    "4294967296",
    "-1",
    "18446744073709551616",
    "65535",
    "32768",
    "0.0",
    "1e30",
    "9999999999999999999999",
];
const BYTES: &[u8] = &[
    0, 0xff, 0x7f, 0x80, 1, b'9', b'-', b'.', b'e', b'(', b')', b'[', b']', b',', b'"', b'\n',
];

/// One to eight byte-fuzzer mutations of `seed`.
fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(8) {
        let at = rng.below(b.len() + 1);
        match rng.below(9) {
            0 if at < b.len() => b[at] ^= 1 << rng.below(8),
            1 if at < b.len() => b[at] = BYTES[rng.below(BYTES.len())],
            2 => {
                let n = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
                // Over a run of digits when there is one here.
                let end = (at..b.len())
                    .find(|&i| !(b[i].is_ascii_digit() || b[i] == b'.' || b[i] == b'-'))
                    .unwrap_or(b.len());
                b.splice(at..end, n.iter().copied());
            }
            3 => {
                let n = 1 + rng.below(16);
                let ins: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
                b.splice(at..at, ins);
            }
            4 if at < b.len() => {
                let end = (at + 1 + rng.below(64)).min(b.len());
                b.drain(at..end);
            }
            5 if at < b.len() => {
                let end = (at + 1 + rng.below(64)).min(b.len());
                let piece = b[at..end].to_vec();
                b.splice(at..at, piece);
            }
            6 => b.truncate(at),
            7 if b.len() >= 4 && at + 4 <= b.len() => {
                // A little-endian field set to an extreme.
                let v = [0u32, 1, 0x7fff_ffff, 0xffff_ffff, 0x8000_0000, 352][rng.below(6)];
                b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
            _ if at < b.len() => b[at] = rng.next() as u8,
            _ => b.push(rng.next() as u8),
        }
    }
    b
}

fn n_mutations(default: usize) -> usize {
    std::env::var("OCTANT_MUTATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Run `parse` on every committed crash input of `target`, every seed, and
/// `n` mutations of the seeds; fail naming the input that panicked.
fn run(target: &str, seeds: &[Vec<u8>], n: usize, parse: impl Fn(&[u8])) {
    let mut inputs: Vec<(String, Vec<u8>)> = Vec::new();
    let dir = root().join("fixtures/fuzz").join(target);
    if let Ok(entries) = std::fs::read_dir(&dir) {
        let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
        files.sort();
        for f in files {
            inputs.push((f.display().to_string(), std::fs::read(&f).unwrap()));
        }
    }
    for (i, s) in seeds.iter().enumerate() {
        inputs.push((format!("seed {i}"), s.clone()));
    }
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ target.len() as u64);
    for k in 0..n {
        let s = &seeds[k % seeds.len()];
        inputs.push((format!("mutation {k}"), mutate(s, &mut rng)));
    }
    for (name, bytes) in &inputs {
        if catch_unwind(AssertUnwindSafe(|| parse(bytes))).is_err() {
            let keep = std::env::temp_dir().join(format!("octant-{target}-crash.bin"));
            std::fs::write(&keep, bytes).unwrap();
            panic!("{target}: {name} panicked; its bytes are in {}", keep.display());
        }
    }
}

fn text(bytes: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(bytes)
}

#[test]
fn scene_ron() {
    let dir = root().join("fixtures/scenes");
    let mut seeds = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    for p in names {
        seeds.push(std::fs::read(&p).unwrap());
    }
    // Parsed as if in fixtures/scenes, so that its data paths resolve.
    let file = dir.join("fuzz.ron").display().to_string();
    run("scene", &seeds, n_mutations(3000), |b| {
        let _ = octree_scene::Scene::parse(&text(b), &file);
    });
}

#[test]
fn nifti() {
    let bytes: Vec<u8> = (0..4 * 3 * 2).map(|i| (i * 37 % 200) as u8).collect();
    let floats: Vec<f32> = (0..3 * 2 * 2).map(|i| i as f32 * 1.5 - 4.0).collect();
    let small = nifti::encode_nifti([4, 3, 2], [1.0, 2.0, 0.5], &nifti::NiftiData::U8(&bytes));
    let float = nifti::encode_nifti([3, 2, 2], [0.5, 0.5, 3.0], &nifti::NiftiData::F32(&floats));
    let head = gunzip(&root().join("fixtures/data/colin27_t1_2mm.nii.gz"));
    // The fixture's header with the first slices only (its dims then exceed the data).
    let seeds = vec![
        small.clone(),
        float,
        nifti::gzip(&small),
        head[..4096.min(head.len())].to_vec(),
    ];
    run("nifti", &seeds, n_mutations(3000), |b| {
        let _ = nifti::decode_nifti(b, "fuzz.nii");
    });
}

#[test]
fn pdb() {
    let full = gunzip(&root().join("fixtures/data/1a28.pdb.gz"));
    let text_all = String::from_utf8(full).unwrap();
    let atoms: String = text_all
        .lines()
        .filter(|l| l.starts_with("ATOM") || l.starts_with("HETATM"))
        .take(40)
        .map(|l| format!("{l}\n"))
        .collect();
    let head: String = text_all.lines().take(60).map(|l| format!("{l}\n")).collect();
    let seeds = vec![atoms.into_bytes(), head.into_bytes()];
    run("pdb", &seeds, n_mutations(3000), |b| {
        let _ = pdb::parse_pdb(&text(b), "fuzz.pdb");
    });
}

#[test]
fn netcdf() {
    let seeds = vec![std::fs::read(root().join("fixtures/data/levitus_sea_of_japan.nc")).unwrap()];
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("mutations-netcdf-{}.nc", std::process::id()));
    run("netcdf", &seeds, n_mutations(400), |b| {
        std::fs::write(&tmp, b).unwrap();
        let _ = levitus::read_levitus(&tmp, &levitus::SEA_OF_JAPAN);
    });
    let _ = std::fs::remove_file(&tmp);
}

#[test]
fn geojson() {
    let full = std::fs::read_to_string(root().join("fixtures/data/city/buildings.geojson")).unwrap();
    // The first two features, and the whole file.
    let v: serde_json::Value = serde_json::from_str(&full).unwrap();
    let mut small = v.clone();
    small["features"] = serde_json::Value::Array(v["features"].as_array().unwrap()[..2].to_vec());
    let seeds = vec![serde_json::to_vec(&small).unwrap(), full.into_bytes()];
    run("geojson", &seeds, n_mutations(2000), |b| {
        let _ = city::parse_buildings(&text(b), "fuzz.geojson");
    });
}
