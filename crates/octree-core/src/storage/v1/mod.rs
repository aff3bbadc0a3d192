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
//! Here the layout (constants, section ids, the fixed header) and the leaf
//! order both directions share; `write` and `read` hold the two directions.
//!
//! Not here: the byte reader and CRC-32 (`bytes`), files (`file`), the
//! progressive container built of version-1 images (`progressive`, which
//! uses this module; this module knows nothing of it).

mod read;
mod write;

pub(crate) use read::{HeaderFacts, check_crcs, check_header, decode};
pub(in crate::storage) use write::encode;

use super::bytes::{Reader, crc32};
use crate::channel::{ColourEncoding, Colours, NormalEncoding};
use crate::error::Error;
use crate::frame::MAX_DEPTH;
use crate::node::{Masks, NodeKind};
use crate::surface::SurfaceEncoding;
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
    use super::read::{undelta_planes, unzigzag_delta_u16, unzigzag_delta_u32};
    use super::write::{delta_planes, zigzag_delta_u16, zigzag_delta_u32};
    use super::*;
    use crate::storage::bytes::{le_u32, le_u64};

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
