//! The version-1 `.oct` image: a [`Tree`] to and from bytes.
//!
//! The byte-level specification is `docs/FORMAT.md`; this module is its only
//! implementation and the two must change together. In short: an 8-byte
//! magic, a format version, a fixed 84-byte header (form, depth, root,
//! channel layout, frame, counts, file length) with its own CRC-32, then one
//! section per stored array (node masks, then each channel), each a 24-byte
//! section header (id, decoded length, stored length, CRC-32) and a zstd
//! frame. Before compression every array is reordered and transformed so that
//! zstd sees long runs: masks are split into byte planes, channel values are
//! put boundary leaves first and delta-coded per component.
//!
//! Loading trusts nothing: every count and length is checked against the
//! header, the file size and hard limits before anything is allocated or
//! indexed, every checksum is verified before any payload is decompressed,
//! and the result goes through [`Tree::from_bfs`], which validates the
//! structure. Any fault is a typed [`Error`]; nothing here panics on input.
//!
//! Not here: the byte reader and CRC-32 (`bytes`), files (`file`), the
//! progressive container built of version-1 images (`progressive`, which
//! uses this module; this module knows nothing of it).

use super::bytes::{Crc32, Reader, crc32, le_u32, le_u64, truncated};
use crate::channel::{Channels, ColourEncoding, Colours, NormalEncoding, Normals};
use crate::error::{Error, ErrorKind};
use crate::frame::{Frame, MAX_DEPTH};
use crate::lod::{Aggregates, ColourFilter};
use crate::node::{Masks, NodeKind};
use crate::surface::{SurfaceEncoding, SurfaceFit, Surfaces};
use crate::tree::{Form, Root, Tree};

/// The first eight bytes of every `.oct` file.
///
/// Built like PNG's signature: the high-bit first byte catches 7-bit
/// channels, `\r\n` and the lone `\n` catch line-ending conversion, and `^Z`
/// stops `type` on old DOS consoles.
pub const MAGIC: [u8; 8] = *b"\x89OCT\r\n\x1a\n";

/// The format version this build writes and the only one it reads.
///
/// Policy (`docs/FORMAT.md`): any change to the bytes (header, sections,
/// transforms, limits a writer may rely on) increments it; readers reject
/// every version they do not know with [`ErrorKind::Version`].
pub const FORMAT_VERSION: u32 = 1;

/// Bytes in the fixed header, including magic, version and header CRC.
pub const HEADER_LEN: usize = 84;

/// Bytes in each section header.
pub const SECTION_HEADER_LEN: usize = 24;

/// The most decoded (decompressed) bytes a reader accepts in one file, summed
/// over all sections: 4 GiB. A limit of this reader, not of the format.
pub const MAX_DECODED_BYTES: u64 = 1 << 32;

/// The most decoded bytes one stored (compressed) byte may stand for.
///
/// A zstd block holds at most 128 KiB and costs at least 4 bytes (a 3-byte
/// block header and one RLE byte), and a frame adds a header of at least 6
/// bytes, so no valid frame expands by `2^15` or more. A section claiming
/// more is rejected before its buffer is allocated: a small file cannot make
/// the reader reserve a huge one.
pub const MAX_EXPANSION: u64 = 1 << 15;

/// zstd level used by [`Tree::to_bytes`] (see `docs/FORMAT.md` for the
/// measurements behind it).
pub const ZSTD_LEVEL: i32 = 7;

/// The most nodes `Tree::from_bfs` accepts.
const MAX_NODES: u64 = u32::MAX as u64 / 2;

const FORM_VOLUME: u8 = 0;
const FORM_SHELL: u8 = 1;

const ROOT_EMPTY: u8 = 0;
const ROOT_LEAF: u8 = 1;
const ROOT_NODE: u8 = 2;

const NORMAL_NONE: u8 = 0;
const NORMAL_F32X3: u8 = 1;
const NORMAL_OCT32: u8 = 2;
const NORMAL_OCT16: u8 = 3;

const COLOUR_NONE: u8 = 0;
const COLOUR_RGB8: u8 = 1;
const COLOUR_PALETTE: u8 = 2;
const SURFACE_NONE: u8 = 0;
const SURFACE_PLANE8: u8 = 1;
/// Bytes of the surface fit before the offsets: mean, max (`f32`), planes (`u64`).
const SURFACE_FIT_LEN: usize = 16;

/// The most colours in a palette.
const MAX_PALETTE: u16 = 256;

// Byte offsets of the header fields (the table in `docs/FORMAT.md`).
const OFF_VERSION: usize = 8;
const OFF_FILE_LEN: usize = 72;
const OFF_HEADER_CRC: usize = 80;
const _: () = assert!(OFF_HEADER_CRC + 4 == HEADER_LEN);

/// One stored array. Sections appear in the order of this enum, each exactly
/// when the header's channel layout says so.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SectionId {
    Masks,
    Normals,
    Palette,
    Colours,
    Diffuse,
    /// The surface planes: the fit (mean and max error as `f32`, planes as
    /// `u64`), then one offset code per leaf.
    Surface,
    /// Optional, always last: per-node aggregates (`lod`). Its presence is
    /// told by the section count alone, so files without it read as before.
    Aggregates,
}

impl SectionId {
    /// The four ASCII bytes that open the section header.
    fn tag(self) -> [u8; 4] {
        match self {
            SectionId::Masks => *b"MASK",
            SectionId::Normals => *b"NORM",
            SectionId::Palette => *b"PALT",
            SectionId::Colours => *b"COLR",
            SectionId::Diffuse => *b"DIFF",
            SectionId::Surface => *b"SURF",
            SectionId::Aggregates => *b"AGGR",
        }
    }

    /// The name used in errors.
    fn name(self) -> &'static str {
        match self {
            SectionId::Masks => "MASK (node masks)",
            SectionId::Normals => "NORM (normals)",
            SectionId::Palette => "PALT (palette)",
            SectionId::Colours => "COLR (colours)",
            SectionId::Diffuse => "DIFF (diffuse)",
            SectionId::Surface => "SURF (surface planes)",
            SectionId::Aggregates => "AGGR (node aggregates)",
        }
    }
}

/// Everything the fixed header says about a tree: enough to know which
/// sections follow and exactly how long each is once decoded.
///
/// Invariant (checked by [`Layout::check`] for read headers, true by
/// construction for written ones): the counts agree with the root and depth
/// and lie within the reader's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layout {
    form: Form,
    depth: u8,
    root: Root,
    normal: Option<NormalEncoding>,
    colour: Option<ColourEncoding>,
    diffuse: bool,
    surface: Option<SurfaceEncoding>,
    palette_len: u16,
    scale: f64,
    offset: [f64; 3],
    n_nodes: u64,
    n_leaves: u64,
}

