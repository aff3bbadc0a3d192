//! The `.oct` format: bit-identical round trips for every form and channel
//! layout, and a loader that turns every truncation, corruption and absurd
//! header into a typed error (never a panic, never a huge allocation).
//!
//! The container is re-read here from `docs/FORMAT.md` alone (header at
//! fixed offsets, sections walked by their lengths), so these tests also pin
//! the byte layout. Not here: the fuzz target (`fuzz/`), size and speed
//! figures (the report of the storage work, `docs/FORMAT.md`).

use std::path::{Path, PathBuf};

use octree_core::storage::{FORMAT_VERSION, HEADER_LEN, MAGIC, MAX_DECODED_BYTES, SECTION_HEADER_LEN, crc32};
use octree_core::{
    Aabb, BuildOptions, ChannelSpec, Channels, Class, ColourEncoding, Colours, Error, ErrorKind, Form, Frame,
    NormalEncoding, Normals, Root, Solid, Sphere, Surface, SurfaceEncoding, SurfaceFit, Surfaces, Tree, build,
};

// Header offsets from docs/FORMAT.md.
const OFF_VERSION: usize = 8;
const OFF_N_NODES: usize = 56;
const OFF_N_LEAVES: usize = 64;
const OFF_FILE_LEN: usize = 72;
const OFF_HEADER_CRC: usize = 80;

/// A sphere whose colour follows its normal in 4 steps per channel (at most
/// 64 colours, so a palette never falls back to RGB).
struct Painted(Sphere);

impl Solid for Painted {
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.0.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        let s = self.0.surface(b);
        let q = |c: f32| ((c * 0.5 + 0.5) * 3.0).round() as u8 * 85;
        Surface {
            normal: s.normal,
            colour: s.normal.map(q),
        }
    }
}

/// A painted unit sphere; `margin < 0` lets the root faces cut it, which
/// adds boundary terms.
fn sphere(depth: u8, form: Form, channels: ChannelSpec, margin: f64) -> Tree {
    let s = Painted(Sphere {
        centre: [0.5, -1.0, 2.0],
        radius: 1.0,
        colour: [0; 3],
    });
    let opts = BuildOptions {
        depth,
        form,
        channels,
        margin,
        ..Default::default()
    };
    let mut t = build(&s, &opts, &|_| {}).expect("valid build options");
    if channels.diffuse {
        let d = (0..t.n_leaves())
            .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
            .collect();
        t.set_diffuse(Some(d)).expect("one value per leaf");
    }
    assert_eq!(t.channel_spec(), channels);
    t
}

/// Every channel, palette colours, diffuse: the richest small file.
fn rich(depth: u8, form: Form) -> Tree {
    let spec = ChannelSpec {
        normal: Some(NormalEncoding::Oct32),
        colour: Some(ColourEncoding::Palette),
        diffuse: true,
        surface: None,
    };
    sphere(depth, form, spec, -0.05)
}

/// Round trip `tree` and check the result equals it and re-encodes to the
/// same bytes. Returns the bytes.
fn check(tree: &Tree) -> Vec<u8> {
    let bytes = tree.to_bytes();
    let back = Tree::from_bytes(&bytes).unwrap_or_else(|e| panic!("reload failed: {e}"));
    assert_eq!(&back, tree);
    assert!(
        back.to_bytes() == bytes,
        "re-encoding the reloaded tree changed the bytes"
    );
    bytes
}

fn kind(r: Result<Tree, Error>) -> ErrorKind {
    match r {
        Ok(_) => panic!("damaged bytes loaded as a tree"),
        Err(e) => {
            // Every error must display without panicking.
            let _ = e.to_string();
            match e.kind() {
                ErrorKind::NotOct => ErrorKind::NotOct,
                ErrorKind::Version(v) => ErrorKind::Version(*v),
                ErrorKind::Truncated { what } => ErrorKind::Truncated { what: what.clone() },
                ErrorKind::Checksum { section } => ErrorKind::Checksum {
                    section: section.clone(),
                },
                ErrorKind::Corrupt { field, reason } => ErrorKind::Corrupt {
                    field: field.clone(),
                    reason: reason.clone(),
                },
                other => panic!("unexpected error kind for a damaged file: {other:?}"),
            }
        }
    }
}

fn get_u64(b: &[u8], off: usize) -> u64 {
    u64::from_le_bytes(b[off..off + 8].try_into().unwrap())
}

fn put_u64(b: &mut [u8], off: usize, v: u64) {
    b[off..off + 8].copy_from_slice(&v.to_le_bytes());
}

