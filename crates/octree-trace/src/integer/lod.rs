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
//! A mode of the one walk (`walk::Mode`): it carries cells and stops at
//! small nodes; `trace`'s mode carries nothing, so it stays as fast. With
//! `threshold <= 0` this walk takes the same steps and reports the same
//! leaf as `trace` (tested ray by ray).
//!
//! Not here: aggregates (`octree_core::lod`), shading (`octree-render`).

use octree_core::{CellBox, Child, MAX_DEPTH, NodeKind, Tree};

use super::entry_t;
use super::walk::{Mode, Walker};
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

/// The walk's level-of-detail mode.
struct Small {
    /// Whether any node can be small (a positive threshold).
    active: bool,
    /// The main axis and direction of travel.
    main: usize,
    positive: bool,
    /// Per depth: the main coordinate (integer units) beyond which a box's
    /// near main plane lies far enough for a box of that depth to be small.
    stop: [f64; MAX_DEPTH as usize + 1],
    found: Option<(LodTarget, CellBox)>,
}

impl Mode for Small {
    type Cell = CellBox;
    #[inline(always)]
    fn cell(cell: CellBox) -> CellBox {
        cell
    }
    #[inline(always)]
    fn child(cell: CellBox, c: u8) -> CellBox {
        cell.child(c)
    }

    /// Whether the walk stops at `cell` (a node with crossed children).
    #[inline]
    fn stop(&mut self, node: u32, cell: CellBox) -> bool {
        if !self.active {
            return false;
        }
        let o = cell.origin()[self.main] as f64;
        let s = self.stop[cell.depth() as usize];
        let small = if self.positive {
            o > s
        } else {
            (o + cell.edge() as f64) < s
        };
        if small {
            self.found = Some((LodTarget::Node(node), cell));
        }
        small
    }

    const TESTS_LEAVES: bool = true;
    /// Every leaf is the hit; it is recorded.
    #[inline]
    fn accept(&mut self, leaf: u32, kind: NodeKind, cell: CellBox) -> bool {
        self.found = Some((LodTarget::Leaf { leaf, kind }, cell));
        true
    }
}

/// First leaf, or first node whose projected size is below
/// `lod.threshold` pixels, hit by `ray`. O(nodes visited), no allocation;
/// never fails. With `lod.threshold <= 0` the result is [`super::trace`]'s.
pub fn trace_lod(tree: &Tree, ray: &IndexRay, lod: &Lod, stats: &mut Stats) -> Option<LodHit> {
    let (setup, seg, state) = super::at_root(ray)?;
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
            let mut stop = [0.0; MAX_DEPTH as usize + 1];
            for (depth, s) in stop.iter_mut().enumerate() {
                let edge = (octree_core::ROOT_EDGE >> depth) as f64;
                *s = o + edge * step;
            }
            let mode = Small {
                active: k > 0.0 && stop.iter().all(|s| s.is_finite()),
                main: m,
                positive: ray.positive(),
                stop,
                found: None,
            };
            let mut w = Walker::new(tree, setup, mode);
            w.below(0, cell, &seg, state, 0);
            stats.nodes_visited += w.visited;
            let (target, cell) = w.mode.found?;
            stats.leaves_tested += matches!(target, LodTarget::Leaf { .. }) as u64;
            Some(LodHit {
                target,
                cell,
                t: entry_t(ray, cell),
            })
        }
    }
}
