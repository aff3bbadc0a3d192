//! Reading a version-1 image: every count, length and checksum checked
//! before anything is allocated or decompressed, then the sections decoded
//! and the tree validated (`docs/FORMAT.md`).
//!
//! Not here: the layout and section ids (`v1`), writing (`write`).

use super::*;
use crate::channel::{Channels, ColourEncoding, Colours, NormalEncoding, Normals};
use crate::error::{Error, ErrorKind};
use crate::frame::Frame;
use crate::lod::{Aggregates, ColourFilter};
use crate::node::Masks;
use crate::storage::bytes::{Crc32, Reader, crc32, le_u32, le_u64, truncated};
use crate::surface::{SurfaceFit, Surfaces};
use crate::tree::Tree;

/// A version-1 image only (the progressive container's levels).
pub(crate) fn decode(bytes: &[u8]) -> Result<Tree, Error> {
    let (layout, raw) = check_image(bytes)?;
    inflate_image(layout, raw)
}

/// The header of a version-1 image, checked (magic, version, CRC, fields):
/// its tree depth and the file length it records. `bytes` may be just the
/// first [`HEADER_LEN`] bytes (the progressive reader checks every level's
/// header this way without reading the level).
pub(crate) fn check_header(bytes: &[u8]) -> Result<HeaderFacts, Error> {
    let (layout, _, file_len, _) = read_header(bytes)?;
    Ok(HeaderFacts {
        depth: layout.depth,
        len: file_len,
        form: layout.form,
        frame: (layout.scale.to_bits(), layout.offset.map(f64::to_bits)),
    })
}

/// What a checked header says of its image, for comparing the levels of a
/// progressive file: depth, length, form and frame (scale and offset bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct HeaderFacts {
    pub(crate) depth: u8,
    pub(crate) len: u64,
    pub(crate) form: crate::Form,
    pub(crate) frame: (u64, [u64; 3]),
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
pub(super) fn undelta_planes<const N: usize>(b: &[u8]) -> Vec<[u8; N]> {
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
pub(super) fn unzigzag_delta_u16(z: &[u16]) -> Vec<u16> {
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
pub(super) fn unzigzag_delta_u32(z: &[u32]) -> Vec<u32> {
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
