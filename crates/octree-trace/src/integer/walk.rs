//! The one walk: depth-first, front to back, below a node, for every query
//! (`query.rs`: from the root, a fork node or a resume point; first hit,
//! leaf filter or surface test) and for `trace_lod`. What differs between them is a [`Mode`]:
//! whether the walk carries each box's cell, whether it stops at a node
//! (level of detail), and whether it takes a leaf as its hit or goes on
//! behind it (a leaf filter, such as the sub-voxel surface test). The plain
//! first-hit mode carries nothing and its hooks are constants, so the
//! compiled loop is the one the walk had before it was made generic
//! (measured under callgrind on the depth-9 sphere of `examples/profile.rs`:
//! 3,435 instructions per ray before, 3,442 after).
//!
//! A node visit's cost is mostly its state byte (`Setup::state_fast`: six
//! ranks, two table loads, two products, four sign tests). Full tracing on
//! a SIMD path goes through the packet kernel (`packet.rs`) and, one ray at
//! a time, through the top grid (`grid.rs`) before this walk; what else was
//! tried here and measured is in `docs/BENCHMARKS.md` (issue 12's traversal
//! work).

use octree_core::{CellBox, Child, Node, NodeKind, Tree};
use octree_tables::child_order;

use super::BRANCH;
use super::seg::{ClipSeg, Seg, child_seg};
use super::setup::{POPCOUNT, Setup};

/// What a walk does where the entry points differ. Every hook is called on
/// the hot path; the defaults are what the plain first-hit walk does.
pub(super) trait Mode {
    /// The cell of a box as the walk carries it: [`CellBox`] for modes that
    /// look at cells, `()` for those that do not (the cell of the hit is
    /// rebuilt from the branch afterwards, at no cost per node).
    type Cell: Copy;
    /// The cell as carried, from a box's cell.
    fn cell(cell: CellBox) -> Self::Cell;
    /// Child `c`'s cell.
    fn child(cell: Self::Cell, c: u8) -> Self::Cell;
    /// Whether the walk stops at `node` (crossed, with crossed non-empty
    /// children) instead of descending; the mode records what it stopped at.
    #[inline(always)]
    fn stop(&mut self, _node: u32, _cell: Self::Cell) -> bool {
        false
    }
    /// Whether [`Mode::accept`] looks at leaves; when not, it is never
    /// called and every leaf the walk meets is the hit.
    const TESTS_LEAVES: bool = false;
    /// Whether `leaf` (of `kind`, cell `cell`) is the hit; when not, the
    /// walk goes on behind it.
    #[inline(always)]
    fn accept(&mut self, _leaf: u32, _kind: NodeKind, _cell: Self::Cell) -> bool {
        true
    }
}

/// The first occupied leaf: the plain trace.
pub(super) struct First;

impl Mode for First {
    type Cell = ();
    #[inline(always)]
    fn cell(_: CellBox) {}
    #[inline(always)]
    fn child(_: (), _: u8) {}
}

/// The walk's state shared by every level: the tree, the ray's setup, the
/// mode, and the branch to the hit, filled on the way back up.
pub(super) struct Walker<'a, M> {
    pub(super) nodes: &'a [Node],
    pub(super) setup: &'static Setup,
    pub(super) mode: M,
    pub(super) visited: u64,
    /// On a hit: the node at each depth of the branch ...
    pub(super) branch: [u32; BRANCH],
    /// ... and the child taken there (the last one is the hit leaf).
    pub(super) kids: [u8; BRANCH],
    /// On a hit: the number of branch entries, and the leaf.
    pub(super) len: usize,
    pub(super) leaf: u32,
    pub(super) kind: NodeKind,
}