impl Layout {
    fn of(tree: &Tree) -> Layout {
        let spec = tree.channel_spec();
        let palette_len = match &tree.channels().colour {
            Some(Colours::Palette { palette, .. }) => palette.len() as u16,
            _ => 0,
        };
        Layout {
            form: tree.form(),
            depth: tree.depth(),
            root: tree.root(),
            normal: spec.normal,
            colour: spec.colour,
            diffuse: spec.diffuse,
            surface: spec.surface,
            palette_len,
            scale: tree.frame().scale(),
            offset: tree.frame().offset(),
            n_nodes: tree.nodes().len() as u64,
            n_leaves: tree.n_leaves() as u64,
        }
    }

    /// The sections this layout calls for and the decoded length of each, in
    /// file order. O(1), at most five entries.
    fn sections(&self) -> Vec<(SectionId, u64)> {
        let n = self.n_leaves;
        let mut s = vec![(SectionId::Masks, 4 * self.n_nodes)];
        if let Some(enc) = self.normal {
            s.push((SectionId::Normals, n * enc.bytes() as u64));
        }
        match self.colour {
            None => {}
            Some(ColourEncoding::Rgb8) => s.push((SectionId::Colours, 3 * n)),
            Some(ColourEncoding::Palette) => {
                s.push((SectionId::Palette, 3 * self.palette_len as u64));
                s.push((SectionId::Colours, n));
            }
        }
        if self.diffuse {
            s.push((SectionId::Diffuse, n));
        }
        if let Some(enc) = self.surface {
            s.push((SectionId::Surface, SURFACE_FIT_LEN as u64 + n * enc.bytes() as u64));
        }
        s
    }

    /// Decoded length of the optional aggregates section: the filter byte,
    /// then per node a coverage byte, a normal (as the leaf normals are
    /// encoded) and an RGB colour (when the tree has colours). O(1).
    fn aggregates_len(&self) -> u64 {
        let per_node = 1 + self.normal.map_or(0, |e| e.bytes() as u64) + if self.colour.is_some() { 3 } else { 0 };
        1 + self.n_nodes * per_node
    }

    /// The header bytes, CRC included.
    fn write(&self, n_sections: u8, file_len: u64) -> [u8; HEADER_LEN] {
        let mut h = Vec::with_capacity(HEADER_LEN);
        h.extend_from_slice(&MAGIC);
        h.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        debug_assert_eq!(h.len(), OFF_VERSION + 4);
        h.push(match self.form {
            Form::Volume => FORM_VOLUME,
            Form::Shell => FORM_SHELL,
        });
        h.push(self.depth);
        let (root, root_kind) = match self.root {
            Root::Empty => (ROOT_EMPTY, 0),
            Root::Leaf(kind) => (ROOT_LEAF, kind as u8),
            Root::Node => (ROOT_NODE, 0),
        };
        h.push(root);
        h.push(root_kind);
        h.push(match self.normal {
            None => NORMAL_NONE,
            Some(NormalEncoding::F32x3) => NORMAL_F32X3,
            Some(NormalEncoding::Oct32) => NORMAL_OCT32,
            Some(NormalEncoding::Oct16) => NORMAL_OCT16,
        });
        h.push(match self.colour {
            None => COLOUR_NONE,
            Some(ColourEncoding::Rgb8) => COLOUR_RGB8,
            Some(ColourEncoding::Palette) => COLOUR_PALETTE,
        });
        h.push(self.diffuse as u8);
        h.push(n_sections);
        h.extend_from_slice(&self.palette_len.to_le_bytes());
        h.push(match self.surface {
            None => SURFACE_NONE,
            Some(SurfaceEncoding::Plane8) => SURFACE_PLANE8,
        });
        h.push(0);
        h.extend_from_slice(&self.scale.to_le_bytes());
        for o in self.offset {
            h.extend_from_slice(&o.to_le_bytes());
        }
        h.extend_from_slice(&self.n_nodes.to_le_bytes());
        h.extend_from_slice(&self.n_leaves.to_le_bytes());
        debug_assert_eq!(h.len(), OFF_FILE_LEN);
        h.extend_from_slice(&file_len.to_le_bytes());
        let crc = crc32(&h);
        h.extend_from_slice(&crc.to_le_bytes());
        let mut out = [0u8; HEADER_LEN];
        out.copy_from_slice(&h);
        out
    }

    /// Parse the header fields after magic and version (which the caller has
    /// checked, with the header CRC) and check them against each other and
    /// the reader's limits. Returns the layout, the section count and the
    /// recorded file length.
    fn read(r: &mut Reader<'_>) -> Result<(Layout, u8, u64), Error> {
        let form = match r.u8("form")? {
            FORM_VOLUME => Form::Volume,
            FORM_SHELL => Form::Shell,
            v => return Err(Error::corrupt("form", format!("unknown code {v}"))),
        };
        let depth = r.u8("depth")?;
        if depth > MAX_DEPTH {
            return Err(Error::corrupt(
                "depth",
                format!("{depth} exceeds the maximum {MAX_DEPTH}"),
            ));
        }
        let root_code = r.u8("root")?;
        let kind_code = r.u8("root leaf kind")?;
        let root = match (root_code, kind_code) {
            (ROOT_EMPTY, 0) => Root::Empty,
            (ROOT_NODE, 0) => Root::Node,
            (ROOT_LEAF, k) => match NodeKind::from_code(k) {
                Some(kind) if kind.is_leaf() => Root::Leaf(kind),
                _ => return Err(Error::corrupt("root leaf kind", format!("{k} is not a leaf kind"))),
            },
            (ROOT_EMPTY | ROOT_NODE, k) => {
                return Err(Error::corrupt(
                    "root leaf kind",
                    format!("{k} given for a root that is no leaf"),
                ));
            }
            (v, _) => return Err(Error::corrupt("root", format!("unknown code {v}"))),
        };
        let normal = match r.u8("normal encoding")? {
            NORMAL_NONE => None,
            NORMAL_F32X3 => Some(NormalEncoding::F32x3),
            NORMAL_OCT32 => Some(NormalEncoding::Oct32),
            NORMAL_OCT16 => Some(NormalEncoding::Oct16),
            v => return Err(Error::corrupt("normal encoding", format!("unknown code {v}"))),
        };
        let colour = match r.u8("colour encoding")? {
            COLOUR_NONE => None,
            COLOUR_RGB8 => Some(ColourEncoding::Rgb8),
            COLOUR_PALETTE => Some(ColourEncoding::Palette),
            v => return Err(Error::corrupt("colour encoding", format!("unknown code {v}"))),
        };
        let diffuse = match r.u8("diffuse")? {
            0 => false,
            1 => true,
            v => return Err(Error::corrupt("diffuse", format!("{v} is neither 0 nor 1"))),
        };
        let n_sections = r.u8("section count")?;
        let palette_len = r.u16("palette length")?;
        let surface = match r.u8("surface encoding")? {
            SURFACE_NONE => None,
            SURFACE_PLANE8 => Some(SurfaceEncoding::Plane8),
            v => return Err(Error::corrupt("surface encoding", format!("unknown code {v}"))),
        };
        if surface.is_some() && normal.is_none() {
            return Err(Error::corrupt(
                "surface encoding",
                "a surface channel without the normal channel its planes use",
            ));
        }
        let reserved = r.u8("reserved")?;
        if reserved != 0 {
            return Err(Error::corrupt(
                "reserved",
                format!("{reserved:#04x} where 0 is required"),
            ));
        }
        let scale = r.f64("frame scale")?;
        let offset = [r.f64("frame offset")?, r.f64("frame offset")?, r.f64("frame offset")?];
        let n_nodes = r.u64("node count")?;
        let n_leaves = r.u64("leaf count")?;
        let file_len = r.u64("file length")?;
        let layout = Layout {
            form,
            depth,
            root,
            normal,
            colour,
            diffuse,
            surface,
            palette_len,
            scale,
            offset,
            n_nodes,
            n_leaves,
        };
        layout.check()?;
        Ok((layout, n_sections, file_len))
    }

