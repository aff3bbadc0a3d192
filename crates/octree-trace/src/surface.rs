//! Sub-voxel hits: the ray against the surface plane stored in a leaf
//! (`octree_core::surface`), as a [`LeafFilter`] of the exact traversal.
//!
//! The traversal to the candidate leaves is the exact integer walk; this
//! test is float (`f64`) and says so. In a leaf with a plane, the ray's
//! segment inside the cell is `[t0, t1]` (slab test in the integer frame,
//! clamped to the ray's start). With `s(t) = n . (o + t d - c) - offset * e`
//! (negative on the solid side):
//! - `s(t0) <= 0`: the ray enters the cell already on the solid side (a clip
//!   face, or the seam between two cells' planes): the hit is `t0`, so no
//!   ray slips through a seam;
//! - `s(t1) > 0`: the ray stays in front of the plane inside the cell: the
//!   leaf is **rejected** and the walk goes on behind it;
//! - otherwise the hit is where `s` changes sign, `t0 + (t1 - t0) s0 / (s0 -
//!   s1)`, inside `[t0, t1]`: never outside the cell.
//!
//! A grazing ray for which the float segment is empty (the integer walk saw
//! it cross, the float slab test not) is rejected. A leaf without a plane
//! (code 0, boundary terms, trees without the channel) is the hit at its
//! entry, as without refinement.

use octree_core::{CellBox, NodeKind, Normals, Surfaces, Tree};

use crate::integer::LeafFilter;
use crate::{Hit, IndexRay};

/// The surface test of one ray; after a traversal, [`Refine::t`] holds the
/// refined parameter of the leaf it accepted last.
pub struct Refine<'a> {
    surfaces: &'a Surfaces,
    normals: &'a Normals,
    origin: [f64; 3],
    dir: [f64; 3],
    /// `1 / dir` per axis (`+inf` for a zero component).
    inv: [f64; 3],
    /// Per axis 0 when the ray travels towards `+`, else 1: which of a
    /// cell's two planes it meets first (in edges from the lower).
    near: [f64; 3],
    /// The ray's own start: `t` below it is not on the ray.
    t_min: f64,
    /// The accepted leaf's hit parameter (`None` when it had no plane).
    t: Option<f64>,
    /// Leaves rejected so far.
    rejected: u64,
}

impl<'a> Refine<'a> {
    /// The test of `ray` against `tree`'s planes; `None` when the tree has
    /// no surface channel.
    pub fn new(tree: &'a Tree, ray: &IndexRay) -> Option<Refine<'a>> {
        let ch = tree.channels();
        let (surfaces, normals) = (ch.surface.as_ref()?, ch.normal.as_ref()?);
        Some(Refine {
            surfaces,
            normals,
            origin: ray.origin(),
            dir: ray.dir(),
            inv: ray.dir().map(|c| if c == 0.0 { f64::INFINITY } else { 1.0 / c }),
            near: ray.dir().map(|c| if c < 0.0 { 1.0 } else { 0.0 }),
            t_min: ray.start().map_or(0.0, |s| ray.t_at_main(s as f64)).max(0.0),
            t: None,
            rejected: 0,
        })
    }

    /// The refined parameter of the accepted leaf, `None` when it had no
    /// plane (the hit's entry parameter stands).
    pub fn t(&self) -> Option<f64> {
        self.t
    }

    /// Leaves rejected by this test so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// `hit` with its parameter refined (as accepted by this test).
    pub fn apply(&self, hit: Hit) -> Hit {
        Hit {
            t: self.t.unwrap_or(hit.t),
            ..hit
        }
    }
}

impl LeafFilter for Refine<'_> {
    #[inline]
    fn accept(&mut self, leaf: u32, _kind: NodeKind, cell: CellBox) -> bool {
        match self.plane(leaf, cell) {
            None => self.take_without_plane(),
            Some(p) => self.take(&p),
        }
    }
}

impl Refine<'_> {
    /// Leaf `leaf`'s plane in `cell`, decoded (`None`: it has none). The
    /// same for every ray: a packet's lanes decode it once.
    #[inline(always)]
    pub(crate) fn plane(&self, leaf: u32, cell: CellBox) -> Option<LeafPlane> {
        LeafPlane::of(self.surfaces, self.normals, leaf, cell)
    }

    /// Whether this ray takes the leaf whose plane is `p`; its `t` is
    /// recorded, a rejection counted.
    #[inline(always)]
    pub(crate) fn take(&mut self, p: &LeafPlane) -> bool {
        let (take, t) = p.test(self.origin, self.dir, self.inv, self.near, self.t_min);
        if take {
            self.t = Some(t);
        } else {
            self.rejected += 1;
        }
        take
    }

    /// A leaf without a plane is the hit at its entry.
    #[inline(always)]
    pub(crate) fn take_without_plane(&mut self) -> bool {
        self.t = None;
        true
    }
}

