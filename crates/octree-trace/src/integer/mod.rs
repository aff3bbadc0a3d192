//! The paper's integer traversal (section 4): main direction, state byte
//! from three 2D projections AND-ed, child order from a table, top-down
//! descent by averaging the points on the lower and upper planes.
//!
//! # Arithmetic
//! Every box is seen in its own *local frame*: the ray is mirrored once so
//! that it travels towards `+` on every axis, and each box spans `[0, E]`
//! on every axis with `E = 2^28` ticks at every depth. The ray in a box is
//! its two points on the box's lower and upper main planes, `A = (Au, Av)`
//! at `w = 0` and `B = (Bu, Bv)` at `w = E` (`u`, `v` the other axes in
//! increasing order, `w` the main axis). The paper's mean `(A + B) / 2` is
//! the crossing of the middle plane; descending into a child *doubles* the
//! child's half of the box back to `[0, E]`, so the child's points are
//! `2A - hE`, `A + B - hE` or `2B - hE` (`h` the child's half on that axis):
//! integer, exact, and no rounding happens at any depth. Nothing drifts, so
//! the depth limit is the cube's (14), not the arithmetic's.
//!
//! Widths: the ray's points at the root are `i64` ticks (14 fraction bits per
//! integer unit; see `ray::FRAC_BITS`). `IndexRay` admits points within
//! `[-2^14, 2 * 2^14]` units on the root planes, so the slope `s` of a
//! non-main axis against the main axis is at most 3 (at most 1, plus a tick,
//! for rays made from a direction, whose main axis is the largest). In a box
//! the ray crosses, `A` and `B` then lie within `(s + 1)E` of the box and
//! `|B - A| <= sE`: in the doubled coordinates of the state-byte test the
//! points lie within `[-6E, 8E]` and `|dU| <= 6E` (`seg_for` rejects boxes
//! whose points lie farther, as they cannot be crossed). The `uv` test's
//! cross product `K` and its corner offsets then stay below `2^63`
//! (`Setup::state_fast`), so the whole fast path is `i64`; only the direct
//! test of the boxes that hold the ray's start forms `i128` products.
//! Nothing in the traversal needs the main axis to be the largest; only
//! these bounds do.
//!
//! # The ray it answers for
//! A ray is held as its two points on the root's lower and upper main
//! planes in fixed point, `2^-14` integer units (`ray::FRAC_BITS`): a ray
//! given in floats is rounded there once, and the traversal is exact for
//! that rounded line. A ray given exactly through an edge or a corner of a
//! cell is therefore answered for its rounding, which may pass a hair to one
//! side (checked from outside with an exact rational oracle: every ray the
//! fixed-point form holds exactly matched the half-open rule).
//!
//! # Modules
//! - `setup`: the 24 per-ray set-ups and their tables, the ray in a box's
//!   frame; `seg`: the ray in a box and the exact maps to a child and back;
//! - `state`: the state byte (fast path and direct test); `interval`: the
//!   rational parameter intervals of the direct test;
//! - `walk`: the one walk, generic over a `Mode` (first hit, leaf filter,
//!   level of detail); this file: the walk set up at the root, at a fork
//!   node or at a resume point; `query`: the one entry point (`Query`,
//!   `trace_packet`) over them, the surface test's refinement inside;
//! - `grid`: the top of the tree as a dense grid, crossed by an exact line
//!   walk; `packet`: the packet kernel, generic over its lanes' arithmetic,
//!   and `simd`: its AVX2 and AVX-512 forms and their run-time choice;
//! - `entry`: the hit's ray parameter (the only rounding); `lod`: the
//!   level-of-detail mode.
//!
//! # Boundary rule
//! Cells are half-open `[lo, hi)` in the original frame. Mirroring an axis
//! maps such a cell to `(lo', hi']`, so in the local frame a mirrored axis
//! uses cells open below and closed above; the rule travels with the
//! mirroring and the traversal is exact for the fixed-point ray it is given
//! (the same leaf as `reference::trace`, tested exhaustively). Because cells
//! partition space, a point of the ray always lies in exactly one cell: no
//! ray passes between two *face*-adjacent leaves (walls, quads and blocks
//! are tested at depths 10 and 14). The rule is **not** watertight for two
//! leaves that share only an edge: a line through that edge, pointing
//! between them (e.g. children 2 and 4, a line through `x = y = h` with
//! slope +1 in `xy`), owns only points of the other two cells
//! (`reference::tests::diagonal_pair_lets_the_perpendicular_ray_through_their_edge`).
//! Watertightness at edges as well would take closed cells with a tie
//! rule, and they make the crossed set at a corner non-chains (all 8
//! children on the main diagonal), so this is a documented limit, not a bug.
//! Ties need no breaking beyond this: a ray through an edge or a corner
//! visits, in order, the cells that own the points it passes.
//!
//! # The state byte
//! In a box the crossed children are the children the ray has a point in.
//! The paper computes them from three projections: in the two planes that
//! contain the main axis (`uw`, `vw`), the candidates follow from where
//! `A`, the mean `M` and `B` lie against the box's planes: their categories
//! (`octree_tables::category`) index `octree_tables::projection_candidates`,
//! no multiplication. Here each setup holds that table for its mirroring,
//! derived from it at compile time, with the quarters already turned into
//! children and indexed by the points' *ranks* (`floor + ceil` of `x / E`,
//! two shifts) so that the categories' comparisons and clamps fold into it. In the `uv` plane a
//! quarter is crossed when the ray's parameter intervals inside its `u` half
//! and its `v` half overlap: the quarter's upper-left corner lies above the
//! line and its lower-right corner below it. The side of every lattice point
//! `(iE, jE)` is one cross product `K` of the centre plus multiples of
//! `E dU`, `E dV` (shifts): two multiplications per box, as the paper
//! counts, and eight comparisons. The AND of the three candidate bytes is
//! exact (Helly's theorem in 1D: three intervals of the main-axis parameter
//! that meet pairwise share a point).
//!
//! A ray that starts inside the cube is clipped to `w >= start`. The few
//! boxes whose slab contains the start (at most a handful per ray) use a
//! direct interval test per child instead of the table, with the start as a
//! fourth interval; once a box lies wholly in front of the start its subtree
//! takes the fast path.

