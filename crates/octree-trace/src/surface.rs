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
use crate::{Hit, IndexRay, Stats};

/// The surface test of one ray; after a traversal, [`Refine::t`] holds the
/// refined parameter of the leaf it accepted last.
pub struct Refine<'a> {
    surfaces: &'a Surfaces,
    normals: &'a Normals,
    origin: [f64; 3],
    dir: [f64; 3],
    /// `1 / dir` per axis (infinite for a zero component).
    inv: [f64; 3],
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
            inv: ray.dir().map(|c| 1.0 / c),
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
        let i = leaf as usize;
        let Some(off) = self.surfaces.offset(i) else {
            self.t = None;
            return true;
        };
        let n = self.normals.get(i).map(f64::from);
        let lo = cell.origin().map(|c| c as f64);
        let e = cell.edge() as f64;
        let (o, d) = (self.origin, self.dir);
        let (mut t0, mut t1) = (self.t_min, f64::INFINITY);
        for a in 0..3 {
            if d[a] == 0.0 {
                if o[a] < lo[a] || o[a] > lo[a] + e {
                    t1 = f64::NEG_INFINITY;
                }
                continue;
            }
            let (x, y) = ((lo[a] - o[a]) * self.inv[a], (lo[a] + e - o[a]) * self.inv[a]);
            let (x, y) = if x <= y { (x, y) } else { (y, x) };
            t0 = t0.max(x);
            t1 = t1.min(y);
        }
        if !matches!(
            t0.partial_cmp(&t1),
            Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
        ) {
            self.rejected += 1;
            return false;
        }
        let c = lo.map(|x| x + e / 2.0);
        let s = |t: f64| (0..3).map(|a| n[a] * (o[a] + t * d[a] - c[a])).sum::<f64>() - off * e;
        let (s0, s1) = (s(t0), s(t1));
        if s0 <= 0.0 {
            self.t = Some(t0);
            return true;
        }
        if s1 > 0.0 {
            self.rejected += 1;
            return false;
        }
        self.t = Some((t0 + (t1 - t0) * (s0 / (s0 - s1))).clamp(t0, t1));
        true
    }
}

/// The first hit of `ray` on `tree`'s surface: [`crate::trace`] with the
/// surface test, the hit's `t` refined. Equals [`crate::trace`] on a tree
/// without a surface channel.
pub fn trace_surface(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    match Refine::new(tree, ray) {
        None => crate::trace(tree, ray, stats),
        Some(mut r) => {
            let hit = crate::trace_with(tree, ray, &mut r, stats)?;
            Some(r.apply(hit))
        }
    }
}