/// Recompute the file length and header CRC after editing the header.
fn reseal_header(b: &mut [u8]) {
    let len = b.len() as u64;
    put_u64(b, OFF_FILE_LEN, len);
    let crc = crc32(&b[..OFF_HEADER_CRC]);
    b[OFF_HEADER_CRC..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
}

/// One section as the file lays it out.
struct Section {
    tag: [u8; 4],
    decoded: Vec<u8>,
}

/// Split a valid file into header and decoded sections.
fn unpack(b: &[u8]) -> (Vec<u8>, Vec<Section>) {
    let mut pos = HEADER_LEN;
    let mut out = Vec::new();
    while pos < b.len() {
        let h = &b[pos..pos + SECTION_HEADER_LEN];
        let decoded_len = get_u64(h, 4) as usize;
        let stored_len = get_u64(h, 12) as usize;
        let stored = &b[pos + SECTION_HEADER_LEN..pos + SECTION_HEADER_LEN + stored_len];
        let decoded = zstd::bulk::decompress(stored, decoded_len).unwrap();
        out.push(Section {
            tag: h[..4].try_into().unwrap(),
            decoded,
        });
        pos += SECTION_HEADER_LEN + stored_len;
    }
    (b[..HEADER_LEN].to_vec(), out)
}

/// Lay sections out again with fresh lengths and CRCs, so that the loader
/// gets past every checksum and must judge the content itself.
fn repack(header: &[u8], sections: &[Section]) -> Vec<u8> {
    let mut b = header.to_vec();
    for s in sections {
        let z = zstd::bulk::compress(&s.decoded, 1).unwrap();
        let mut h = Vec::with_capacity(SECTION_HEADER_LEN);
        h.extend_from_slice(&s.tag);
        h.extend_from_slice(&(s.decoded.len() as u64).to_le_bytes());
        h.extend_from_slice(&(z.len() as u64).to_le_bytes());
        let mut covered = h.clone();
        covered.extend_from_slice(&z);
        h.extend_from_slice(&crc32(&covered).to_le_bytes());
        b.extend_from_slice(&h);
        b.extend_from_slice(&z);
    }
    reseal_header(&mut b);
    b
}

/// A small deterministic generator (64-bit LCG, high bits out).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn round_trip_every_form_and_channel_layout() {
    let normals = [
        None,
        Some(NormalEncoding::F32x3),
        Some(NormalEncoding::Oct32),
        Some(NormalEncoding::Oct16),
    ];
    let colours = [None, Some(ColourEncoding::Rgb8), Some(ColourEncoding::Palette)];
    for form in [Form::Volume, Form::Shell] {
        for normal in normals {
            for colour in colours {
                for diffuse in [false, true] {
                    let spec = ChannelSpec {
                        normal,
                        colour,
                        diffuse,
                        // The surface planes with every normal encoding.
                        surface: (normal.is_some() && diffuse).then_some(SurfaceEncoding::Plane8),
                    };
                    let t = sphere(4, form, spec, -0.05);
                    assert!(t.n_leaves() > 100);
                    check(&t);
                }
            }
        }
    }
}

#[test]
fn round_trip_keeps_every_bit() {
    // Volume trees interleave interior and boundary leaves: the stored order
    // (boundary first) must be undone exactly.
    let t = rich(6, Form::Volume);
    let k = t.kind_counts();
    assert!(k.interior_voxel + k.interior_term > 0 && k.boundary_term > 0);
    check(&t);
    check(&t.to_shell());
    // Odd float bit patterns in normals and frame survive.
    let depth = 1;
    let masks = [octree_core::Masks {
        child: 0b1000_0011,
        leaf: 0b1000_0011,
        boundary: 0b1000_0001,
        term: 0b0000_0010,
    }];
    let normals = vec![
        [-0.0, f32::MIN_POSITIVE / 4.0, 1.0],
        [0.0, -1.0, f32::MAX],
        [1e-40, 0.5, -0.5],
    ];
    let frame = Frame::new(3.0e-7, [-0.0, 1e300, -2.5]).unwrap();
    let ch = Channels {
        normal: Some(Normals::F32x3(normals)),
        colour: Some(Colours::Rgb8(vec![[1, 2, 3], [4, 5, 6], [7, 8, 9]])),
        diffuse: Some(vec![0, 255, 128]),
        surface: None,
    };
    let t = Tree::from_bfs(Form::Volume, depth, frame, Root::Node, &masks, ch).unwrap();
    let b = check(&t);
    let back = Tree::from_bytes(&b).unwrap();
    let Some(Normals::F32x3(n)) = &back.channels().normal else {
        panic!("normals lost")
    };
    assert_eq!(n[0][0].to_bits(), (-0.0f32).to_bits());
    assert_eq!(back.frame().offset()[0].to_bits(), (-0.0f64).to_bits());
}

