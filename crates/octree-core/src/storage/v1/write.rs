//! Writing a version-1 image: the header, then each section reordered,
//! transformed and compressed (`docs/FORMAT.md`).
//!
//! Not here: the layout and section ids (`v1`), reading (`read`).

use super::*;
use crate::channel::{Colours, Normals};
use crate::lod::Aggregates;
use crate::node::Masks;
use crate::storage::bytes::Crc32;
use crate::tree::Tree;

pub(in crate::storage) fn encode(tree: &Tree, level: i32) -> Vec<u8> {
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
pub(super) fn delta_planes<const N: usize>(v: &[[u8; N]]) -> Vec<u8> {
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
pub(super) fn zigzag_delta_u16(v: &[u16]) -> Vec<u16> {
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
pub(super) fn zigzag_delta_u32(v: &[u32]) -> Vec<u32> {
    let mut prev = 0u32;
    v.iter()
        .map(|&x| {
            let d = x.wrapping_sub(prev) as i32;
            prev = x;
            ((d << 1) ^ (d >> 31)) as u32
        })
        .collect()
}
