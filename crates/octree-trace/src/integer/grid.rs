//! The top levels of the tree as a dense grid, crossed by an exact integer
//! line walk: [`TopGrid`] and its walk (`Start::Grid` of a `Query`).
//!
//! Every primary ray pays for the top of the tree: on issue 12's iso512
//! frame the root and the nodes at depths 1 to 3 are 48 % of the node
//! visits (9.0 M of 18.8 M), each a full state byte (~180 instructions with
//! the child loop), though there are only `8^3` boxes at depth 3. A [`TopGrid`] holds
//! what lies at depth `D` (`D <= 4`: at most `16^3` cells) in one array, and
//! the walk follows the ray's line through it cell by cell, in ray
//! order, with additions and comparisons only; at an occupied cell it takes
//! the ray's segment in that cell's frame directly (no descent) and walks
//! the tree below it with the one walk, so everything below depth `D` is the
//! same code and arithmetic as [`super::trace`].
//!
//! # The line walk is exact
//! In the root's local frame (mirrored so that `du, dv >= 0` and the ray
//! travels towards `+w`) the line is `u(w) = Au + du w / E` with integer
//! `Au` (ticks) and the same for `v`. Scaled by `N = 2^D` the grid planes are
//! the multiples of `E` on every axis, and the line's crossings of them are
//! rationals with the denominators `du`, `dv` and 1. With `nu` the distance
//! from the line's `u` at `w = 0` to the next `u` plane (and `nv`), the walk
//! keeps three decisions: `a = nu - (iw + 1) du` (the next `u` plane comes
//! before the next `w` plane when `a < 0`), `b` the same for `v`, and
//! `c = nu dv - nv du` (`u` before `v` when `c < 0`), the crossings compared
//! by cross-multiplying; a step adds a constant to two of them. When the
//! signs show one plane crossed strictly before the other two, the walk
//! steps across it; otherwise the first crossings tie (a decision between
//! them is 0) and every plane of the tie is crossed at once (below). The
//! walk starts just before the lower plane of the first layer where the
//! line can be inside the grid (a coordinate that rises into the grid is
//! below it before that layer) and emits the grid's cells in the order the
//! line reaches them.
//!
//! Cells are half-open: in the local frame an axis is closed below unless
//! it is mirrored (`super`'s boundary rule). A point of the line on a plane
//! of one axis belongs to the cell after it on a closed-below axis and to
//! the cell before it on a closed-above one, so at a crossing of several
//! planes at once (a line through an edge or corner of the grid) the line
//! owns that point's own cell: the cell before with the closed-below axes
//! advanced. When the crossing axes are of both kinds that cell is neither
//! the one before nor the one after, and it is crossed (at that one point):
//! the walk emits it between them. Every point of the line lies in exactly
//! one cell and the cells' parameter ranges are ordered, so the emitted
//! sequence is the ray's crossed cells in ray order, the order in which the
//! octree walk meets them (tested against [`super::trace`] on every
//! traversal suite, `testing::grid_trace`).
//!
//! # Widths
//! `IndexRay` keeps the root points within `[-E, 2E]`, so `|N Au| <= 2NE`,
//! `du, dv <= 3E`; the walk stops when an index reaches `N`, so a distance to
//! the next plane stays below `(2N + 1) E`, and `|c| <= max(nu dv, nv du)`
//! below `(2N + 1) 3 E^2 = 99 * 2^56 < 2^63` for `N = 16`: `i64`, which is
//! why `D` is at most 4 (measured best anyway: on iso512 the frame's
//! instructions were 5,303 M at `D = 3`, 5,063 M at 4 and 5,154 M at 5).
//!
//! # Tried
//! Jumping over empty cells by their clearance, a branch-free choice of the
//! next plane, bricks below the grid (line-walked, enumerated, or as bit
//! masks three levels above the deepest cells), a tight box per cell, the
//! first layer by binary search, the walk in two loops: each exact, none
//! faster; the figures are in `docs/BENCHMARKS.md` (the third to sixth
//! passes of issue 12's traversal work).
//!
//! Rays that start inside the cube (a clipped start) walk from the root
//! (`Start::Grid` sends them there); the grid's walk is for the whole line.

