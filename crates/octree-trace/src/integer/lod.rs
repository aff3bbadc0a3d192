//! View-dependent (level-of-detail) integer traversal: the walk of
//! [`super::trace`], except that it stops descending at a node whose
//! projected size is below a threshold in pixels and reports that node.
//!
//! Criterion: a node's cell of world edge `e` entered at distance `t` spans
//! about `e / (t * pixel_angle)` pixels; the walk stops at a node (crossed,
//! with at least one crossed non-empty child slot) when that is below
//! `threshold`, i.e. when `edge_int < threshold * pixel_angle * scale * t`
//! (`scale`: integer units per world unit). `t` is the exact entry of the
//! node's box ([`super::entry_t`]); `t` is a world distance only when the
//! ray was made from a unit world direction (as the renderer's are).
//!
//! A separate walker, not a hook in `walk`: `trace` stays exactly as it is
//! (and as fast), and with `threshold <= 0` this walk takes the same steps
//! and reports the same leaf as `trace` (tested ray by ray). It shares the
//! per-box arithmetic (`Setup`, `child_seg`, the state bytes) with `trace`.
//!
//! Not here: aggregates (`octree_core::lod`), shading (`octree-render`).

use octree_core::{CellBox, Child, NodeKind, Tree};
use octree_tables::child_order;

use super::{ClipSeg, NO_CLIP, Seg, Setup, entry_t};
use crate::{Hit, IndexRay, Stats};

/// The level-of-detail rule of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lod {
    /// Angle one pixel subtends, radians (e.g. `fov_y / height`).
    pub pixel_angle: f64,
    /// Stop at nodes smaller than this many pixels; `<= 0` is exact.
    pub threshold: f64,
}

/// What a level-of-detail traversal stopped at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LodTarget {
    /// A leaf, as [`Hit`] reports it.
    Leaf {
        /// Leaf index (into every leaf channel).
        leaf: u32,
        /// Kind of the leaf.
        kind: NodeKind,
    },
    /// An intermediate node (index into the tree's aggregates).
    Node(u32),
}

/// The first leaf, or the first node below the LOD threshold, along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodHit {
    /// Leaf or node.
    pub target: LodTarget,
    /// Its cell.
    pub cell: CellBox,
    /// Ray parameter where the ray enters the cell (as [`Hit::t`]).
    pub t: f64,
}

impl From<Hit> for LodHit {
    fn from(h: Hit) -> LodHit {
        LodHit {
            target: LodTarget::Leaf {
                leaf: h.leaf,
                kind: h.kind,
            },
            cell: h.cell,
            t: h.t,
        }
    }
}

struct Walker<'a> {
    tree: &'a Tree,
    ray: &'a IndexRay,
    setup: &'static Setup,
    /// Stop at a cell of integer edge `< k * t`.
    k: f64,
    visited: u64,
    found: Option<(LodTarget, CellBox)>,
}

impl Walker<'_> {
    /// Whether the walk stops at `cell` (a node with crossed children).
    #[inline]
    fn small(&self, cell: CellBox) -> bool {
        self.k > 0.0 && (cell.edge() as f64) < self.k * entry_t(self.ray, cell)
    }
}

/// First leaf, or first node whose projected size is below
/// `lod.threshold` pixels, hit by `ray`. O(nodes visited), no allocation;
/// never fails. With `lod.threshold <= 0` the result is [`super::trace`]'s.
pub fn trace_lod(tree: &Tree, ray: &IndexRay, lod: &Lod, stats: &mut Stats) -> Option<LodHit> {
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let seg = setup.root_seg(ray);
    let state = setup.state(&seg);
    if state == 0 {
        return None;
    }
    let cell = CellBox::ROOT;
    match tree.root_child() {
        Child::Empty => None,
        Child::Leaf { leaf, kind } => Some(LodHit {
            target: LodTarget::Leaf { leaf, kind },
            cell,
            t: entry_t(ray, cell),
        }),
        Child::Node(_) => {
            let k = if lod.threshold > 0.0 && lod.pixel_angle > 0.0 {
                lod.threshold * lod.pixel_angle * tree.frame().scale()
            } else {
                0.0
            };
            let mut w = Walker {
                tree,
                ray,
                setup,
                k,
                visited: 0,
                found: None,
            };
            if seg.wo == NO_CLIP {
                walk(&mut w, 0, cell, &seg.seg, state);
            } else {
                walk_clip(&mut w, 0, cell, &seg, state);
            }
            stats.nodes_visited += w.visited;
            let (target, cell) = w.found?;
            stats.leaves_tested += matches!(target, LodTarget::Leaf { .. }) as u64;
            Some(LodHit {
                target,
                cell,
                t: entry_t(ray, cell),
            })
        }
    }
}

/// As `integer::walk`, carrying the cell and stopping at small nodes.
fn walk(w: &mut Walker, node: u32, cell: CellBox, seg: &Seg, state: u8) -> bool {
    w.visited += 1;
    let n = &w.tree.nodes()[node as usize];
    let crossed = state & n.child_mask();
    if crossed != 0 && w.small(cell) {
        w.found = Some((LodTarget::Node(node), cell));
        return true;
    }
    let ord = child_order(crossed, w.setup.octant);
    for &c in ord.children() {
        let bit = 1u8 << c;
        if n.leaf_mask() & bit != 0 {
            if let Child::Leaf { leaf, kind } = n.child(c) {
                w.found = Some((LodTarget::Leaf { leaf, kind }, cell.child(c)));
            }
            return true;
        }
        let j = n.first_node() + (n.node_mask() & (bit - 1)).count_ones();
        let cs = w.setup.child_seg(seg, c);
        let st = w.setup.state_fast(&cs);
        if walk(w, j, cell.child(c), &cs, st) {
            return true;
        }
    }
    false
}

/// As `integer::walk_clip`, carrying the cell and stopping at small nodes.
fn walk_clip(w: &mut Walker, node: u32, cell: CellBox, seg: &ClipSeg, state: u8) -> bool {
    w.visited += 1;
    let n = &w.tree.nodes()[node as usize];
    let crossed = state & n.child_mask();
    if crossed != 0 && w.small(cell) {
        w.found = Some((LodTarget::Node(node), cell));
        return true;
    }
    let ord = child_order(crossed, w.setup.octant);
    for &c in ord.children() {
        let bit = 1u8 << c;
        if n.leaf_mask() & bit != 0 {
            if let Child::Leaf { leaf, kind } = n.child(c) {
                w.found = Some((LodTarget::Leaf { leaf, kind }, cell.child(c)));
            }
            return true;
        }
        let j = n.first_node() + (n.node_mask() & (bit - 1)).count_ones();
        let cs = w.setup.child_seg_clip(seg, c);
        let found = if cs.wo == NO_CLIP {
            let st = w.setup.state_fast(&cs.seg);
            st != 0 && walk(w, j, cell.child(c), &cs.seg, st)
        } else {
            let st = w.setup.state_direct(&cs);
            st != 0 && walk_clip(w, j, cell.child(c), &cs, st)
        };
        if found {
            return true;
        }
    }
    false
}