/// What the plane test needs of one leaf: its cell's corner and edge, its
/// plane's unnormalised normal and length, and its offset. The same for
/// every ray that meets the leaf (a packet's lanes share it).
#[derive(Clone, Copy)]
pub(crate) struct LeafPlane {
    lo: [f64; 3],
    e: f64,
    n: [f64; 3],
    len: f64,
    off: f64,
}

impl LeafPlane {
    /// Leaf `leaf`'s plane in `cell`; `None` when it has none (the leaf is
    /// the hit at its entry).
    #[inline(always)]
    pub(crate) fn of(surfaces: &Surfaces, normals: &Normals, leaf: u32, cell: CellBox) -> Option<LeafPlane> {
        let i = leaf as usize;
        let off = surfaces.offset(i)?;
        let (n, len) = direction(normals, i);
        Some(LeafPlane {
            lo: cell.origin().map(|c| c as f64),
            e: cell.edge() as f64,
            n,
            len,
            off,
        })
    }

    /// Whether the ray `o + t d` (`inv = 1 / d` per axis, `near` its
    /// near-plane choice, `t_min` its start) takes the leaf, and where (the
    /// test of the module doc; the `t` of a rejected leaf is meaningless).
    /// Every form of the test calls this, so every form gives the same bits.
    #[inline(always)]
    pub(crate) fn test(&self, o: [f64; 3], d: [f64; 3], inv: [f64; 3], near: [f64; 3], t_min: f64) -> (bool, f64) {
        let (lo, e) = (self.lo, self.e);
        // The slab test without branches: per axis the near and far planes
        // are known from the direction's sign; a zero component has an
        // infinite inverse, and `max`/`min` pass over the NaN of a ray on
        // a plane.
        let (mut t0, mut t1) = (t_min, f64::INFINITY);
        for a in 0..3 {
            let x = (lo[a] + near[a] * e - o[a]) * inv[a];
            let y = (lo[a] + (1.0 - near[a]) * e - o[a]) * inv[a];
            t0 = t0.max(x);
            t1 = t1.min(y);
        }
        if !matches!(
            t0.partial_cmp(&t1),
            Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
        ) {
            return (false, t0);
        }
        // The plane with the unnormalised normal, `n . (x - c) = off e |n|`,
        // along the ray: `s(t) = s_o + t s_d`.
        let n = self.n;
        let h = e / 2.0;
        let s_o =
            n[0] * (o[0] - lo[0] - h) + n[1] * (o[1] - lo[1] - h) + n[2] * (o[2] - lo[2] - h) - self.off * e * self.len;
        let s_d = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
        let (s0, s1) = (s_o + t0 * s_d, s_o + t1 * s_d);
        if s0 <= 0.0 {
            return (true, t0);
        }
        if s1 > 0.0 {
            return (false, t0);
        }
        (true, (t0 + (t1 - t0) * (s0 / (s0 - s1))).clamp(t0, t1))
    }
}

/// The direction of leaf `i`'s stored normal, not normalised, and its
/// length: the octahedral decode of `octree_core::channel::oct_decode`
/// without its divisions (the plane test only needs the direction; the
/// sign and the crossing fraction of `s` do not change with its scale).
#[inline]
fn direction(normals: &Normals, i: usize) -> ([f64; 3], f64) {
    let oct = |code: u32, bits: u32| {
        let mask = (1u32 << bits) - 1;
        let k = 2.0 / mask as f64;
        let x = ((code >> bits) & mask) as f64 * k - 1.0;
        let y = (code & mask) as f64 * k - 1.0;
        let z = 1.0 - x.abs() - y.abs();
        let (x, y) = if z < 0.0 {
            ((1.0 - y.abs()).copysign(x), (1.0 - x.abs()).copysign(y))
        } else {
            (x, y)
        };
        [x, y, z]
    };
    let n = match normals {
        Normals::F32x3(v) => v[i].map(f64::from),
        Normals::Oct32(v) => oct(v[i], 16),
        Normals::Oct16(v) => oct(v[i] as u32, 8),
    };
    (n, (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt())
}