impl<'a, M: Mode> Walker<'a, M> {
    /// A walker over `tree` for a ray with `setup`, before any step.
    pub(super) fn new(tree: &'a Tree, setup: &'static Setup, mode: M) -> Walker<'a, M> {
        Walker {
            nodes: tree.nodes(),
            setup,
            mode,
            visited: 0,
            branch: [0; BRANCH],
            kids: [0; BRANCH],
            len: 0,
            leaf: 0,
            kind: NodeKind::BoundaryVoxel,
        }
    }

    /// Whether child `c` of `n` (a leaf, `n` at `depth`, the leaf's cell
    /// `cell`) is the hit; if so it is recorded.
    #[inline(always)]
    pub(super) fn take(&mut self, n: &Node, c: u8, cell: M::Cell, depth: usize) -> bool {
        if M::TESTS_LEAVES
            && let Child::Leaf { leaf, kind } = n.child(c)
            && !self.mode.accept(leaf, kind, cell)
        {
            return false;
        }
        self.hit(n, c, depth);
        true
    }

    /// The hit leaf's cell, from `cell`, the box at depth `from` of the
    /// branch to it (the children taken below are `kids[from..len]`).
    #[inline]
    pub(super) fn hit_cell(&self, cell: CellBox, from: usize) -> CellBox {
        self.kids[from..self.len].iter().fold(cell, |c, &k| c.child(k))
    }

    /// Child `c` of `n` is the hit leaf, `n` at `depth`.
    #[cold]
    fn hit(&mut self, n: &Node, c: u8, depth: usize) {
        if let Child::Leaf { leaf, kind } = n.child(c) {
            self.leaf = leaf;
            self.kind = kind;
        }
        self.len = depth + 1;
    }

    /// Walk below `node` (cell `cell`, at `depth`, whose box lies at or
    /// after the ray's start by `seg.wo`) with the ray's `state` there.
    #[inline]
    pub(super) fn below(&mut self, node: u32, cell: M::Cell, seg: &ClipSeg, state: u8, depth: usize) -> bool {
        if seg.wo == super::NO_CLIP {
            enter(self, node, cell, &seg.seg, state, depth)
        } else {
            walk_clip(self, node, cell, seg, state, depth)
        }
    }

    /// Walk into child `c` of `n` (an intermediate node, `n` at `depth`, the
    /// child's cell `cell`), from the ray `seg` in `n`'s box.
    #[inline(always)]
    pub(super) fn descend(&mut self, n: &Node, c: u8, cell: M::Cell, seg: &ClipSeg, depth: usize) -> bool {
        let bit = 1u8 << c;
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let cs = self.setup.child_seg_clip(seg, c);
        if cs.wo == super::NO_CLIP {
            let st = self.setup.state_fast(&cs.seg);
            st != 0 && enter(self, j, cell, &cs.seg, st, depth + 1)
        } else {
            let st = self.setup.state_direct(&cs);
            st != 0 && walk_clip(self, j, cell, &cs, st, depth + 1)
        }
    }
}

/// Count a visit to `node` (state `state`) and walk below it if the ray
/// crosses a non-empty child. The test sits in the parent so that the many
/// dead ends (crossed nodes with no non-empty child on the ray, ~4 of the
/// ~15 nodes a primary ray visits) cost no call.
#[inline(always)]
pub(super) fn enter<M: Mode>(w: &mut Walker<M>, node: u32, cell: M::Cell, seg: &Seg, state: u8, depth: usize) -> bool {
    w.visited += 1;
    let n = w.nodes[node as usize];
    let live = state & n.child_mask();
    if live == 0 {
        return false;
    }
    if w.mode.stop(node, cell) {
        return true;
    }
    walk(w, n, node, cell, seg, live, depth)
}

/// Depth-first, front-to-back walk below `node` (record `n`, cell `cell`,
/// at path depth `depth`), in a box wholly in front of the ray's start;
/// `live` (not 0): the crossed non-empty children, a subset of a chain and
/// so a chain. Recursion measured faster than an explicit stack here (275
/// vs 320 ns/ray on the depth-9 sphere, at about the same instruction
/// count): the call frames need no initialisation and hold only what is
/// live, and the loop's frame round trips through memory sit on its
/// critical path. The depth is bounded by `MAX_DEPTH`.
#[allow(clippy::too_many_arguments)] // Private; the arguments are one level's whole state.
fn walk<M: Mode>(w: &mut Walker<M>, n: Node, node: u32, cell: M::Cell, seg: &Seg, live: u8, depth: usize) -> bool {
    debug_assert!(
        child_order(live, w.setup.octant).chain,
        "state byte {live:#010b} is not a chain: arithmetic error"
    );
    let mut list = w.setup.order[live as usize];
    while list != 0 {
        let c = (list & 7) as u8;
        let h = ((list >> 3) & 7) as u8;
        list >>= 8;
        let bit = 1u8 << c;
        let cc = M::child(cell, c);
        if n.leaf_mask() & bit != 0 {
            if w.take(&n, c, cc, depth) {
                w.branch[depth] = node;
                w.kids[depth] = c;
                return true;
            }
            continue;
        }
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let cs = child_seg(seg, h);
        let st = w.setup.state_fast(&cs);
        debug_assert_ne!(st, 0, "a crossed child has crossed children");
        if enter(w, j, cc, &cs, st, depth + 1) {
            w.branch[depth] = node;
            w.kids[depth] = c;
            return true;
        }
    }
    false
}

/// As [`walk`], in a box that holds the ray's start; children in front of
/// the start continue with [`walk`].
fn walk_clip<M: Mode>(w: &mut Walker<M>, node: u32, cell: M::Cell, seg: &ClipSeg, state: u8, depth: usize) -> bool {
    w.visited += 1;
    let n = w.nodes[node as usize];
    let crossed = state & n.child_mask();
    if crossed != 0 && w.mode.stop(node, cell) {
        return true;
    }
    let ord = child_order(crossed, w.setup.octant);
    debug_assert!(ord.chain, "state byte {state:#010b} is not a chain: arithmetic error");
    for &c in ord.children() {
        let cc = M::child(cell, c);
        let found = if n.leaf_mask() & (1 << c) != 0 {
            w.take(&n, c, cc, depth)
        } else {
            w.descend(&n, c, cc, seg, depth)
        };
        if found {
            w.branch[depth] = node;
            w.kids[depth] = c;
            return true;
        }
    }
    false
}