#[test]
fn round_trip_empty_and_root_leaf_trees() {
    let frame = Frame::new(2.0, [1.0, 2.0, 3.0]).unwrap();
    let all = |n: usize| Channels {
        normal: Some(Normals::Oct16(vec![7; n])),
        colour: Some(Colours::Palette {
            palette: if n == 0 { vec![] } else { vec![[9, 8, 7]] },
            index: vec![0; n],
        }),
        diffuse: Some(vec![200; n]),
        surface: Some(Surfaces {
            offsets: vec![100; n],
            fit: SurfaceFit {
                mean: 0.01,
                max: 0.02,
                planes: n as u64,
            },
        }),
    };
    for (form, depth, root, n) in [
        (Form::Shell, 0, Root::Empty, 0),
        (Form::Volume, 14, Root::Empty, 0),
        (Form::Volume, 0, Root::Leaf(octree_core::NodeKind::BoundaryTerm), 1),
        (Form::Volume, 3, Root::Leaf(octree_core::NodeKind::InteriorTerm), 1),
        (Form::Shell, 0, Root::Leaf(octree_core::NodeKind::BoundaryVoxel), 1),
    ] {
        for channels in [Channels::default(), all(n)] {
            let t = Tree::from_bfs(form, depth, frame, root, &[], channels).unwrap();
            let b = check(&t);
            // Header, six sections of at most a few dozen bytes each.
            assert!(b.len() < 340, "{} bytes for a tree without nodes", b.len());
        }
    }
    // A built tree of a solid outside its frame is empty too.
    let far = Sphere {
        centre: [-100.0; 3],
        radius: 1.0,
        colour: [0; 3],
    };
    let opts = BuildOptions {
        frame: Some(Frame::UNIT),
        ..Default::default()
    };
    let t = build(&far, &opts, &|_| {}).unwrap();
    assert_eq!(t.root(), Root::Empty);
    check(&t);
}

#[test]
fn header_is_laid_out_as_specified() {
    let t = rich(3, Form::Shell);
    let b = t.to_bytes();
    assert_eq!(&b[..8], &MAGIC);
    assert_eq!(
        u32::from_le_bytes(b[OFF_VERSION..OFF_VERSION + 4].try_into().unwrap()),
        FORMAT_VERSION
    );
    assert_eq!(get_u64(&b, OFF_N_NODES), t.nodes().len() as u64);
    assert_eq!(get_u64(&b, OFF_N_LEAVES), t.n_leaves() as u64);
    assert_eq!(get_u64(&b, OFF_FILE_LEN), b.len() as u64);
    let (_, sections) = unpack(&b);
    let tags: Vec<&[u8]> = sections.iter().map(|s| &s.tag[..]).collect();
    assert_eq!(tags, [&b"MASK"[..], b"NORM", b"PALT", b"COLR", b"DIFF"]);
    // Unpacking and repacking (another zstd level) gives the same tree.
    let (h, s) = unpack(&b);
    assert_eq!(Tree::from_bytes(&repack(&h, &s)).unwrap(), t);
}

#[test]
fn every_truncation_is_a_typed_error() {
    let b = rich(3, Form::Volume).to_bytes();
    assert!(b.len() > 400);
    for n in 0..b.len() {
        assert!(
            matches!(kind(Tree::from_bytes(&b[..n])), ErrorKind::Truncated { .. }),
            "prefix of {n} bytes"
        );
    }
    // The same prefixes with the header's length and CRC made to agree, so
    // the loader meets the cut inside a section.
    for n in HEADER_LEN..b.len() {
        let mut p = b[..n].to_vec();
        reseal_header(&mut p);
        match kind(Tree::from_bytes(&p)) {
            ErrorKind::Truncated { .. } | ErrorKind::Corrupt { .. } => {}
            k => panic!("prefix of {n} bytes: {k:?}"),
        }
    }
}

