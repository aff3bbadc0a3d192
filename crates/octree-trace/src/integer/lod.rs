//! View-dependent (level-of-detail) integer traversal: the walk of
//! [`super::trace`], except that it stops descending at a node whose
//! projected size is below a threshold in pixels and reports that node.
//!
//! Criterion: a node's cell of world edge `e` at distance `t` spans about
//! `e / (t * pixel_angle)` pixels; the walk stops at a node (crossed, with
//! at least one crossed non-empty child slot) when that is below
//! `threshold`, i.e. when `edge_int < threshold * pixel_angle * scale * t`
//! (`scale`: integer units per world unit). `t` is the ray's parameter where
//! it crosses the box's near main plane (a lower bound of its entry, equal
//! to it for boxes entered through that face): `t` is affine in the main
//! coordinate, so per ray and depth the rule becomes one main-coordinate
//! threshold, and each node costs one comparison (computing the exact
//! entry per node cost more than the stop saved). `t` is a world distance
//! only when the ray was made from a unit world direction (as the
//! renderer's are).
//!
//! A separate walker, not a hook in `walk`: `trace` stays exactly as it is
//! (and as fast), and with `threshold <= 0` this walk takes the same steps
//! and reports the same leaf as `trace` (tested ray by ray). It shares the
//! per-box arithmetic (`Setup`, `child_seg`, the state bytes) with `trace`.
//!
//! Not here: aggregates (`octree_core::lod`), shading (`octree-render`).

use octree_core::{CellBox, Child, Node, NodeKind, Tree};
use octree_tables::child_order;

use super::{ClipSeg, NO_CLIP, POPCOUNT, Seg, Setup, child_seg, entry_t};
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
    setup: &'static Setup,
    /// Whether any node can be small (a positive threshold).
    active: bool,
    /// The main axis and direction of travel.
    main: usize,
    positive: bool,
    /// Per depth: the main coordinate (integer units) beyond which a box's
    /// near main plane lies far enough for a box of that depth to be small.
    stop: [f64; 15],
    visited: u64,
    found: Option<(LodTarget, CellBox)>,
}

impl Walker<'_> {
    /// Whether the walk stops at `cell` (a node with crossed children).
    #[inline]
    fn small(&self, cell: CellBox) -> bool {
        if !self.active {
            return false;
        }
        let o = cell.origin()[self.main] as f64;
        let s = self.stop[cell.depth() as usize];
        if self.positive {
            o > s
        } else {
            (o + cell.edge() as f64) < s
        }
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
            // A box of depth d is small beyond t_d = edge_d / k, i.e. beyond
            // the main coordinate o + t_d dir.
            let k = if lod.threshold > 0.0 && lod.pixel_angle > 0.0 {
                lod.threshold * lod.pixel_angle * tree.frame().scale()
            } else {
                0.0
            };
            let m = ray.main();
            let (o, d) = (ray.origin()[m], ray.dir()[m]);
            // One division per ray: the edges halve with depth.
            let step = d / k;
            let mut stop = [0.0; 15];
            for (depth, s) in stop.iter_mut().enumerate() {
                let edge = (octree_core::ROOT_EDGE >> depth) as f64;
                *s = o + edge * step;
            }
            let mut w = Walker {
                tree,
                setup,
                active: k > 0.0 && stop.iter().all(|s| s.is_finite()),
                main: m,
                positive: ray.positive(),
                stop,
                visited: 0,
                found: None,
            };
            if seg.wo == NO_CLIP {
                enter(&mut w, 0, cell, &seg.seg, state);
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

/// Count a visit to `node` and walk below it if the ray crosses a non-empty
/// child (as `integer::enter`), stopping here if the node is small.
#[inline(always)]
fn enter(w: &mut Walker, node: u32, cell: CellBox, seg: &Seg, state: u8) -> bool {
    w.visited += 1;
    let n = w.tree.nodes()[node as usize];
    let live = state & n.child_mask();
    if live == 0 {
        return false;
    }
    if w.small(cell) {
        w.found = Some((LodTarget::Node(node), cell));
        return true;
    }
    walk(w, n, cell, seg, live)
}

/// As `integer::walk` (the same child lists and arithmetic), carrying the
/// cell; `live`: the crossed non-empty children.
fn walk(w: &mut Walker, n: Node, cell: CellBox, seg: &Seg, live: u8) -> bool {
    let mut list = w.setup.order[live as usize];
    while list != 0 {
        let c = (list & 7) as u8;
        let h = ((list >> 3) & 7) as u8;
        list >>= 8;
        let bit = 1u8 << c;
        if n.leaf_mask() & bit != 0 {
            if let Child::Leaf { leaf, kind } = n.child(c) {
                w.found = Some((LodTarget::Leaf { leaf, kind }, cell.child(c)));
            }
            return true;
        }
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let cs = child_seg(seg, h);
        let st = w.setup.state_fast(&cs);
        if enter(w, j, cell.child(c), &cs, st) {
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
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let cs = w.setup.child_seg_clip(seg, c);
        let found = if cs.wo == NO_CLIP {
            let st = w.setup.state_fast(&cs.seg);
            st != 0 && enter(w, j, cell.child(c), &cs.seg, st)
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