use octree_core::{CellBox, Child, MAX_DEPTH, NodeKind, Tree};
use octree_tables::child_order;

use crate::ray::{IndexRay, ROOT_TICKS};
use crate::{Hit, Path, Stats};

mod entry;
mod grid;
mod interval;
mod packet;
mod query;
mod seg;
mod setup;
// The packet kernel's SIMD paths: the one module allowed `unsafe`.
#[allow(unsafe_code)]
mod simd;
mod state;
#[cfg(test)]
mod tests;
mod walk;
// Level-of-detail traversal: a mode of the walk.
mod lod;

pub(crate) use entry::entry_t;
use entry::make_hit;
pub use grid::{GRID_MAX_DEPTH, TopGrid};
pub use lod::{Lod, LodHit, LodTarget, trace_lod};
pub use packet::PACKET_LANES;
#[cfg(feature = "reference")]
pub(crate) use query::trace_packet_filtered;
pub use query::{Query, Start, Stop, trace_packet};
use seg::{ClipSeg, parent_seg};
use setup::Setup;
pub use simd::Simd;
pub(crate) use simd::fan_on;
use walk::{First, Mode, Walker};

/// Edge of every box in its local frame, ticks.
const E: i64 = ROOT_TICKS;
/// `E = 2^E_LOG2`: the categories are read off the bits of a coordinate.
const E_LOG2: u32 = 28;
const _: () = assert!(E == 1 << E_LOG2);
/// Marks "no start clip in this box".
const NO_CLIP: i64 = i64::MIN;
/// Entries of a branch: nodes live at depths `0..MAX_DEPTH`, one per depth
/// plus the hit leaf's parent at most at `MAX_DEPTH - 1`.
const BRANCH: usize = MAX_DEPTH as usize + 1;

/// Decides whether a leaf the traversal meets is the ray's hit: `false`
/// rejects it and the traversal goes on behind it, in ray order. The
/// sub-voxel surface test is one (a leaf whose surface the ray misses
/// inside the cell is no hit). A closure `FnMut(leaf, kind, cell) -> bool`
/// is one.
pub trait LeafFilter {
    /// Whether `leaf` (of `kind`, in `cell`) is the hit.
    fn accept(&mut self, leaf: u32, kind: NodeKind, cell: CellBox) -> bool;
}

impl<F: FnMut(u32, NodeKind, CellBox) -> bool> LeafFilter for F {
    #[inline]
    fn accept(&mut self, leaf: u32, kind: NodeKind, cell: CellBox) -> bool {
        self(leaf, kind, cell)
    }
}

/// The walk's mode for a [`LeafFilter`]: it carries cells for the filter.
struct Filtered<'f, F: ?Sized>(&'f mut F);

impl<F: LeafFilter + ?Sized> Mode for Filtered<'_, F> {
    type Cell = CellBox;
    #[inline(always)]
    fn cell(cell: CellBox) -> CellBox {
        cell
    }
    #[inline(always)]
    fn child(cell: CellBox, c: u8) -> CellBox {
        cell.child(c)
    }
    const TESTS_LEAVES: bool = true;
    #[inline(always)]
    fn accept(&mut self, leaf: u32, kind: NodeKind, cell: CellBox) -> bool {
        self.0.accept(leaf, kind, cell)
    }
}