    /// Check the counts against the root, the depth and the reader's limits,
    /// so that nothing sized by them can be absurd. O(1).
    fn check(&self) -> Result<(), Error> {
        let (n_nodes, n_leaves) = (self.n_nodes, self.n_leaves);
        match self.root {
            Root::Empty if n_nodes != 0 || n_leaves != 0 => {
                return Err(Error::corrupt(
                    "node and leaf counts",
                    format!("{n_nodes} nodes and {n_leaves} leaves under an empty root"),
                ));
            }
            Root::Leaf(_) if n_nodes != 0 || n_leaves != 1 => {
                return Err(Error::corrupt(
                    "node and leaf counts",
                    format!("{n_nodes} nodes and {n_leaves} leaves under a leaf root (0 and 1 required)"),
                ));
            }
            Root::Node => {
                // A full tree of nodes above the depth limit holds
                // (8^depth - 1) / 7 nodes; each node adds at most seven
                // children to the one slot it fills.
                // `depth <= MAX_DEPTH = 14` (checked when read), so 8^depth
                // fits easily.
                let full = (8u64.pow(self.depth.min(MAX_DEPTH) as u32) - 1) / 7;
                let max_nodes = full.min(MAX_NODES);
                if n_nodes == 0 || n_nodes > max_nodes {
                    return Err(Error::corrupt(
                        "node count",
                        format!("{n_nodes} nodes (1..={max_nodes} possible at depth {})", self.depth),
                    ));
                }
                let max_leaves = (7 * n_nodes + 1).min(u32::MAX as u64);
                if n_leaves == 0 || n_leaves > max_leaves {
                    return Err(Error::corrupt(
                        "leaf count",
                        format!("{n_leaves} leaves for {n_nodes} nodes (1..={max_leaves} possible)"),
                    ));
                }
            }
            _ => {}
        }
        match self.colour {
            Some(ColourEncoding::Palette) if self.palette_len > MAX_PALETTE => {
                return Err(Error::corrupt(
                    "palette length",
                    format!("{} colours (at most {MAX_PALETTE})", self.palette_len),
                ));
            }
            Some(ColourEncoding::Palette) => {}
            _ if self.palette_len != 0 => {
                return Err(Error::corrupt(
                    "palette length",
                    format!("{} colours without a palette colour channel", self.palette_len),
                ));
            }
            _ => {}
        }
        // Counts are below 2^32, so this sum cannot overflow.
        let total: u64 = self.sections().iter().map(|s| s.1).sum();
        if total > MAX_DECODED_BYTES {
            return Err(Error::corrupt(
                "node and leaf counts",
                format!("{total} decoded bytes exceed this reader's limit of {MAX_DECODED_BYTES}"),
            ));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Writing

pub(super) fn encode(tree: &Tree, level: i32) -> Vec<u8> {
    let layout = Layout::of(tree);
    let masks = tree.masks();
    let order = LeafOrder::of(tree.root(), &masks, tree.n_leaves() as usize)
        .expect("a valid tree's masks name exactly its leaves");
    let ch = tree.channels();
    let mut payloads: Vec<(SectionId, Vec<u8>)> = vec![(SectionId::Masks, encode_masks(&masks))];
    if let Some(n) = &ch.normal {
        payloads.push((SectionId::Normals, encode_normals(n, &order)));
    }
    match &ch.colour {
        None => {}
        Some(Colours::Rgb8(v)) => payloads.push((SectionId::Colours, delta_planes(&order.apply(v)))),
        Some(Colours::Palette { palette, index }) => {
            payloads.push((SectionId::Palette, palette.iter().flatten().copied().collect()));
            payloads.push((SectionId::Colours, delta_planes(&order.apply(index).map_into())));
        }
    }
    if let Some(d) = &ch.diffuse {
        payloads.push((SectionId::Diffuse, delta_planes(&order.apply(d).map_into())));
    }
    if let Some(sf) = &ch.surface {
        let mut p = Vec::with_capacity(SURFACE_FIT_LEN + sf.offsets.len());
        p.extend_from_slice(&sf.fit.mean.to_le_bytes());
        p.extend_from_slice(&sf.fit.max.to_le_bytes());
        p.extend_from_slice(&sf.fit.planes.to_le_bytes());
        p.extend_from_slice(&delta_planes(&order.apply(&sf.offsets).map_into()));
        payloads.push((SectionId::Surface, p));
    }
    debug_assert_eq!(
        payloads.iter().map(|(id, p)| (*id, p.len() as u64)).collect::<Vec<_>>(),
        layout.sections()
    );
    if let Some(a) = tree.aggregates() {
        payloads.push((SectionId::Aggregates, encode_aggregates(a)));
        debug_assert_eq!(payloads.last().map(|p| p.1.len() as u64), Some(layout.aggregates_len()));
    }

    let mut zc = zstd::bulk::Compressor::new(level).expect("a valid zstd level");
    let stored: Vec<(SectionId, u64, Vec<u8>)> = payloads
        .into_iter()
        .map(|(id, p)| {
            let z = zc.compress(&p).expect("zstd compresses an in-memory buffer");
            debug_assert!((p.len() as u64) < (z.len() as u64).max(1) * MAX_EXPANSION);
            (id, p.len() as u64, z)
        })
        .collect();
    let file_len = HEADER_LEN + stored.iter().map(|s| SECTION_HEADER_LEN + s.2.len()).sum::<usize>();
    let mut out = Vec::with_capacity(file_len);
    out.extend_from_slice(&layout.write(stored.len() as u8, file_len as u64));
    for (id, decoded_len, z) in &stored {
        let mut h = [0u8; SECTION_HEADER_LEN];
        h[0..4].copy_from_slice(&id.tag());
        h[4..12].copy_from_slice(&decoded_len.to_le_bytes());
        h[12..20].copy_from_slice(&(z.len() as u64).to_le_bytes());
        let crc = Crc32::new().update(&h[..20]).update(z).finish();
        h[20..24].copy_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(&h);
        out.extend_from_slice(z);
    }
    debug_assert_eq!(out.len(), file_len);
    out
}

/// The filter code, the coverage plane, the normals as the leaf normals are
/// coded (node order, no reordering) and the colours as delta-coded planes.
fn encode_aggregates(a: &Aggregates) -> Vec<u8> {
    let identity = LeafOrder {
        boundary: Vec::new(),
        n_boundary: a.len(),
    };
    let mut out = vec![a.filter().code()];
    out.extend_from_slice(a.coverages());
    if let Some(n) = a.normals() {
        out.extend(encode_normals(n, &identity));
    }
    if let Some(c) = a.colours() {
        out.extend(delta_planes(c));
    }
    out
}

/// Four byte planes: every node's child mask, then leaf masks, then
/// `leaf ^ boundary` (zero in a shell), then term masks.
fn encode_masks(masks: &[Masks]) -> Vec<u8> {
    let mut out = Vec::with_capacity(masks.len() * 4);
    out.extend(masks.iter().map(|m| m.child));
    out.extend(masks.iter().map(|m| m.leaf));
    out.extend(masks.iter().map(|m| m.leaf ^ m.boundary));
    out.extend(masks.iter().map(|m| m.term));
    out
}

fn encode_normals(n: &Normals, order: &LeafOrder) -> Vec<u8> {
    match n {
        // Per component: zigzag differences of the bit patterns (as
        // integers, so neighbouring values differ in the low bytes only),
        // split into byte planes, low byte first. On spheres with an
        // off-centre frame this beat raw, interleaved, XOR-coded and plain
        // byte-plane layouts (see FORMAT.md).
        Normals::F32x3(v) => {
            let v = order.apply(v);
            let mut out = Vec::with_capacity(v.len() * 12);
            for c in 0..3 {
                let comp: Vec<u32> = v.iter().map(|n| n[c].to_bits()).collect();
                let zz = zigzag_delta_u32(&comp);
                for shift in [0, 8, 16, 24] {
                    out.extend(zz.iter().map(|&z| (z >> shift) as u8));
                }
            }
            out
        }
        Normals::Oct32(v) => {
            let v = order.apply(v);
            let mut out = Vec::with_capacity(v.len() * 4);
            for shift in [16, 0] {
                let comp: Vec<u16> = v.iter().map(|&x| (x >> shift) as u16).collect();
                let zz = zigzag_delta_u16(&comp);
                out.extend(zz.iter().map(|&z| z as u8));
                out.extend(zz.iter().map(|&z| (z >> 8) as u8));
            }
            out
        }
        Normals::Oct16(v) => {
            let uv: Vec<[u8; 2]> = order.apply(v).iter().map(|&x| [(x >> 8) as u8, x as u8]).collect();
            delta_planes(&uv)
        }
    }
}

/// Byte planes of `N`-byte records, each plane delta-coded: byte `k` of
/// record `i` is stored as `v[i][k] - v[i - 1][k]` (wrapping; `v[-1] = 0`).
fn delta_planes<const N: usize>(v: &[[u8; N]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(v.len() * N);
    for k in 0..N {
        let mut prev = 0u8;
        out.extend(v.iter().map(|x| {
            let d = x[k].wrapping_sub(prev);
            prev = x[k];
            d
        }));
    }
    out
}

/// Wrapping differences with the previous value, zigzag-mapped so that small
/// negative steps become small codes (`0, -1, 1, -2` -> `0, 1, 2, 3`).
fn zigzag_delta_u16(v: &[u16]) -> Vec<u16> {
    let mut prev = 0u16;
    v.iter()
        .map(|&x| {
            let d = x.wrapping_sub(prev) as i16;
            prev = x;
            ((d << 1) ^ (d >> 15)) as u16
        })
        .collect()
}

/// [`zigzag_delta_u16`] for 32-bit values.
fn zigzag_delta_u32(v: &[u32]) -> Vec<u32> {
    let mut prev = 0u32;
    v.iter()
        .map(|&x| {
            let d = x.wrapping_sub(prev) as i32;
            prev = x;
            ((d << 1) ^ (d >> 31)) as u32
        })
        .collect()
}

// ---------------------------------------------------------------------------
// Reading

/// A version-1 image only (the progressive container's levels).
pub(crate) fn decode(bytes: &[u8]) -> Result<Tree, Error> {
    let (layout, raw) = check_image(bytes)?;
    inflate_image(layout, raw)
}

/// The header of a version-1 image, checked (magic, version, CRC, fields):
/// its tree depth and the file length it records. `bytes` may be just the
/// first [`HEADER_LEN`] bytes (the progressive reader checks every level's
/// header this way without reading the level).
pub(crate) fn check_header(bytes: &[u8]) -> Result<(u8, u64), Error> {
    let (layout, _, file_len, _) = read_header(bytes)?;
    Ok((layout.depth, file_len))
}

/// Check a version-1 image as [`decode`] does but without decompressing
/// anything: header, lengths, every section's CRC and zstd frame headers.
pub(crate) fn check_crcs(bytes: &[u8]) -> Result<(), Error> {
    check_image(bytes).map(|_| ())
}

fn read_header(bytes: &[u8]) -> Result<(Layout, u8, u64, Reader<'_>), Error> {
    let mut r = Reader::new(bytes);
    if bytes.len() < MAGIC.len() {
        return Err(if MAGIC.starts_with(bytes) {
            truncated("magic")
        } else {
            Error::new(ErrorKind::NotOct)
        });
    }
    if r.take(MAGIC.len(), "magic")? != MAGIC {
        return Err(Error::new(ErrorKind::NotOct));
    }
    let version = r.u32("format version")?;
    if version != FORMAT_VERSION {
        return Err(Error::new(ErrorKind::Version(version)));
    }
    let header = bytes.get(..HEADER_LEN).ok_or_else(|| truncated("header"))?;
    let (covered, crc) = header.split_at(OFF_HEADER_CRC);
    if crc32(covered) != le_u32(crc) {
        return Err(Error::new(ErrorKind::Checksum {
            section: "header".into(),
        }));
    }
    let (layout, n_sections, file_len) = Layout::read(&mut r)?;
    r.u32("header checksum")?;
    debug_assert_eq!(r.pos, HEADER_LEN);
    Ok((layout, n_sections, file_len, r))
}

/// Everything of a version-1 image checked but the content of its sections:
/// header, file length, section count, and every section's framing, CRC,
/// id, lengths and zstd frame headers. Nothing is decompressed; cost: one
/// CRC pass over the bytes.
fn check_image(bytes: &[u8]) -> Result<(Layout, Vec<RawSection<'_>>), Error> {
    let (layout, n_sections, file_len, mut r) = read_header(bytes)?;
    let len = bytes.len() as u64;
    if file_len > len {
        return Err(truncated(&format!("the sections ({len} of {file_len} bytes present)")));
    }
    if file_len < len {
        return Err(Error::corrupt(
            "file length",
            format!(
                "{} trailing bytes after the {file_len} the header records",
                len - file_len
            ),
        ));
    }
    let expected = layout.sections();
    // One more section than the channel layout calls for is the optional
    // aggregates section.
    let with_aggregates = n_sections as usize == expected.len() + 1;
    if n_sections as usize != expected.len() && !with_aggregates {
        return Err(Error::corrupt(
            "section count",
            format!("{n_sections} where the channel layout calls for {}", expected.len()),
        ));
    }

    // Every section's framing and CRC is checked before anything is
    // decompressed; then the masks are decoded and must name exactly the
    // header's leaf count before any channel (sized by that count) is.
    let mut raw = Vec::with_capacity(expected.len() + 1);
    for &(id, want_len) in &expected {
        raw.push(read_section(&mut r, id, want_len)?);
    }
    if with_aggregates {
        // At most 16 bytes per node, and nodes are bounded by the header
        // check; `inflate` bounds the buffer by what the data yields too.
        raw.push(read_section(&mut r, SectionId::Aggregates, layout.aggregates_len())?);
    }
    if r.remaining() != 0 {
        return Err(Error::corrupt(
            "file length",
            format!("{} bytes after the last section", r.remaining()),
        ));
    }
    Ok((layout, raw))
}

/// Decompress and decode the sections [`check_image`] checked.
fn inflate_image(layout: Layout, raw: Vec<RawSection<'_>>) -> Result<Tree, Error> {
    let n_channel_sections = layout.sections().len() - 1;
    let mut raw = raw.into_iter();
    let mask_section = raw.next().expect("MASK is always the first section");
    let n_nodes = layout.n_nodes as usize;
    let mask_bytes = inflate(&mask_section, mask_prefix_check(n_nodes, layout.depth))?;
    let masks = decode_masks(&mask_bytes);
    drop(mask_bytes);
    let order = LeafOrder::of(layout.root, &masks, layout.n_leaves as usize)?;
    let mut payloads = Vec::with_capacity(n_channel_sections);
    for s in raw.by_ref().take(n_channel_sections) {
        payloads.push(inflate(&s, |_: &[u8], _| Ok(()))?);
    }
    let agg_payload = match raw.next() {
        Some(s) => Some(inflate(&s, |_: &[u8], _| Ok(()))?),
        None => None,
    };

    let mut payloads = payloads.into_iter();
    let mut next = || payloads.next().unwrap_or_default();
    let mut channels = Channels::default();
    if let Some(enc) = layout.normal {
        channels.normal = Some(decode_normals(enc, &next(), &order));
    }
    match layout.colour {
        None => {}
        Some(ColourEncoding::Rgb8) => {
            channels.colour = Some(Colours::Rgb8(order.unapply(&undelta_planes::<3>(&next()))));
        }
        Some(ColourEncoding::Palette) => {
            let palette = records::<3>(&next());
            let index = order.unapply(&undelta_planes::<1>(&next())).map_from();
            channels.colour = Some(Colours::Palette { palette, index });
        }
    }
    if layout.diffuse {
        channels.diffuse = Some(order.unapply(&undelta_planes::<1>(&next())).map_from());
    }
    if layout.surface.is_some() {
        let p = next();
        if p.len() < SURFACE_FIT_LEN {
            return Err(Error::corrupt("surface fit", format!("{} bytes", p.len())));
        }
        let (fit, codes) = p.split_at(SURFACE_FIT_LEN);
        let f32_at = |i: usize| f32::from_le_bytes([fit[i], fit[i + 1], fit[i + 2], fit[i + 3]]);
        let fit = SurfaceFit {
            mean: f32_at(0),
            max: f32_at(4),
            planes: u64::from_le_bytes(fit[8..16].try_into().expect("16 fit bytes")),
        };
        if !(fit.mean.is_finite() && fit.max.is_finite() && fit.mean >= 0.0 && fit.max >= fit.mean)
            || fit.planes > layout.n_leaves
        {
            return Err(Error::corrupt(
                "surface fit",
                format!(
                    "mean {} max {} over {} planes is not a fit",
                    fit.mean, fit.max, fit.planes
                ),
            ));
        }
        let offsets = order.unapply(&undelta_planes::<1>(codes)).map_from();
        channels.surface = Some(Surfaces { offsets, fit });
    }
    let frame = Frame::new(layout.scale, layout.offset).ok_or_else(|| {
        Error::corrupt(
            "frame",
            format!(
                "scale {} and offset {:?}: the scale must be finite and positive, the offset finite",
                layout.scale, layout.offset
            ),
        )
    })?;
    let mut tree =
        Tree::from_bfs(layout.form, layout.depth, frame, layout.root, &masks, channels).map_err(|e| {
            match e.kind() {
                ErrorKind::Invalid(msg) => Error::corrupt("tree", msg.clone()),
                _ => e,
            }
        })?;
    if let Some(p) = agg_payload {
        let a = decode_aggregates(&layout, &p)?;
        a.check(&tree)
            .map_err(|e| Error::corrupt("aggregates", e.to_string()))?;
        tree.set_aggregates(Some(a));
    }
    Ok(tree)
}

/// Inverse of [`encode_aggregates`]; `b` has the length
/// `Layout::aggregates_len` calls for (checked by [`read_section`]).
fn decode_aggregates(layout: &Layout, b: &[u8]) -> Result<Aggregates, Error> {
    let n = layout.n_nodes as usize;
    let (code, rest) = b.split_at(1.min(b.len()));
    let filter = code
        .first()
        .and_then(|&c| ColourFilter::from_code(c))
        .ok_or_else(|| Error::corrupt("aggregates", format!("unknown colour filter {code:?}")))?;
    let (coverage, mut rest) = rest.split_at(n.min(rest.len()));
    let identity = LeafOrder {
        boundary: Vec::new(),
        n_boundary: n,
    };
    let normal = layout.normal.map(|enc| {
        let (nb, r) = rest.split_at((n * enc.bytes()).min(rest.len()));
        rest = r;
        decode_normals(enc, nb, &identity)
    });
    let colour = layout.colour.map(|_| undelta_planes::<3>(rest));
    Ok(Aggregates::from_parts(filter, coverage.to_vec(), normal, colour))
}

/// The checks on the node masks that can be made while they decode (the
/// first two byte planes: child masks, then leaf masks), so that masks that
/// cannot be a tree are rejected after the first bytes that show it, not
/// after gigabytes: every node has a child; each leaf mask lies within its
/// child mask; node `i` is a child of an earlier node (breadth-first
/// order); no more nodes than the header's `n_nodes`; and no intermediate
/// node below `depth - 1`. `Tree::from_bfs` checks all of this again (and
/// more) on the whole tree; these are a subset, so no valid file fails here.
fn mask_prefix_check(n_nodes: usize, depth: u8) -> impl FnMut(&[u8], usize) -> Result<(), Error> {
    let depth = depth as usize;
    let (mut reached, mut level, mut level_end) = (1usize, 0usize, 1usize);
    move |done, from| {
        let bad = |i: usize, why: &str| Err(Error::corrupt("tree", format!("node {i}: {why}")));
        for (i, &child) in done.iter().enumerate().take(n_nodes).skip(from) {
            if child == 0 {
                return bad(i, "masks do not nest or the node is empty");
            }
        }
        for k in from.max(n_nodes)..done.len().min(2 * n_nodes) {
            let i = k - n_nodes;
            let (child, leaf) = (done[i], done[k]);
            if i == level_end {
                level += 1;
                level_end = reached;
            }
            if i >= reached {
                return bad(i, "not a child of an earlier node (breadth-first order)");
            }
            if leaf & !child != 0 {
                return bad(i, "masks do not nest or the node is empty");
            }
            let inner = (child & !leaf).count_ones() as usize;
            if inner > 0 && level + 2 > depth {
                return bad(i, &format!("has child nodes below the depth limit {depth}"));
            }
            reached += inner;
            if reached > n_nodes {
                return bad(i, &format!("its children pass the header's {n_nodes} nodes"));
            }
        }
        Ok(())
    }
}

/// One section whose framing and CRC have been checked, not yet
/// decompressed.
struct RawSection<'a> {
    id: SectionId,
    /// The decoded length the header's counts call for.
    want_len: u64,
    /// The zstd bytes.
    stored: &'a [u8],
}

/// Read and check one section whose decoded length must be `want_len`,
/// without decompressing it. The CRC is checked before the header's
/// meaning, so any damage to a section reads as a checksum error.
fn read_section<'a>(r: &mut Reader<'a>, id: SectionId, want_len: u64) -> Result<RawSection<'a>, Error> {
    let name = id.name();
    let head = r.take(SECTION_HEADER_LEN, &format!("the header of section {name}"))?;
    let (tag, rest) = head.split_at(4);
    let (decoded_len, rest) = rest.split_at(8);
    let (stored_len, crc) = rest.split_at(8);
    let (decoded_len, stored_len) = (le_u64(decoded_len), le_u64(stored_len));
    if stored_len > r.remaining() as u64 {
        return Err(truncated(&format!(
            "section {name} ({} of {stored_len} stored bytes present)",
            r.remaining()
        )));
    }
    let stored = r.take(stored_len as usize, name)?;
    let sum = Crc32::new().update(&head[..20]).update(stored).finish();
    if sum != le_u32(crc) {
        return Err(Error::new(ErrorKind::Checksum { section: name.into() }));
    }
    if tag != id.tag() {
        return Err(Error::corrupt(
            "section id",
            format!("{:?} where {name} belongs", String::from_utf8_lossy(tag)),
        ));
    }
    if decoded_len != want_len {
        return Err(Error::corrupt(
            format!("decoded length of section {name}"),
            format!("{decoded_len} bytes where the header's counts call for {want_len}"),
        ));
    }
    if want_len >= stored_len.saturating_mul(MAX_EXPANSION) {
        return Err(Error::corrupt(
            format!("stored length of section {name}"),
            format!("{stored_len} zstd bytes cannot decode to {want_len}"),
        ));
    }
    // The content sizes the zstd frame headers declare (when every frame
    // declares one) must add up to the decoded length: a file that lies
    // there is rejected before anything is allocated for it.
    match frames_content_size(stored) {
        Err(m) => return Err(Error::corrupt(format!("zstd data of section {name}"), m)),
        Ok(Some(total)) if total != want_len => {
            return Err(Error::corrupt(
                format!("zstd data of section {name}"),
                format!("its frames declare {total} bytes where the section's decoded length is {want_len}"),
            ));
        }
        Ok(_) => {}
    }
    Ok(RawSection { id, want_len, stored })
}

/// The sum of the content sizes the zstd frames of `stored` declare
/// (`None` when a frame declares none), walking the frame and block headers
/// only. Stops early once the sum passes `u64::MAX`.
fn frames_content_size(stored: &[u8]) -> Result<Option<u64>, String> {
    use zstd::zstd_safe;
    let mut pos = 0;
    let mut total = Some(0u64);
    while pos < stored.len() {
        let rest = &stored[pos..];
        let size = zstd_safe::get_frame_content_size(rest)
            .map_err(|_| format!("no readable zstd frame header at byte {pos}"))?;
        let len = zstd_safe::find_frame_compressed_size(rest)
            .map_err(|code| format!("frame at byte {pos}: {}", zstd_safe::get_error_name(code)))?;
        total = match (total, size) {
            (Some(t), Some(s)) => Some(t.saturating_add(s)),
            _ => None,
        };
        if len == 0 {
            return Err(format!("empty zstd frame at byte {pos}"));
        }
        pos += len;
    }
    Ok(total)
}

/// Decompress a checked section, growing the output only as the data
/// yields bytes (never by the declared length alone), reading at most one
/// byte past the decoded length, and calling `check(decoded, from)` with the
/// bytes decoded so far each time `decoded[from..]` arrives, so that a
/// section can be rejected early. Memory:
/// about the bytes the data really decodes to, at most the decoded length
/// (bounded by [`MAX_DECODED_BYTES`] and [`MAX_EXPANSION`] times the stored
/// bytes); an allocation that fails is an error, not an abort.
fn inflate(s: &RawSection<'_>, mut check: impl FnMut(&[u8], usize) -> Result<(), Error>) -> Result<Vec<u8>, Error> {
    use std::io::Read;
    let name = s.id.name();
    let zerr = |m: String| Error::corrupt(format!("zstd data of section {name}"), m);
    let want = s.want_len as usize;
    let mut dec = zstd::stream::read::Decoder::with_buffer(s.stored).map_err(|e| zerr(e.to_string()))?;
    // A first guess that honest files rarely exceed, then doubling.
    let mut step = (s.stored.len().saturating_mul(16)).max(1 << 20);
    let mut out: Vec<u8> = Vec::new();
    // Checked after every piece of at most PIECE bytes, so a bad section
    // fails within a piece of the first bad byte.
    const PIECE: usize = 1 << 20;
    loop {
        let filled = out.len();
        if filled > want {
            break;
        }
        if filled == out.capacity() {
            let grow = step.min(want + 1 - filled);
            out.try_reserve_exact(grow).map_err(|_| {
                Error::corrupt(
                    format!("decoded length of section {name}"),
                    format!("cannot allocate {} bytes to decode it", filled + grow),
                )
            })?;
            step = step.saturating_mul(2);
        }
        // `read_to_end` through `take` fills the reserved capacity without
        // touching pages the data never reaches.
        let piece = (out.capacity() - filled).min(PIECE).min(want + 1 - filled);
        let n = (&mut dec)
            .take(piece as u64)
            .read_to_end(&mut out)
            .map_err(|e| zerr(e.to_string()))?;
        let end = out.len().min(want);
        if end > filled {
            check(&out[..end], filled)?;
        }
        if n < piece {
            break;
        }
    }
    let filled = out.len();
    if filled != want {
        return Err(zerr(if filled > want {
            format!("decodes to more than {want} bytes")
        } else {
            format!("decodes to {filled} bytes, not {want}")
        }));
    }
    Ok(out)
}

/// Inverse of [`encode_masks`]. `b.len()` is a multiple of 4 (checked by
/// [`read_section`]); no indexing.
fn decode_masks(b: &[u8]) -> Vec<Masks> {
    let n = b.len() / 4;
    let (child, rest) = b.split_at(n);
    let (leaf, rest) = rest.split_at(n);
    let (interior, term) = rest.split_at(n);
    child
        .iter()
        .zip(leaf)
        .zip(interior)
        .zip(term)
        .map(|(((&child, &leaf), &interior), &term)| Masks {
            child,
            leaf,
            boundary: leaf ^ interior,
            term,
        })
        .collect()
}

fn decode_normals(enc: NormalEncoding, b: &[u8], order: &LeafOrder) -> Normals {
    match enc {
        NormalEncoding::F32x3 => {
            let n = b.len() / 12;
            let comps: Vec<Vec<u32>> = b
                .chunks_exact(4 * n.max(1))
                .map(|p| {
                    let (b0, rest) = p.split_at(n);
                    let (b1, rest) = rest.split_at(n);
                    let (b2, b3) = rest.split_at(n);
                    let zz: Vec<u32> = b0
                        .iter()
                        .zip(b1)
                        .zip(b2)
                        .zip(b3)
                        .map(|(((&a, &b), &c), &d)| u32::from_le_bytes([a, b, c, d]))
                        .collect();
                    unzigzag_delta_u32(&zz)
                })
                .collect();
            let v: Vec<[f32; 3]> = match comps.as_slice() {
                [x, y, z] => x
                    .iter()
                    .zip(y)
                    .zip(z)
                    .map(|((&x, &y), &z)| [x, y, z].map(f32::from_bits))
                    .collect(),
                _ => Vec::new(),
            };
            Normals::F32x3(order.unapply(&v))
        }
        NormalEncoding::Oct32 => {
            let n = b.len() / 4;
            let (u, v) = b.split_at(2 * n);
            let comp = |p: &[u8]| {
                let (lo, hi) = p.split_at(n);
                let zz: Vec<u16> = lo.iter().zip(hi).map(|(&l, &h)| u16::from_le_bytes([l, h])).collect();
                unzigzag_delta_u16(&zz)
            };
            let (u, v) = (comp(u), comp(v));
            let codes: Vec<u32> = u.iter().zip(&v).map(|(&u, &v)| (u as u32) << 16 | v as u32).collect();
            Normals::Oct32(order.unapply(&codes))
        }
        NormalEncoding::Oct16 => {
            let uv = undelta_planes::<2>(b);
            let codes: Vec<u16> = uv.iter().map(|&[u, v]| (u as u16) << 8 | v as u16).collect();
            Normals::Oct16(order.unapply(&codes))
        }
    }
}

/// Inverse of [`delta_planes`]. A tail shorter than one record per plane is
/// ignored (lengths are checked before this runs).
fn undelta_planes<const N: usize>(b: &[u8]) -> Vec<[u8; N]> {
    let n = b.len() / N;
    let mut out = vec![[0u8; N]; n];
    for (k, plane) in b.chunks_exact(n.max(1)).take(N).enumerate() {
        let mut prev = 0u8;
        for (rec, &d) in out.iter_mut().zip(plane) {
            prev = prev.wrapping_add(d);
            if let Some(x) = rec.get_mut(k) {
                *x = prev;
            }
        }
    }
    out
}

/// Inverse of [`zigzag_delta_u16`].
fn unzigzag_delta_u16(z: &[u16]) -> Vec<u16> {
    let mut prev = 0u16;
    z.iter()
        .map(|&z| {
            let d = (z >> 1) ^ (z & 1).wrapping_neg();
            prev = prev.wrapping_add(d);
            prev
        })
        .collect()
}

/// Inverse of [`zigzag_delta_u32`].
fn unzigzag_delta_u32(z: &[u32]) -> Vec<u32> {
    let mut prev = 0u32;
    z.iter()
        .map(|&z| {
            let d = (z >> 1) ^ (z & 1).wrapping_neg();
            prev = prev.wrapping_add(d);
            prev
        })
        .collect()
}

/// Plain `N`-byte records.
fn records<const N: usize>(b: &[u8]) -> Vec<[u8; N]> {
    b.chunks_exact(N)
        .map(|c| {
            let mut a = [0u8; N];
            a.copy_from_slice(c);
            a
        })
        .collect()
}

// ---------------------------------------------------------------------------
// Shared pieces

/// The order in which channel values are stored: boundary leaves first, then
/// interior leaves, each in leaf-index order (a stable partition). In a shell
/// it is the identity. Interior leaves carry no surface, so their values are
/// runs of one default that compress to nothing once they no longer break up
/// the coherent surface values.
struct LeafOrder {
    /// Per leaf index: whether the leaf is a boundary leaf. Empty when every
    /// leaf is (identity order).
    boundary: Vec<bool>,
    n_boundary: usize,
}

impl LeafOrder {
    /// The order for a tree with this root and these masks, which must name
    /// exactly `n_leaves` leaves. O(nodes); allocates at most `n_leaves`.
    ///
    /// # Errors
    /// `ErrorKind::Corrupt` if the masks name more or fewer leaves.
    fn of(root: Root, masks: &[Masks], n_leaves: usize) -> Result<LeafOrder, Error> {
        let mut boundary = Vec::new();
        match root {
            Root::Empty => {}
            Root::Leaf(kind) => boundary.push(kind.is_boundary()),
            Root::Node => {
                boundary.reserve_exact(n_leaves);
                for m in masks {
                    if boundary.len() + m.leaf.count_ones() as usize > n_leaves {
                        break;
                    }
                    for c in 0..8 {
                        if m.leaf & (1 << c) != 0 {
                            boundary.push(m.boundary & (1 << c) != 0);
                        }
                    }
                }
                let named: u64 = masks.iter().map(|m| m.leaf.count_ones() as u64).sum();
                if named != n_leaves as u64 {
                    return Err(Error::corrupt(
                        "leaf count",
                        format!("the header records {n_leaves} leaves but the masks name {named}"),
                    ));
                }
            }
        }
        if boundary.len() != n_leaves {
            return Err(Error::corrupt(
                "leaf count",
                format!(
                    "the header records {n_leaves} leaves but the root holds {}",
                    boundary.len()
                ),
            ));
        }
        let n_boundary = boundary.iter().filter(|&&b| b).count();
        if n_boundary == n_leaves {
            boundary = Vec::new();
        }
        Ok(LeafOrder { boundary, n_boundary })
    }