#[test]
fn single_byte_corruptions_are_caught_by_checksums() {
    let b = rich(3, Form::Volume).to_bytes();
    let mut rng = Lcg(0x5eed_0c7a);
    // Every byte once, then random places and values.
    let mut cases: Vec<(usize, u8)> = (0..b.len()).map(|i| (i, 1 + rng.below(255) as u8)).collect();
    cases.extend((0..2000).map(|_| (rng.below(b.len()), 1 + rng.below(255) as u8)));
    let mut checksum_hits = 0;
    for (pos, flip) in cases {
        let mut c = b.clone();
        c[pos] ^= flip;
        let k = kind(Tree::from_bytes(&c));
        match (pos, &k) {
            (0..8, ErrorKind::NotOct) => {}
            (8..12, ErrorKind::Version(_)) => {}
            (12..HEADER_LEN, ErrorKind::Checksum { section }) if section == "header" => {}
            // A section's stored length grown past the end of the file.
            (_, ErrorKind::Truncated { .. }) if pos >= HEADER_LEN => {}
            (_, ErrorKind::Checksum { section }) if pos >= HEADER_LEN && section != "header" => checksum_hits += 1,
            _ => panic!("byte {pos} ^ {flip:#04x}: {k:?}"),
        }
    }
    assert!(checksum_hits > 1500, "{checksum_hits}");
}

#[test]
fn corrupt_content_behind_valid_checksums_is_rejected_or_valid() {
    // Damage the decoded payloads, then re-seal every length and CRC: only
    // the loader's own validation (zstd aside) stands between the bytes and
    // a tree. Whatever loads must be a valid tree that round-trips.
    let mut rng = Lcg(42);
    let mut loaded = 0;
    for form in [Form::Volume, Form::Shell] {
        let b = rich(3, form).to_bytes();
        let (header, sections) = unpack(&b);
        for _ in 0..400 {
            let mut s: Vec<Section> = sections
                .iter()
                .map(|s| Section {
                    tag: s.tag,
                    decoded: s.decoded.clone(),
                })
                .collect();
            let mut h = header.clone();
            for _ in 0..1 + rng.below(3) {
                match rng.below(6) {
                    // A header field (anything after the version).
                    0 => h[12 + rng.below(OFF_FILE_LEN - 12)] ^= 1 << rng.below(8),
                    // A section's tag.
                    1 => {
                        let i = rng.below(s.len());
                        s[i].tag[rng.below(4)] ^= 1 << rng.below(8);
                    }
                    // A section's length.
                    2 => {
                        let i = rng.below(s.len());
                        let n = s[i].decoded.len();
                        s[i].decoded.truncate(rng.below(n + 1));
                        if rng.below(2) == 0 {
                            s[i].decoded.extend((0..1 + rng.below(9)).map(|_| rng.next() as u8));
                        }
                    }
                    // Content bytes.
                    _ => {
                        let i = rng.below(s.len());
                        if !s[i].decoded.is_empty() {
                            let j = rng.below(s[i].decoded.len());
                            s[i].decoded[j] ^= 1 << rng.below(8);
                        }
                    }
                }
            }
            let c = repack(&h, &s);
            match Tree::from_bytes(&c) {
                Ok(t) => {
                    loaded += 1;
                    check(&t);
                }
                Err(e) => match e.kind() {
                    ErrorKind::Corrupt { .. } | ErrorKind::Truncated { .. } => {}
                    k => panic!("{k:?}"),
                },
            }
        }
    }
    // Flipped diffuse, colour index or normal bits give valid trees; most
    // mask and header damage does not.
    assert!(loaded > 50 && loaded < 700, "{loaded}");
}

#[test]
fn absurd_headers_are_rejected_before_allocating() {
    let b = rich(3, Form::Shell).to_bytes();
    let (header, sections) = unpack(&b);
    let cases: [(u64, u64, &str); 5] = [
        (1 << 40, 1 << 40, "node count"),
        (u64::MAX, 1, "node count"),
        (1 << 30, 1 << 32, "leaf count"),
        // Plausible counts, but over the reader's limit in total (2^31 nodes
        // alone decode to 8 GiB of masks).
        ((1 << 31) - 1, (1 << 32) - 1, "node and leaf counts"),
        // Counts that pass the header checks but not the file's size.
        (1 << 26, 1 << 28, "stored length"),
    ];
    const { assert!(MAX_DECODED_BYTES < 4 * ((1 << 31) - 1)) };
    for (n_nodes, n_leaves, field_wanted) in cases {
        let mut h = header.clone();
        h[13] = 14; // depth
        put_u64(&mut h, OFF_N_NODES, n_nodes);
        put_u64(&mut h, OFF_N_LEAVES, n_leaves);
        let mut c = repack(&h, &sections);
        assert!(matches!(kind(Tree::from_bytes(&c)), ErrorKind::Corrupt { .. }));
        // Also claim the matching decoded length in the node-mask section
        // header, with a valid CRC: the loader must still refuse before
        // reserving gigabytes, from the stored length alone.
        let stored_len = get_u64(&c, HEADER_LEN + 12) as usize;
        put_u64(&mut c, HEADER_LEN + 4, n_nodes.wrapping_mul(4));
        let end = HEADER_LEN + SECTION_HEADER_LEN + stored_len;
        let mut covered = c[HEADER_LEN..HEADER_LEN + 20].to_vec();
        covered.extend_from_slice(&c[HEADER_LEN + SECTION_HEADER_LEN..end]);
        let crc = crc32(&covered);
        c[HEADER_LEN + 20..HEADER_LEN + 24].copy_from_slice(&crc.to_le_bytes());
        let t0 = std::time::Instant::now();
        match kind(Tree::from_bytes(&c)) {
            ErrorKind::Corrupt { field, reason } => {
                assert!(field.contains(field_wanted), "{field}: {reason}");
            }
            k => panic!("{k:?}"),
        }
        assert!(t0.elapsed().as_millis() < 500);
    }
}

