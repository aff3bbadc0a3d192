//! Sort-last compositing by nearest hit, exactly.
//!
//! Each part's frame is a [`Fragment`] per pixel: the colour, the hit leaf
//! (its index in the whole tree), the leaf's cell and the hit distance.
//! Parts hold disjoint leaves, so of several hits for one pixel the whole
//! tree's traversal returns the one whose cell comes first along the pixel's
//! ray under the traversal's own boundary rule, and `octree_trace::order`
//! decides that exactly (rational main coordinates, the owner of a shared
//! boundary point first): never the float distance, which two leaves can
//! share. The merge is a minimum under a total order on disjoint cells, so
//! it gives the same pixels whatever the order or grouping of the parts
//! (direct send, binary swap or a local loop alike).
//!
//! The wire form of a fragment is [`FRAGMENT_BYTES`] little-endian bytes.
//!
//! Not here: rendering the parts (`render`), moving bytes between ranks
//! (`comm`).

use std::cmp::Ordering;

use octree_core::{CellBox, Tree};
use octree_render::{Camera, FrameContext, MISS, Shading};
use octree_trace::order::entry;

use crate::error::DistError;

/// One pixel of one part's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fragment {
    /// Colour (the background for a miss).
    pub rgb: [u8; 3],
    /// Hit leaf, as an index into the whole tree; [`MISS`] for a miss.
    pub leaf: u32,
    /// The hit leaf's cell: lower corner in integer units and depth
    /// (ignored for a miss).
    pub origin: [u16; 3],
    /// Depth of the hit leaf's cell.
    pub cell_depth: u8,
    /// Hit distance from the eye, world units; `f32::INFINITY` for a miss.
    pub depth: f32,
}

/// Bytes of a fragment on the wire: rgb 3, leaf 4, origin 6, depth 1,
/// distance 4.
pub const FRAGMENT_BYTES: usize = 18;

impl Fragment {
    /// A miss showing `rgb`.
    pub fn miss(rgb: [u8; 3]) -> Fragment {
        Fragment {
            rgb,
            leaf: MISS,
            origin: [0; 3],
            cell_depth: 0,
            depth: f32::INFINITY,
        }
    }

    /// Whether it shows a hit.
    pub fn is_hit(&self) -> bool {
        self.leaf != MISS
    }

    fn cell(&self) -> Option<CellBox> {
        let d = self.cell_depth;
        if d > octree_core::MAX_DEPTH {
            return None;
        }
        let shift = octree_core::ROOT_LOG2 - d as u32;
        let o = self.origin.map(u32::from);
        if o.iter().any(|&c| c & ((1 << shift) - 1) != 0) {
            return None;
        }
        CellBox::from_cell(o.map(|c| c >> shift), d)
    }

    /// The wire form.
    pub fn to_bytes(&self) -> [u8; FRAGMENT_BYTES] {
        let mut b = [0u8; FRAGMENT_BYTES];
        b[0..3].copy_from_slice(&self.rgb);
        b[3..7].copy_from_slice(&self.leaf.to_le_bytes());
        for (k, c) in self.origin.iter().enumerate() {
            b[7 + 2 * k..9 + 2 * k].copy_from_slice(&c.to_le_bytes());
        }
        b[13] = self.cell_depth;
        b[14..18].copy_from_slice(&self.depth.to_le_bytes());
        b
    }

    /// A fragment from its wire form (`FRAGMENT_BYTES` bytes).
    pub fn decode(b: &[u8]) -> Fragment {
        let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
        Fragment {
            rgb: [b[0], b[1], b[2]],
            leaf: u32::from_le_bytes([b[3], b[4], b[5], b[6]]),
            origin: [u16_at(7), u16_at(9), u16_at(11)],
            cell_depth: b[13],
            depth: f32::from_le_bytes([b[14], b[15], b[16], b[17]]),
        }
    }
}

/// Fragments to bytes.
pub fn encode_all(frags: &[Fragment]) -> Vec<u8> {
    let mut out = vec![0u8; frags.len() * FRAGMENT_BYTES];
    for (f, b) in frags.iter().zip(out.chunks_exact_mut(FRAGMENT_BYTES)) {
        b.copy_from_slice(&f.to_bytes());
    }
    out
}