use octree_core::{CellBox, Child, MAX_DEPTH, NodeKind, Tree};

use super::entry::make_hit;
use super::seg::Seg;
use super::setup::Setup;
use super::walk::{Mode, Walker, enter};
use super::{E, E_LOG2, NO_CLIP};
use crate::ray::IndexRay;
use crate::{Hit, Stats};

/// The deepest grid [`TopGrid::new`] builds (`16^3` cells); see the widths
/// in the module doc.
pub const GRID_MAX_DEPTH: u8 = 4;

/// A set-up's map from local cell indices `(iu, iv, iw)` to the linear
/// index in original coordinates: `base + iu step[0] + iv step[1] + iw
/// step[2]` (a mirrored axis counts down from `N - 1`).
#[derive(Clone, Copy, Debug, Default)]
struct Indexing {
    step: [i64; 3],
    base: i64,
}

/// What a grid cell holds.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Slot {
    Empty,
    /// The node whose box is the cell, and the cell.
    Node {
        node: u32,
        cell: CellBox,
    },
    /// A leaf at the cell's depth or coarser, and its box.
    Leaf {
        leaf: u32,
        kind: NodeKind,
        cell: CellBox,
    },
}

/// What a tree holds at depth `D`, as a dense `2^D` grid: each cell's
/// node, or the leaf that covers it, or nothing. Built once per tree
/// (`16^3` cells at most: 4,096 slots of 24 bytes), it lets a query from `Start::Grid`
/// start every ray below depth `D`. (A separate occupancy bitmap in front
/// of the slots measured slower: 4,889 M against 4,850 M instructions for
/// the iso512 frame, the slots fit the cache. The node slots carry their
/// cell, which `CellBox::from_cell` would rebuild at 34 instructions a
/// visit.)
/// It borrows its tree, so it cannot be used with another.
#[derive(Clone, Debug)]
pub struct TopGrid<'t> {
    tree: &'t Tree,
    depth: u8,
    slots: Vec<Slot>,
    /// Per set-up (`Setup::id`), its [`Indexing`].
    indexing: [Indexing; 24],
}

impl<'t> TopGrid<'t> {
    /// The grid of `tree` at depth `depth`, at most [`GRID_MAX_DEPTH`] (a
    /// deeper request builds that depth; 0 is the root alone).
    pub fn new(tree: &'t Tree, depth: u8) -> TopGrid<'t> {
        let depth = depth.min(GRID_MAX_DEPTH).min(MAX_DEPTH);
        let n = 1usize << depth;
        let mut indexing = [Indexing::default(); 24];
        for (id, ix) in indexing.iter_mut().enumerate() {
            let s = Setup::by_id(id);
            for k in 0..3 {
                let stride = 1i64 << (depth as u32 * (2 - s.axes[k] as u32));
                if s.mirror[k] {
                    ix.step[k] = -stride;
                    ix.base += (n as i64 - 1) * stride;
                } else {
                    ix.step[k] = stride;
                }
            }
        }
        let mut g = TopGrid {
            tree,
            depth,
            indexing,
            slots: vec![Slot::Empty; n * n * n],
        };
        g.fill(tree, tree.root_child(), CellBox::ROOT);
        g
    }

    /// The grid's depth `D`.
    pub fn depth(&self) -> u8 {
        self.depth
    }

    /// The tree it was built from.
    pub fn tree(&self) -> &'t Tree {
        self.tree
    }

    fn index(&self, cell: [u32; 3]) -> usize {
        let d = self.depth as u32;
        ((cell[0] as usize) << (2 * d)) | ((cell[1] as usize) << d) | cell[2] as usize
    }