#[test]
fn not_oct_and_version_errors() {
    assert!(matches!(
        kind(Tree::from_bytes(b"PK\x03\x04 a zip file")),
        ErrorKind::NotOct
    ));
    assert!(matches!(kind(Tree::from_bytes(b"")), ErrorKind::Truncated { .. }));
    let mut b = rich(2, Form::Shell).to_bytes();
    b[OFF_VERSION..OFF_VERSION + 4].copy_from_slice(&2u32.to_le_bytes());
    assert!(matches!(kind(Tree::from_bytes(&b)), ErrorKind::Version(2)));
    let mut b = rich(2, Form::Shell).to_bytes();
    b.push(0);
    assert!(matches!(kind(Tree::from_bytes(&b)), ErrorKind::Corrupt { .. }));
}

/// A fresh, empty folder under the system temp folder.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("octant-storage-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn save_and_load_through_the_file_system() {
    let dir = temp_dir("save");
    let path = dir.join("ball.oct");
    let t = rich(4, Form::Shell);
    let n = t.save(&path).unwrap();
    assert_eq!(n, std::fs::metadata(&path).unwrap().len());
    assert_eq!(entries(&dir), ["ball.oct"], "no temporary file is left behind");
    assert_eq!(Tree::load(&path).unwrap(), t);

    // Saving over an existing file replaces it whole.
    let u = rich(3, Form::Volume);
    u.save(&path).unwrap();
    assert_eq!(Tree::load(&path).unwrap(), u);
    assert_eq!(entries(&dir), ["ball.oct"]);

    // Errors name the file.
    let missing = dir.join("missing.oct");
    let e = Tree::load(&missing).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::Io(_)));
    assert_eq!(e.path(), Some(missing.as_path()));
    assert!(e.to_string().contains("missing.oct"), "{e}");

    let bad = dir.join("bad.oct");
    let mut b = u.to_bytes();
    let last = b.len() - 1;
    b[last] ^= 0x40;
    std::fs::write(&bad, &b).unwrap();
    let e = Tree::load(&bad).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::Checksum { .. }));
    assert_eq!(e.path(), Some(bad.as_path()));
    assert!(e.to_string().contains("bad.oct"), "{e}");

    // A folder that does not exist: an error naming the path, nothing made.
    let nowhere = dir.join("no-such-folder").join("x.oct");
    let e = t.save(&nowhere).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::Io(_)));
    assert_eq!(e.path(), Some(nowhere.as_path()));
    // A path that names a folder: the rename fails, the temporary file goes.
    let e = t.save(&dir).unwrap_err();
    assert_eq!(e.path(), Some(dir.as_path()));
    let sub = dir.join("sub.oct");
    std::fs::create_dir(&sub).unwrap();
    assert!(t.save(&sub).is_err());
    assert_eq!(entries(&dir), ["bad.oct", "ball.oct", "sub.oct"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bytes_are_deterministic_and_compact() {
    let t = sphere(
        6,
        Form::Shell,
        ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            colour: Some(ColourEncoding::Rgb8),
            diffuse: false,
            surface: None,
        },
        0.01,
    );
    let b = t.to_bytes();
    assert_eq!(b, t.to_bytes());
    // In memory: 12 bytes per node, 2 per normal and 3 per colour. The file
    // must be far smaller.
    let in_memory = t.memory().total();
    assert!(
        b.len() * 4 < in_memory,
        "{} bytes on disk for {in_memory} in memory",
        b.len()
    );
}