    /// Leaf-index order -> stored order.
    fn apply<T: Copy>(&self, v: &[T]) -> Vec<T> {
        if self.boundary.is_empty() {
            return v.to_vec();
        }
        let mut out = Vec::with_capacity(v.len());
        out.extend(v.iter().zip(&self.boundary).filter(|(_, b)| **b).map(|(x, _)| *x));
        out.extend(v.iter().zip(&self.boundary).filter(|(_, b)| !**b).map(|(x, _)| *x));
        out
    }

    /// Stored order -> leaf-index order. `v` has one value per leaf (lengths
    /// are checked before this runs); a short `v` gives a short result,
    /// never a panic.
    fn unapply<T: Copy>(&self, v: &[T]) -> Vec<T> {
        if self.boundary.is_empty() {
            return v.to_vec();
        }
        let (front, back) = v.split_at(self.n_boundary.min(v.len()));
        let (mut front, mut back) = (front.iter(), back.iter());
        self.boundary
            .iter()
            .map_while(|&b| if b { front.next() } else { back.next() }.copied())
            .collect()
    }
}

/// `Vec<u8>` <-> `Vec<[u8; 1]>`, so one-byte channels share the plane code.
trait OneByte {
    fn map_into(self) -> Vec<[u8; 1]>;
    fn map_from(self) -> Vec<u8>;
}

impl OneByte for Vec<u8> {
    fn map_into(self) -> Vec<[u8; 1]> {
        self.into_iter().map(|b| [b]).collect()
    }
    fn map_from(self) -> Vec<u8> {
        self
    }
}

impl OneByte for Vec<[u8; 1]> {
    fn map_into(self) -> Vec<[u8; 1]> {
        self
    }
    fn map_from(self) -> Vec<u8> {
        self.into_iter().map(|[b]| b).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_invert() {
        let v: Vec<u16> = vec![0, 1, 0xFFFF, 7, 7, 0x8000, 3];
        assert_eq!(unzigzag_delta_u16(&zigzag_delta_u16(&v)), v);
        assert_eq!(zigzag_delta_u16(&[0, 1, 0, 0xFFFF, 2]), [0, 2, 1, 1, 6]);
        let w: Vec<u32> = vec![0, 1, u32::MAX, 0x8000_0000, 0x3F80_0000, 0xBF80_0000];
        assert_eq!(unzigzag_delta_u32(&zigzag_delta_u32(&w)), w);
        let r: Vec<[u8; 3]> = vec![[1, 2, 3], [255, 0, 9], [4, 4, 4]];
        assert_eq!(undelta_planes::<3>(&delta_planes(&r)), r);
        assert!(undelta_planes::<3>(&[]).is_empty());
    }

    #[test]
    fn leaf_order_partitions_and_inverts() {
        let order = LeafOrder {
            boundary: vec![true, false, true, false, false],
            n_boundary: 2,
        };
        let v = [10, 11, 12, 13, 14];
        let stored = order.apply(&v);
        assert_eq!(stored, [10, 12, 11, 13, 14]);
        assert_eq!(order.unapply(&stored), v);
        assert_eq!(order.unapply(&stored[..3]).len(), 3);
    }

    #[test]
    fn header_offsets_match_the_spec() {
        let l = Layout {
            form: Form::Shell,
            depth: 3,
            root: Root::Node,
            normal: None,
            colour: None,
            diffuse: false,
            surface: None,
            palette_len: 0,
            scale: 1.0,
            offset: [0.0; 3],
            n_nodes: 1,
            n_leaves: 1,
        };
        let h = l.write(1, 1234);
        assert_eq!(&h[..8], &MAGIC);
        assert_eq!(le_u32(&h[OFF_VERSION..]), FORMAT_VERSION);
        assert_eq!(le_u64(&h[OFF_FILE_LEN..]), 1234);
        assert_eq!(le_u32(&h[OFF_HEADER_CRC..]), crc32(&h[..OFF_HEADER_CRC]));
        let mut r = Reader::new(&h);
        r.take(12, "").unwrap();
        assert_eq!(Layout::read(&mut r).unwrap(), (l, 1, 1234));
    }
}