/// First leaf hit by `ray` from the root: `Query::default().run(..)`
/// ([`Query`]), the shorthand of the commonest query. O(nodes visited), no
/// allocation; never fails.
pub fn trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    from_root(tree, ray, First, None, stats)
}

/// The walk from the root.
fn from_root<M: Mode>(
    tree: &Tree,
    ray: &IndexRay,
    mut mode: M,
    mut path: Option<&mut Path>,
    stats: &mut Stats,
) -> Option<Hit> {
    if let Some(p) = path.as_deref_mut() {
        p.len = 0;
    }
    let (setup, seg, state) = at_root(ray)?;
    match tree.root_child() {
        Child::Empty => None,
        Child::Leaf { leaf, kind } => {
            let root = CellBox::ROOT;
            (!M::TESTS_LEAVES || mode.accept(leaf, kind, M::cell(root))).then(|| make_hit(ray, leaf, kind, root))
        }
        Child::Node(_) => run(tree, ray, setup, mode, (0, CellBox::ROOT, 0), &seg, state, path, stats),
    }
}

/// The ray's set-up, its segment in the root and its state there; `None`
/// when it misses the cube or crosses no child of the root.
#[inline]
fn at_root(ray: &IndexRay) -> Option<(&'static Setup, ClipSeg, u8)> {
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let seg = setup.root_seg(ray);
    let state = setup.state(&seg);
    (state != 0).then_some((setup, seg, state))
}

/// The walk from a fork node.
fn from_fork<M: Mode>(
    tree: &Tree,
    ray: &IndexRay,
    mode: M,
    start: &Path,
    depth: usize,
    mut path: Option<&mut Path>,
    stats: &mut Stats,
) -> Option<Hit> {
    assert!(depth < start.len as usize, "the fork depth lies on the path");
    if let Some(p) = path.as_deref_mut() {
        p.len = 0;
    }
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let cell = start.cells[depth];
    let seg = setup.seg_for(ray, cell)?;
    let state = setup.state(&seg);
    if state == 0 {
        return None;
    }
    if let Some(p) = path.as_deref_mut() {
        p.nodes[..depth].copy_from_slice(&start.nodes[..depth]);
        p.cells[..depth].copy_from_slice(&start.cells[..depth]);
    }
    let at = (start.nodes[depth], cell, depth);
    run(tree, ray, setup, mode, at, &seg, state, path, stats)
}

/// Walk below node `at.0` (cell `at.1`, depth `at.2`; its box lies at or
/// after the ray's start by `seg.wo`) and turn the walker's branch into the
/// hit and `path`.
#[allow(clippy::too_many_arguments)] // Private; the arguments are the restart's whole state.
fn run<M: Mode>(
    tree: &Tree,
    ray: &IndexRay,
    setup: &'static Setup,
    mode: M,
    at: (u32, CellBox, usize),
    seg: &ClipSeg,
    state: u8,
    mut path: Option<&mut Path>,
    stats: &mut Stats,
) -> Option<Hit> {
    let (node, cell, depth) = at;
    let mut w = Walker::new(tree, setup, mode);
    let found = w.below(node, M::cell(cell), seg, state, depth);
    stats.nodes_visited += w.visited;
    if !found {
        return None;
    }
    stats.leaves_tested += 1;
    let mut cell = cell;
    for k in depth..w.len {
        if let Some(p) = path.as_deref_mut() {
            p.nodes[k] = w.branch[k];
            p.cells[k] = cell;
        }
        cell = cell.child(w.kids[k]);
    }
    if let Some(p) = path {
        p.len = w.len as u8;
    }
    Some(make_hit(ray, w.leaf, w.kind, cell))
}

/// Where a ray resumes: the branch of nodes whose boxes hold a point `P` of
/// the ray, root first, and which of their children hold `P`.
#[derive(Clone, Copy, Debug)]
pub struct Resume<'a> {
    /// The node at each depth `0..=deepest` (`nodes[0]` the root node).
    pub nodes: &'a [u32],
    /// Their boxes.
    pub cells: &'a [CellBox],
    /// `P` rounded down to integer units: at depth `k` the child holding
    /// `P` is given by bit `13 - k` of each coordinate.
    pub point: [u32; 3],
    /// At depths below this `P` lies farther than the fixed-point rounding
    /// of the ray from every split plane, so the ray crosses the child named
    /// by `point` at `P`; at this depth and deeper nothing is assumed.
    pub robust: usize,
}

