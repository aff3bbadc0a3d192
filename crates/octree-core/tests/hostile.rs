//! Hostile `.oct` input (issue 14), by the classes:
//!
//! - **Aborts**: zstd decompression bombs (sections a few KB long that
//!   decode to gigabytes) are rejected before the reader allocates what
//!   they claim, by the frames' declared content size, by a capped
//!   streaming decode and by the node-mask checks made while decoding.
//! - **Progressive files**: every tree `--progressive` writes (empty and
//!   one-leaf trees included) reads back at every depth, and damage to any
//!   level is caught when the file is opened.
//!
//! The bombs are written by hand here: RLE blocks (RFC 8878 3.1.1.2) of
//! at most 128 KiB each, 4 bytes apiece, the largest expansion zstd allows.

use std::time::Instant;

use octree_core::storage::{HEADER_LEN, SECTION_HEADER_LEN, crc32};
use octree_core::{BuildOptions, ChannelSpec, ColourFilter, ErrorKind, Form, Sphere, Tree, build};

const OFF_DEPTH: usize = 13;
const OFF_N_NODES: usize = 56;
const OFF_N_LEAVES: usize = 64;
const OFF_FILE_LEN: usize = 72;
const OFF_HEADER_CRC: usize = 80;

/// A zstd frame of `total` copies of `byte` in RLE blocks of `block` bytes,
/// with the content size `declared` in its header when given.
fn rle_frame(byte: u8, total: u64, block: u32, declared: Option<u64>) -> Vec<u8> {
    assert!(block > 0 && block <= 128 * 1024);
    let mut f = vec![0x28, 0xB5, 0x2F, 0xFD];
    match declared {
        // Frame header descriptor: 8-byte content size, not single-segment;
        // window descriptor 2^(10 + 7) = 128 KiB.
        Some(n) => {
            f.extend_from_slice(&[0xC0, 0x38]);
            f.extend_from_slice(&n.to_le_bytes());
        }
        None => f.extend_from_slice(&[0x00, 0x38]),
    }
    let mut left = total;
    loop {
        let n = left.min(block as u64) as u32;
        left -= n as u64;
        let last = u32::from(left == 0);
        let h = last | (1 << 1) | (n << 3);
        f.extend_from_slice(&h.to_le_bytes()[..3]);
        f.push(byte);
        if left == 0 {
            return f;
        }
    }
}

/// A section as the file lays it out, CRC and all.
fn section(tag: &[u8; 4], decoded_len: u64, stored: &[u8]) -> Vec<u8> {
    let mut h = Vec::new();
    h.extend_from_slice(tag);
    h.extend_from_slice(&decoded_len.to_le_bytes());
    h.extend_from_slice(&(stored.len() as u64).to_le_bytes());
    let mut covered = h.clone();
    covered.extend_from_slice(stored);
    h.extend_from_slice(&crc32(&covered).to_le_bytes());
    h.extend_from_slice(stored);
    h
}