/// Bytes to fragments.
///
/// # Errors
/// A length that is not a whole number of fragments (a transport fault).
pub fn decode_all(bytes: &[u8]) -> Result<Vec<Fragment>, DistError> {
    if !bytes.len().is_multiple_of(FRAGMENT_BYTES) {
        return Err(DistError::new(format!(
            "compositing: {} bytes received, not a whole number of {FRAGMENT_BYTES}-byte pixels",
            bytes.len()
        )));
    }
    Ok(bytes.chunks_exact(FRAGMENT_BYTES).map(Fragment::decode).collect())
}

/// The pixel rays of a frame, for ordering hits: the same rays the
/// renderer traces (`FrameContext::pixel_ray`), built from the frame alone.
pub struct Rays<'a> {
    ctx: FrameContext<'a>,
    width: u32,
}

impl<'a> Rays<'a> {
    /// The rays of `camera` in the frame of `tree` (any tree in the same
    /// frame: a part, or an empty tree).
    pub fn new(tree: &'a Tree, camera: &'a Camera, shading: &'a Shading) -> Rays<'a> {
        Rays {
            ctx: FrameContext::new(tree, camera, shading),
            width: camera.width(),
        }
    }

    /// Whether `a` (a hit) comes before `b` (a hit) on the ray of pixel
    /// `pixel` (row-major index).
    fn before(&self, pixel: usize, a: &Fragment, b: &Fragment) -> Result<bool, DistError> {
        let (px, py) = (
            (pixel % self.width as usize) as u32,
            (pixel / self.width as usize) as u32,
        );
        let ray = self.ctx.pixel_ray(px, py).index;
        let fault = |f: &Fragment| {
            DistError::new(format!(
                "compositing: pixel ({px}, {py}): leaf {} (cell {:?} at depth {}) is not on the pixel's ray",
                f.leaf, f.origin, f.cell_depth
            ))
        };
        let ray = ray.ok_or_else(|| fault(a))?;
        let ea = a.cell().and_then(|c| entry(c, &ray)).ok_or_else(|| fault(a))?;
        let eb = b.cell().and_then(|c| entry(c, &ray)).ok_or_else(|| fault(b))?;
        match ea.cmp_along(&eb) {
            Ordering::Less => Ok(true),
            Ordering::Greater => Ok(false),
            // Only the same cell ties; two parts never hold one leaf.
            Ordering::Equal if a.leaf == b.leaf => Ok(false),
            Ordering::Equal => Err(DistError::new(format!(
                "compositing: pixel ({px}, {py}): leaves {} and {} share a cell; the parts overlap",
                a.leaf, b.leaf
            ))),
        }
    }
}

/// Bytes of a hit on the wire in sparse form: its pixel's offset in the
/// chunk (`u32`) and the fragment.
pub const HIT_BYTES: usize = 4 + FRAGMENT_BYTES;

/// The hits of `frags` (a chunk), each with its offset in the chunk: what a
/// rank sends, as misses never win a merge.
pub fn encode_hits(frags: &[Fragment]) -> Vec<u8> {
    let mut out = Vec::new();
    for (i, f) in frags.iter().enumerate().filter(|(_, f)| f.is_hit()) {
        out.extend_from_slice(&(i as u32).to_le_bytes());
        out.extend_from_slice(&f.to_bytes());
    }
    out
}

/// The hits of [`encode_hits`] for a chunk of `len` pixels.
///
/// # Errors
/// A length that is not whole hits, an offset out of order or past the
/// chunk, a "hit" without a leaf (a transport fault).
pub fn decode_hits(bytes: &[u8], len: usize) -> Result<Vec<(usize, Fragment)>, DistError> {
    let fault = |why: String| Err(DistError::new(format!("compositing: {why}")));
    if !bytes.len().is_multiple_of(HIT_BYTES) {
        return fault(format!(
            "{} bytes received, not whole {HIT_BYTES}-byte hits",
            bytes.len()
        ));
    }
    let mut out = Vec::with_capacity(bytes.len() / HIT_BYTES);
    for b in bytes.chunks_exact(HIT_BYTES) {
        let i = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        let f = Fragment::decode(&b[4..]);
        if i >= len || out.last().is_some_and(|&(j, _)| j >= i) || !f.is_hit() {
            return fault(format!(
                "hit at offset {i} of a {len}-pixel chunk is out of order, past it or empty"
            ));
        }
        out.push((i, f));
    }
    Ok(out)
}

/// Merge the sparse `hits` (offsets into `acc`) into `acc`, keeping the first
/// hit along each ray; `first` is the row-major index of `acc[0]`.
///
/// # Errors
/// As [`merge`].
pub fn merge_hits(
    acc: &mut [Fragment],
    hits: &[(usize, Fragment)],
    first: usize,
    rays: &Rays<'_>,
) -> Result<(), DistError> {
    for &(i, b) in hits {
        let a = &mut acc[i];
        if !a.is_hit() || rays.before(first + i, &b, a)? {
            *a = b;
        }
    }
    Ok(())
}

/// Merge `other` into `acc`, pixel by pixel, keeping the first hit along
/// each ray; `first` is the row-major index of `acc[0]`.
///
/// # Errors
/// Different lengths, or a hit whose cell is not on its ray (a fault of the
/// transport or of the parts).
pub fn merge(acc: &mut [Fragment], other: &[Fragment], first: usize, rays: &Rays<'_>) -> Result<(), DistError> {
    if acc.len() != other.len() {
        return Err(DistError::new(format!(
            "compositing: {} pixels against {}",
            acc.len(),
            other.len()
        )));
    }
    for (i, (a, b)) in acc.iter_mut().zip(other).enumerate() {
        if !b.is_hit() {
            continue;
        }
        if !a.is_hit() || rays.before(first + i, b, a)? {
            *a = *b;
        }
    }
    Ok(())
}

/// The row-major pixel range of chunk `j` of `n` over `pixels` pixels.
pub fn chunk(pixels: usize, n: usize, j: usize) -> std::ops::Range<usize> {
    (j * pixels / n)..((j + 1) * pixels / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fragment_is_20_bytes_in_memory() {
        // docs/DISTRIBUTED.md counts the per-pixel buffers with this size.
        assert_eq!(std::mem::size_of::<Fragment>(), 20);
    }

    #[test]
    fn wire_form_round_trips() {
        let f = Fragment {
            rgb: [1, 2, 3],
            leaf: 0x0102_0304,
            origin: [16383, 8192, 5],
            cell_depth: 14,
            depth: 12.5,
        };
        let b = f.to_bytes();
        assert_eq!(Fragment::decode(&b), f);
        let m = Fragment::miss([9, 9, 9]);
        assert_eq!(decode_all(&encode_all(&[f, m])).unwrap(), vec![f, m]);
        assert!(decode_all(&b[..17]).is_err());
    }

    #[test]
    fn only_hits_travel_and_they_are_checked() {
        let mut hit = Fragment::miss([1, 2, 3]);
        hit.leaf = 7;
        let frags = [Fragment::miss([0; 3]), hit, Fragment::miss([0; 3]), hit];
        let b = encode_hits(&frags);
        assert_eq!(b.len(), 2 * HIT_BYTES);
        assert_eq!(decode_hits(&b, 4).unwrap(), vec![(1, hit), (3, hit)]);
        assert!(decode_hits(&b, 3).is_err(), "offset past the chunk");
        assert!(decode_hits(&b[..HIT_BYTES + 1], 4).is_err(), "not whole hits");
        let mut swapped = b[HIT_BYTES..].to_vec();
        swapped.extend_from_slice(&b[..HIT_BYTES]);
        assert!(decode_hits(&swapped, 4).is_err(), "out of order");
        assert!(encode_hits(&[Fragment::miss([9; 3])]).is_empty());
    }

    #[test]
    fn a_cell_off_its_grid_is_refused() {
        let mut f = Fragment::miss([0; 3]);
        f.leaf = 1;
        f.cell_depth = 1;
        f.origin = [1, 0, 0];
        assert!(f.cell().is_none());
        f.origin = [8192, 0, 0];
        assert_eq!(f.cell(), CellBox::from_cell([1, 0, 0], 1));
        f.cell_depth = 15;
        assert!(f.cell().is_none());
    }

    #[test]
    fn chunks_cover_the_frame() {
        for n in 1..6 {
            let mut next = 0;
            for j in 0..n {
                let r = chunk(101, n, j);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, 101);
        }
    }
}