/// The walk from a resume point, outwards.
fn resume<M: Mode>(
    tree: &Tree,
    ray: &IndexRay,
    mode: M,
    at: &Resume<'_>,
    path: Option<&mut Path>,
    stats: &mut Stats,
) -> Option<Hit> {
    let levels = at.nodes.len();
    assert!(
        levels > 0 && at.cells.len() == levels,
        "a resume branch has one node and box per depth"
    );
    let mut path = path;
    if let Some(p) = path.as_deref_mut() {
        p.len = 0;
    }
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let mut w = Walker::new(tree, setup, mode);
    let mut found = None;
    // The ray in the box one level deeper, to derive the parent's exactly
    // (without a clip there is no start to carry).
    let mut below: Option<(seg::Seg, u8)> = None;
    let unclipped = ray.start().is_none();
    'levels: for k in (0..levels).rev() {
        let seg = match below {
            Some((child, c)) if unclipped => ClipSeg {
                seg: parent_seg(&child, setup.halves[c as usize]),
                wo: NO_CLIP,
            },
            _ => match setup.seg_for(ray, at.cells[k]) {
                Some(seg) => seg,
                None => {
                    below = None;
                    continue;
                }
            },
        };
        let q = at.point;
        let skip = if k < at.robust { child_at(q, k) } else { 8 };
        if k > 0 {
            // The parent's child holding this box.
            below = Some((seg.seg, child_at(q, k - 1)));
        }
        let state = setup.state(&seg);
        w.visited += 1;
        let n = w.nodes[at.nodes[k] as usize];
        // Skip the crossed children up to and including the one holding P:
        // the earlier ones lie before P, and that one was walked one level
        // deeper (or is P's own empty cell at the deepest level; a leaf
        // there is not skipped).
        // In ray order the crossed children after the skipped one are those
        // with higher local halves (`Setup::later`).
        let deepest_leaf = k + 1 == levels && skip < 8 && n.leaf_mask() & (1 << skip) != 0;
        let skipping = skip < 8 && state & (1 << skip) != 0 && !deepest_leaf;
        let mut todo = state & n.child_mask();
        if skipping {
            todo &= setup.later[skip as usize];
        }
        debug_assert!(
            child_order(state, setup.octant).chain,
            "state byte {state:#010b} is not a chain"
        );
        let cell = at.cells[k];
        let mut list = setup.order[todo as usize];
        while list != 0 {
            let c = (list & 7) as u8;
            list >>= 8;
            let bit = 1u8 << c;
            let cc = M::cell(cell.child(c));
            let hit = if n.leaf_mask() & bit != 0 {
                w.take(&n, c, cc, k)
            } else {
                w.descend(&n, c, cc, &seg, k)
            };
            if hit {
                found = Some((k, c));
                break 'levels;
            }
        }
    }
    stats.nodes_visited += w.visited;
    let (k, c) = found?;
    stats.leaves_tested += 1;
    if let Some(p) = path {
        // The resume branch down to the box the hit was found in, the
        // walker's branch below it.
        p.nodes[..=k].copy_from_slice(&at.nodes[..=k]);
        p.cells[..=k].copy_from_slice(&at.cells[..=k]);
        let mut cell = at.cells[k].child(c);
        for j in k + 1..w.len {
            p.nodes[j] = w.branch[j];
            p.cells[j] = cell;
            cell = cell.child(w.kids[j]);
        }
        p.len = w.len as u8;
    }
    Some(make_hit(ray, w.leaf, w.kind, w.hit_cell(at.cells[k].child(c), k + 1)))
}

/// The child holding the integer point `q` in a box at depth `depth`: bit
/// `MAX_DEPTH - 1 - depth` of each coordinate.
#[inline]
pub(crate) fn child_at(q: [u32; 3], depth: usize) -> u8 {
    let s = MAX_DEPTH as usize - 1 - depth;
    (((q[0] >> s) & 1) << 2 | ((q[1] >> s) & 1) << 1 | ((q[2] >> s) & 1)) as u8
}

/// The ray's state in one box: its points on the box's main planes in the
/// box's local frame. Public so that benchmarks and coherence can compute a
/// state byte for any box directly.
pub struct BoxRay {
    setup: &'static Setup,
    seg: ClipSeg,
}

impl BoxRay {
    /// The ray in `cell`'s local frame, computed directly from the root;
    /// `None` when the ray cannot cross `cell` (or misses the cube).
    pub fn new(ray: &IndexRay, cell: CellBox) -> Option<BoxRay> {
        if ray.misses() {
            return None;
        }
        let setup = Setup::new(ray);
        let seg = setup.seg_for(ray, cell)?;
        Some(BoxRay { setup, seg })
    }

    /// The state byte: bit `c` set iff the ray crosses child `c`. O(1).
    #[inline]
    pub fn state(&self) -> u8 {
        self.setup.state(&self.seg)
    }

    /// The sign octant used with the child-order table.
    pub fn octant(&self) -> u8 {
        self.setup.octant
    }
}