    /// Fill the cells of `box_` (at the grid's depth or coarser) from what
    /// the tree holds there.
    fn fill(&mut self, tree: &Tree, child: Child, box_: CellBox) {
        match child {
            Child::Empty => {}
            Child::Leaf { leaf, kind } => {
                // Every grid cell inside the leaf's box.
                let k = 1u32 << (self.depth - box_.depth());
                let base = box_.origin().map(|o| o >> (MAX_DEPTH - self.depth));
                for x in 0..k {
                    for y in 0..k {
                        for z in 0..k {
                            let i = self.index([base[0] + x, base[1] + y, base[2] + z]);
                            self.slots[i] = Slot::Leaf { leaf, kind, cell: box_ };
                        }
                    }
                }
            }
            Child::Node(j) => {
                if box_.depth() == self.depth {
                    let i = self.index(box_.cell());
                    self.slots[i] = Slot::Node { node: j, cell: box_ };
                } else {
                    let n = tree.nodes()[j as usize];
                    for c in 0..8 {
                        self.fill(tree, n.child(c), box_.child(c));
                    }
                }
            }
        }
    }
}

/// The line walk through the grid (see the module doc), for a ray that
/// starts outside the cube (`Start::Grid` walks the others from the root).
pub(super) fn grid_walk<M: Mode>(grid: &TopGrid<'_>, ray: &IndexRay, mode: M, stats: &mut Stats) -> Option<Hit> {
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let root = setup.root_seg(ray);
    debug_assert_eq!(root.wo, NO_CLIP);
    let d = grid.depth as u32;
    let n = 1i64 << d;
    let s = root.seg;
    let (du, dv) = (s.b[0] - s.a[0], s.b[1] - s.a[1]);
    debug_assert!(du >= 0 && dv >= 0, "the local frame has non-negative slopes");
    // The line at w = 0, scaled by N: the grid planes are multiples of E.
    let (au, av) = (s.a[0] << d, s.a[1] << d);
    let closed_below = [!setup.mirror[0], !setup.mirror[1], !setup.mirror[2]];
    let lc = closed_below[0] as u8 | (closed_below[1] as u8) << 1 | (closed_below[2] as u8) << 2;
    // The cell just before a point on an axis that moves (`ceil(x / E) - 1`
    // either way), or the one that holds the constant coordinate.
    let before = |x: i64| ((x + (E - 1)) >> E_LOG2) - 1;
    let holds = |x: i64, below: bool| if below { x >> E_LOG2 } else { before(x) };
    // The walk starts just before the lower plane of layer `l0`, the first
    // layer in which the line can be inside the grid: before the plane
    // `w = l0 E` (scaled) a coordinate that rises into the grid is still
    // below 0 (`floor(-Au / du)` is the layer where it reaches 0), so no
    // cell is skipped. A constant coordinate outside the grid never enters.
    let mut l0 = 0i64;
    if du > 0 {
        if au < 0 {
            l0 = l0.max(-au / du);
        }
    } else if !(0..n).contains(&holds(au, closed_below[0])) {
        return None;
    }
    if dv > 0 {
        if av < 0 {
            l0 = l0.max(-av / dv);
        }
    } else if !(0..n).contains(&holds(av, closed_below[1])) {
        return None;
    }
    // (`l0 = N` can still meet the grid: at its far plane when `w` is
    // closed above.)
    if l0 > n {
        return None;
    }
    // Every axis at the cell the line is in just before `w = l0 E`.
    let (pu, pv) = (au + du * l0, av + dv * l0);
    let mut iu = if du > 0 { before(pu) } else { holds(au, closed_below[0]) };
    let mut iv = if dv > 0 { before(pv) } else { holds(av, closed_below[1]) };
    let mut iw = l0 - 1;
    // The walk's three decisions, each the difference of two crossings'
    // scaled parameters: `a = nu - (iw + 1) du` (`u` before `w` when < 0,
    // `nu` the distance from the line's `u` at w = 0 to the next `u` plane),
    // `b` the same for `v`, `c = nu dv - nv du` (`u` before `v` when < 0).
    // An axis that does not move is far behind every real crossing.
    const FAR: i64 = i64::MAX / 4;
    let nu = ((iu + 1) << E_LOG2) - au;
    let nv = ((iv + 1) << E_LOG2) - av;
    let mut a = if du > 0 { nu - l0 * du } else { FAR };
    let mut b = if dv > 0 { nv - l0 * dv } else { FAR };
    let mut c = match (du > 0, dv > 0) {
        (true, true) => nu * dv - nv * du,
        (true, false) => -FAR,
        (false, _) => FAR,
    };
    let (c_u, c_v) = (dv << E_LOG2, du << E_LOG2);
    // Linear index of the cell in original coordinates, and its change per
    // step on each local axis.
    let Indexing { step, base } = grid.indexing[setup.id as usize];
    let mut idx = base + iu * step[0] + iv * step[1] + iw * step[2];

    let mut w = Walker::new(grid.tree, setup, mode);
    let mut rejected = u32::MAX;
    // The cell (iu, iv, iw) of the grid at linear index idx: the hit, if
    // the ray stops there.
    macro_rules! visit {
        ($iu:expr, $iv:expr, $iw:expr, $idx:expr) => {{
            let (cu, cv, cw, i) = ($iu, $iv, $iw, $idx as usize);
            match grid.slots[i] {
                Slot::Leaf { leaf, kind, cell } => {
                    if leaf != rejected {
                        if !M::TESTS_LEAVES || w.mode.accept(leaf, kind, M::cell(cell)) {
                            stats.nodes_visited += w.visited;
                            stats.leaves_tested += 1;
                            return Some(make_hit(ray, leaf, kind, cell));
                        }
                        rejected = leaf;
                    }
                }
                Slot::Node { node, cell } => {
                    // The ray in the cell's frame, directly
                    // (`Setup::seg_for` with the cell's mirrored index).
                    let a = [au - (cu << E_LOG2) + du * cw, av - (cv << E_LOG2) + dv * cw];
                    let seg = Seg {
                        a,
                        b: [a[0] + du, a[1] + dv],
                    };
                    let st = setup.state_fast(&seg);
                    debug_assert_ne!(st, 0, "a crossed cell has crossed children");
                    if enter(&mut w, node, M::cell(cell), &seg, st, grid.depth as usize) {
                        stats.nodes_visited += w.visited;
                        stats.leaves_tested += 1;
                        return Some(make_hit(ray, w.leaf, w.kind, w.hit_cell(cell, grid.depth as usize)));
                    }
                }
                Slot::Empty => {}
            }
        }};
    }
    macro_rules! step_u {
        () => {
            iu += 1;
            a += E;
            c += c_u;
            idx += step[0];
        };
    }
    macro_rules! step_v {
        () => {
            iv += 1;
            b += E;
            c -= c_v;
            idx += step[1];
        };
    }
    macro_rules! step_w {
        () => {
            iw += 1;
            a -= du;
            b -= dv;
            idx += step[2];
        };
    }
    loop {
        // The plane the line crosses next: the one crossed strictly first
        // when there is one (`u` before `w`, and before `v` either directly
        // or because `v` comes after `w`; the same for `v`; `w` before both)
        // ...
        if a < 0 && (b > 0 || c < 0) {
            step_u!();
        } else if b < 0 && (a > 0 || c > 0) {
            step_v!();
        } else if a > 0 && b > 0 {
            step_w!();
        } else {
            // ... else every plane of the tie at once.
            let su = (a <= 0) & (c <= 0);
            let sv = (b <= 0) & (c >= 0);
            let sw = (a >= 0) & (b >= 0);
            let set = su as u8 | (sv as u8) << 1 | (sw as u8) << 2;
            debug_assert_ne!(set, 0);
            if set & lc != 0 && set & !lc != 0 {
                // The crossing point's own cell: the closed-below axes
                // advanced.
                let p = set & lc;
                let (pu, pv, pw) = ((p & 1) as i64, ((p >> 1) & 1) as i64, ((p >> 2) & 1) as i64);
                let (qu, qv, qw) = (iu + pu, iv + pv, iw + pw);
                if ((qu | qv | qw) as u64) < n as u64 {
                    visit!(qu, qv, qw, idx + pu * step[0] + pv * step[1] + pw * step[2]);
                }
            }
            if su {
                step_u!();
            }
            if sv {
                step_v!();
            }
            if sw {
                step_w!();
            }
        }
        if ((iu | iv | iw) as u64) < n as u64 {
            visit!(iu, iv, iw, idx);
        } else if iu >= n || iv >= n || iw >= n {
            break;
        }
    }
    stats.nodes_visited += w.visited;
    None
}