/// A small channel-less tree's header, edited to claim `n_nodes` nodes and
/// one leaf at depth 14, followed by one MASK section of `stored` bytes
/// declaring `4 * n_nodes` decoded bytes; lengths and CRCs are valid, so
/// only the content can give the file away.
fn bomb(n_nodes: u64, stored: &[u8]) -> Vec<u8> {
    let s = Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [1, 2, 3],
    };
    let t = build(
        &s,
        &BuildOptions {
            depth: 2,
            form: Form::Shell,
            channels: ChannelSpec::default(),
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap();
    let mut b = t.to_bytes()[..HEADER_LEN].to_vec();
    b[OFF_DEPTH] = 14;
    b[OFF_N_NODES..OFF_N_NODES + 8].copy_from_slice(&n_nodes.to_le_bytes());
    b[OFF_N_LEAVES..OFF_N_LEAVES + 8].copy_from_slice(&1u64.to_le_bytes());
    b.extend_from_slice(&section(b"MASK", 4 * n_nodes, stored));
    let len = b.len() as u64;
    b[OFF_FILE_LEN..OFF_FILE_LEN + 8].copy_from_slice(&len.to_le_bytes());
    let crc = crc32(&b[..OFF_HEADER_CRC]);
    b[OFF_HEADER_CRC..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
    b
}

/// The error's field and reason; panics unless `Corrupt`.
fn corrupt(bytes: &[u8]) -> (String, String) {
    match Tree::from_bytes(bytes).map(|_| ()).unwrap_err().kind() {
        ErrorKind::Corrupt { field, reason } => (field.clone(), reason.clone()),
        k => panic!("expected Corrupt, got {k:?}"),
    }
}

// 2^28 nodes: the MASK section decodes to 1 GiB.
const N: u64 = 1 << 28;

#[test]
fn abort_frame_content_size_disagreeing_with_the_section_is_refused_unread() {
    // The frame claims 64 bytes; the section claims 1 GiB.
    let f = rle_frame(0xFF, 4 * N, 64 * 1024, Some(64));
    let b = bomb(N, &f);
    let t0 = Instant::now();
    let (field, reason) = corrupt(&b);
    assert!(field.contains("zstd data of section MASK"), "{field}: {reason}");
    assert!(reason.contains("frames declare 64 bytes"), "{reason}");
    assert!(t0.elapsed().as_millis() < 200, "{:?}", t0.elapsed());
}

#[test]
fn abort_zero_bomb_is_refused_at_its_first_bytes() {
    // 64 KiB RLE blocks of zeros, no content size: 1 GiB from 64 KiB.
    let f = rle_frame(0, 4 * N, 64 * 1024, None);
    assert!(f.len() < 70_000);
    let b = bomb(N, &f);
    let t0 = Instant::now();
    let (field, reason) = corrupt(&b);
    assert_eq!(field, "tree");
    assert!(reason.starts_with("node 0:"), "{reason}");
    assert!(t0.elapsed().as_millis() < 200, "{:?}", t0.elapsed());
}

#[test]
fn abort_constant_byte_bomb_is_refused_at_the_second_plane() {
    // Every plane 0x01: a node whose one child is a leaf, then node 1 that
    // nobody points to. The child plane (N bytes) must be decoded first.
    let f = rle_frame(0x01, 4 * N, 64 * 1024, None);
    let (field, reason) = corrupt(&bomb(N, &f));
    assert_eq!(field, "tree");
    assert!(reason.starts_with("node 1: not a child"), "{reason}");
    // A chain (child 0x01, leaf 0x00): too deep after 13 levels.
    let mut f = rle_frame(0x01, N, 64 * 1024, None);
    f.extend(rle_frame(0x00, 3 * N, 64 * 1024, None));
    let (_, reason) = corrupt(&bomb(N, &f));
    assert!(reason.contains("below the depth limit 14"), "{reason}");
}

/// A zstd frame of raw blocks holding `bytes`, without a content size.
fn raw_frame(bytes: &[u8]) -> Vec<u8> {
    let mut f = vec![0x28, 0xB5, 0x2F, 0xFD, 0x00, 0x38];
    let mut chunks = bytes.chunks(100_000).peekable();
    if bytes.is_empty() {
        f.extend_from_slice(&1u32.to_le_bytes()[..3]);
    }
    while let Some(c) = chunks.next() {
        let last = u32::from(chunks.peek().is_none());
        f.extend_from_slice(&(last | ((c.len() as u32) << 3)).to_le_bytes()[..3]);
        f.extend_from_slice(c);
    }
    f
}

/// A real channel-less tree's file with its MASK section's stored bytes
/// replaced by `stored` (lengths and CRCs valid), and its decoded masks.
fn remask(stored: impl Fn(&[u8]) -> Vec<u8>) -> Vec<u8> {
    let s = Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [1, 2, 3],
    };
    let opts = BuildOptions {
        depth: 5,
        form: Form::Shell,
        channels: ChannelSpec::default(),
        ..Default::default()
    };
    let file = build(&s, &opts, &|_| {}).unwrap().to_bytes();
    let h = &file[HEADER_LEN..HEADER_LEN + SECTION_HEADER_LEN];
    let decoded_len = u64::from_le_bytes(h[4..12].try_into().unwrap());
    let stored_len = u64::from_le_bytes(h[12..20].try_into().unwrap()) as usize;
    let z = &file[HEADER_LEN + SECTION_HEADER_LEN..HEADER_LEN + SECTION_HEADER_LEN + stored_len];
    let masks = zstd::bulk::decompress(z, decoded_len as usize).unwrap();
    let mut b = file[..HEADER_LEN].to_vec();
    b.extend_from_slice(&section(b"MASK", decoded_len, &stored(&masks)));
    let len = b.len() as u64;
    b[OFF_FILE_LEN..OFF_FILE_LEN + 8].copy_from_slice(&len.to_le_bytes());
    let crc = crc32(&b[..OFF_HEADER_CRC]);
    b[OFF_HEADER_CRC..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn abort_data_longer_or_shorter_than_declared_is_refused() {
    // The real masks as raw blocks (no content size) read back: the
    // streaming path itself is right.
    assert!(Tree::from_bytes(&remask(raw_frame)).is_ok());
    // One byte more, or one less, than the section's decoded length.
    let (field, reason) = corrupt(&remask(|m| raw_frame(&[m, &[7]].concat())));
    assert!(field.contains("zstd data of section MASK"), "{field}: {reason}");
    assert!(reason.contains("more than"), "{reason}");
    let (field, reason) = corrupt(&remask(|m| raw_frame(&m[..m.len() - 1])));
    assert!(field.contains("zstd data of section MASK"), "{field}: {reason}");
    assert!(reason.contains("not"), "{reason}");
    // A second frame of 1 GiB of zeros after the real masks.
    let (field, reason) = corrupt(&remask(|m| [raw_frame(m), rle_frame(0, 1 << 30, 65536, None)].concat()));
    assert!(reason.contains("more than"), "{field}: {reason}");
    // Garbage where a frame belongs.
    let (field, reason) = corrupt(&remask(|_| vec![0x55; 4096]));
    assert!(field.contains("zstd data"), "{field}: {reason}");
}

fn one_leaf_or_empty(depth: u8, radius: f64) -> Tree {
    // A sphere far smaller than a voxel at the root is empty; a box filling
    // the root cube is one leaf.
    let s = Sphere {
        centre: [0.0; 3],
        radius,
        colour: [9, 9, 9],
    };
    build(
        &s,
        &BuildOptions {
            depth,
            form: Form::Volume,
            channels: ChannelSpec::default(),
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap()
}

#[test]
fn progressive_empty_and_small_trees_read_back_at_every_depth() {
    let dir = std::env::temp_dir().join(format!("octant-hostile-prog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.oct");
    let empty = |depth| {
        let frame = *one_leaf_or_empty(1, 1.0).frame();
        Tree::from_bfs(
            Form::Volume,
            depth,
            frame,
            octree_core::Root::Empty,
            &[],
            Default::default(),
        )
        .unwrap()
    };
    let leaf = |depth| {
        Tree::from_bfs(
            Form::Volume,
            depth,
            *one_leaf_or_empty(1, 1.0).frame(),
            octree_core::Root::Leaf(octree_core::NodeKind::InteriorVoxel),
            &[],
            Default::default(),
        )
        .unwrap()
    };
    let mut cases = 0;
    for depth in 0..=14u8 {
        let mut trees = vec![("empty", empty(depth)), ("one leaf", leaf(depth))];
        if (1..=4).contains(&depth) {
            trees.push(("sphere", one_leaf_or_empty(depth, 1.0)));
        }
        for (what, t) in trees {
            t.save_progressive(&p, ColourFilter::Mean).unwrap();
            let levels = Tree::progressive_levels(&p).unwrap().unwrap();
            assert_eq!(levels.len(), depth as usize + 1, "{what} at depth {depth}");
            for d in 0..=14u8 {
                let (got, _) = Tree::load_to_depth(&p, d)
                    .unwrap_or_else(|e| panic!("{what}, depth {depth}, --max-depth {d}: {e}"));
                let want = t.clone().with_aggregates(ColourFilter::Mean).truncated(d);
                assert_eq!(got.depth(), want.depth(), "{what} depth {depth} at {d}");
                assert_eq!(got.n_leaves(), want.n_leaves(), "{what} depth {depth} at {d}");
                cases += 1;
            }
            assert_eq!(Tree::load(&p).unwrap(), t, "{what} at depth {depth}");
        }
    }
    assert!(cases >= 15 * 15 * 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn progressive_damage_in_any_level_is_caught_on_open() {
    let t = one_leaf_or_empty(4, 1.0);
    let bytes = t.to_progressive_bytes(ColourFilter::Mean);
    let dir = std::env::temp_dir().join(format!("octant-hostile-prog-crc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.oct");
    std::fs::write(&p, &bytes).unwrap();
    let levels = Tree::progressive_levels(&p).unwrap().unwrap();
    for l in &levels {
        // A byte in the level's header and one in its last section's data.
        for at in [l.offset + 30, l.offset + l.len - 2] {
            let mut b = bytes.clone();
            b[at as usize] ^= 0x10;
            std::fs::write(&p, &b).unwrap();
            assert!(
                matches!(
                    Tree::from_bytes(&b).map(|_| ()).unwrap_err().kind(),
                    ErrorKind::Checksum { .. }
                ),
                "level {} byte {at}: whole-file read",
                l.depth
            );
            assert!(Tree::load(&p).is_err(), "level {} byte {at}", l.depth);
            // Reading to a depth checks every level's header and the whole
            // level it reads (the other levels' sections are not read).
            let header = at < l.offset + HEADER_LEN as u64;
            for d in 0..=4 {
                match Tree::load_to_depth(&p, d) {
                    Err(e) => assert!(
                        matches!(e.kind(), ErrorKind::Checksum { .. }),
                        "level {} byte {at}, --max-depth {d}: {e}",
                        l.depth
                    ),
                    Ok(_) => assert!(!header && d != l.depth, "level {} byte {at}, --max-depth {d}", l.depth),
                }
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A level of another form or frame than the file's other levels (its
/// header's checksum recomputed, so only the comparison can tell) is an
/// error on open, whatever depth is read (issue 38: a volume level in a
/// shell file was accepted).
#[test]
fn progressive_levels_of_another_form_or_frame_are_caught_on_open() {
    let t = build(
        &Sphere {
            centre: [0.0; 3],
            radius: 0.8,
            colour: [9; 3],
        },
        &BuildOptions {
            depth: 4,
            form: Form::Shell,
            ..BuildOptions::default()
        },
        &|_| {},
    )
    .unwrap();
    let bytes = t.to_progressive_bytes(ColourFilter::Mean);
    let dir = std::env::temp_dir().join(format!("octant-hostile-prog-form-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.oct");
    std::fs::write(&p, &bytes).unwrap();
    let levels = Tree::progressive_levels(&p).unwrap().unwrap();
    assert!(levels.len() > 2);
    // Header offsets: the form byte, the frame scale's lowest byte.
    let form_at = 12;
    let scale_at = 24;
    for l in &levels {
        for (at, what) in [(form_at, "Volume tree"), (scale_at, "another frame")] {
            let mut b = bytes.clone();
            let o = l.offset as usize;
            b[o + at] ^= 1;
            let crc = crc32(&b[o..o + OFF_HEADER_CRC]);
            b[o + OFF_HEADER_CRC..o + HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
            std::fs::write(&p, &b).unwrap();
            for d in 0..=4 {
                let e = Tree::load_to_depth(&p, d).expect_err("a foreign level");
                assert!(
                    matches!(e.kind(), ErrorKind::Corrupt { .. }) && e.to_string().contains("level"),
                    "level {} {what}, depth {d}: {e}",
                    l.depth
                );
            }
            let e = Tree::load(&p).expect_err("a foreign level");
            assert!(
                e.to_string().contains("level"),
                "level {} {what}, whole file: {e}",
                l.depth
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
