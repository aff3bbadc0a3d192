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
//! DESIGN.md asks for edge watertightness too; only closed cells with a tie
//! rule give it, and they make the crossed set at a corner non-chains (all 8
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

use std::cmp::Ordering;

use octree_core::{CellBox, Child, MAX_DEPTH, Node, NodeKind, ROOT_EDGE, Tree};
use octree_tables::{CHILD_ORDER, PROJECTION_CANDIDATES, child_order};

use crate::ray::{FRAC_BITS, IndexRay, ROOT_TICKS, other_axes};
use crate::{Hit, Path, Stats};

// Level-of-detail traversal: its own walker over this module's arithmetic.
mod lod;
pub use lod::{Lod, LodHit, LodTarget, trace_lod};

/// Edge of every box in its local frame, ticks.
const E: i64 = ROOT_TICKS;
/// `E = 2^E_LOG2`: the categories are read off the bits of a coordinate.
const E_LOG2: u32 = 28;
const _: () = assert!(E == 1 << E_LOG2);
/// Marks "no start clip in this box".
const NO_CLIP: i64 = i64::MIN;
/// Entries of a branch: nodes live at depths `0..MAX_DEPTH`.
const BRANCH: usize = MAX_DEPTH as usize + 1;
/// First leaf hit by `ray`. O(nodes visited), no allocation; never fails.
pub fn trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let seg = setup.root_seg(ray);
    let state = setup.state(&seg);
    if state == 0 {
        return None;
    }
    match tree.root_child() {
        Child::Empty => None,
        Child::Leaf { leaf, kind } => Some(make_hit(ray, leaf, kind, CellBox::ROOT)),
        Child::Node(_) => run(tree, ray, setup, 0, CellBox::ROOT, &seg, state, 0, None, stats),
    }
}

/// As [`trace`], also filling `path` with the branch to the hit (left with
/// `len = 0` on a miss or a root-leaf hit).
pub fn trace_path(tree: &Tree, ray: &IndexRay, path: &mut Path, stats: &mut Stats) -> Option<Hit> {
    path.len = 0;
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let seg = setup.root_seg(ray);
    let state = setup.state(&seg);
    if state == 0 {
        return None;
    }
    match tree.root_child() {
        Child::Empty => None,
        Child::Leaf { leaf, kind } => Some(make_hit(ray, leaf, kind, CellBox::ROOT)),
        Child::Node(_) => run(tree, ray, setup, 0, CellBox::ROOT, &seg, state, 0, Some(path), stats),
    }
}

/// Trace only inside the subtree of `start.nodes[depth]` (cell
/// `start.cells[depth]`), taking the ray's state for that box directly,
/// without descending from the root: the restart of coherence at a fork
/// node. `path` receives `start`'s first `depth` entries plus the branch
/// found. Returns `None` when the ray hits nothing inside that subtree.
///
/// # Panics
/// If `depth >= start.len`.
pub fn trace_from(
    tree: &Tree,
    ray: &IndexRay,
    start: &Path,
    depth: usize,
    path: &mut Path,
    stats: &mut Stats,
) -> Option<Hit> {
    assert!(depth < start.len as usize, "the fork depth lies on the path");
    path.len = 0;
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
    path.nodes[..depth].copy_from_slice(&start.nodes[..depth]);
    path.cells[..depth].copy_from_slice(&start.cells[..depth]);
    run(
        tree,
        ray,
        setup,
        start.nodes[depth],
        cell,
        &seg,
        state,
        depth,
        Some(path),
        stats,
    )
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

/// The first hit of `ray` at or after a point `P` of it, for a caller who
/// knows that no occupied leaf meets the ray before `P` (the exact
/// schedule's certificate): the traversal resumes in the deepest box of
/// `at`'s branch and walks outwards, at each depth only the children that
/// come after the one holding `P` (the ones before it lie wholly before `P`,
/// so they hold nothing on the ray). It never restarts and never falls back:
/// when the deepest box holds nothing, its parent's later children follow,
/// up to the root. Given the premise, the hit is [`trace`]'s hit.
///
/// # Panics
/// If `at.nodes` is empty or `at.cells` differs from it in length.
pub fn trace_resume(tree: &Tree, ray: &IndexRay, at: &Resume<'_>, stats: &mut Stats) -> Option<Hit> {
    let levels = at.nodes.len();
    assert!(
        levels > 0 && at.cells.len() == levels,
        "a resume branch has one node and box per depth"
    );
    if ray.misses() {
        return None;
    }
    let setup = Setup::new(ray);
    let mut w = Walker::new(tree, setup);
    let mut found = None;
    // The ray in the box one level deeper, to derive the parent's exactly
    // (without a clip there is no start to carry).
    let mut below: Option<(Seg, u8)> = None;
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
        let shift = MAX_DEPTH as usize - 1 - k;
        let skip = if k < at.robust {
            (((q[0] >> shift) & 1) << 2 | ((q[1] >> shift) & 1) << 1 | ((q[2] >> shift) & 1)) as u8
        } else {
            8
        };
        if k > 0 {
            // The parent's child holding this box.
            let ps = MAX_DEPTH as usize - k;
            let pc = (((q[0] >> ps) & 1) << 2 | ((q[1] >> ps) & 1) << 1 | ((q[2] >> ps) & 1)) as u8;
            below = Some((seg.seg, pc));
        }
        let state = setup.state(&seg);
        w.visited += 1;
        let n = w.nodes[at.nodes[k] as usize];
        // Skip the crossed children up to and including the one holding P:
        // the earlier ones lie before P, and that one was walked one level
        // deeper (or is P's own empty cell at the deepest level; a leaf
        // there is not skipped).
        let deepest_leaf = k + 1 == levels && skip < 8 && n.leaf_mask() & (1 << skip) != 0;
        let mut skipping = skip < 8 && state & (1 << skip) != 0 && !deepest_leaf;
        let ord = child_order(state, setup.octant);
        for &c in ord.children() {
            if skipping {
                skipping = c != skip;
                continue;
            }
            let bit = 1u8 << c;
            if n.child_mask() & bit == 0 {
                continue;
            }
            if n.leaf_mask() & bit != 0 {
                w.hit(&n, c, k);
                found = Some((k, c));
                break 'levels;
            }
            let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
            let cs = setup.child_seg_clip(&seg, c);
            let hit = if cs.wo == NO_CLIP {
                let st = setup.state_fast(&cs.seg);
                st != 0 && enter(&mut w, j, &cs.seg, st, k + 1)
            } else {
                let st = setup.state_direct(&cs);
                st != 0 && walk_clip(&mut w, j, &cs, st, k + 1)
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
    let mut cell = at.cells[k].child(c);
    for d in k + 1..w.len {
        cell = cell.child(w.kids[d]);
    }
    Some(make_hit(ray, w.leaf, w.kind, cell))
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

/// The ray inside one box, in the box's local frame.
#[derive(Clone, Copy, Debug)]
struct Seg {
    /// `(Au, Av)`: the ray on the box's lower main plane.
    a: [i64; 2],
    /// `(Bu, Bv)`: on the upper main plane.
    b: [i64; 2],
}

/// A [`Seg`] with the ray's start.
#[derive(Clone, Copy, Debug)]
struct ClipSeg {
    seg: Seg,
    /// Local main coordinate where the ray starts, or [`NO_CLIP`] when the
    /// whole box lies in front of the start.
    wo: i64,
}

/// Per-ray constants: axes, mirroring and candidate-byte tables. There are
/// 24 of them (3 main axes x 8 mirrorings), made at compile time.
#[derive(Clone, Copy)]
struct Setup {
    /// Original axis of local `u`, `v`, `w`.
    axes: [usize; 3],
    /// Whether local `u`, `v`, `w` are mirrored.
    mirror: [bool; 3],
    /// The mirroring as a child-index mask (the table's sign octant).
    octant: u8,
    /// Original child index -> local halves `hu | hv << 1 | hw << 2`.
    halves: [u8; 8],
    /// The `uw` projection: [`tri`] of `(U0, UM, U1)` -> the candidate
    /// children, i.e. `octree_tables::projection_candidates` for this
    /// setup's `(mu, mw)` at the triple's categories, each quarter turned
    /// into its two children (derived from the table at compile time).
    tab_u: [u8; TRI],
    /// The same for the `vw` projection (`mv`, `mw`).
    tab_v: [u8; TRI],
    /// State byte -> its children in ray order, one byte each from the low
    /// end: `0x80 | halves[c] << 3 | c` (0 ends the list). The child order
    /// table's row for this setup's octant with the halves attached,
    /// derived from `octree_tables::CHILD_ORDER` at compile time.
    order: [u32; 256],
    /// `uv` quarter mask (bit `hv * 2 + hu`) -> the children in those quarters.
    uv_children: [u8; 16],
    /// 1 when the upper-left corner test of a `uv` quarter admits equality
    /// (`u`'s lower bound and `v`'s upper bound both closed: `!mu && mv`).
    closed_ul: i64,
    /// 1 when the lower-right corner test admits equality (`mu && !mv`).
    closed_lr: i64,
}

/// Every [`Setup`], indexed by `main * 8 + (mu | mv << 1 | mw << 2)`.
static SETUPS: [Setup; 24] = {
    let mut out = [Setup::make(0, [false; 3]); 24];
    let mut i = 0;
    while i < 24 {
        let m = i / 8;
        let bits = i % 8;
        out[i] = Setup::make(m, [bits & 1 != 0, bits & 2 != 0, bits & 4 != 0]);
        i += 1;
    }
    out
};

/// Popcount of a byte, by table: the build targets baseline x86-64, where
/// `count_ones` is a dozen instructions.
static POPCOUNT: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = (i as u8).count_ones() as u8;
        i += 1;
    }
    t
};

/// The *rank* of a doubled local coordinate: `floor(x / E) + ceil(x / E)`,
/// two shifts. It counts the planes of the lattice `E Z` at or below `x`
/// plus those below it, so it tells apart every gap and every plane, and
/// the [`octree_tables::category`] against `{0, E, 2E}` is
/// `clamp(rank + 1, 0, 6)` (tested against `category`).
#[inline(always)]
fn rank(x: i64) -> i64 {
    (x >> E_LOG2) + ((x + (E - 1)) >> E_LOG2)
}

/// The lowest rank `state_fast` meets: points lie within `[-6E, 8E]`.
const RANK_MIN: i64 = -12;
/// Entries of a projection table: the lowest rank of a triple (29 values)
/// times the rank steps `UM - U0` and `U1 - UM` (0..=6 each, as
/// `U1 - U0 <= 6E`).
const TRI: usize = 29 * 49;

/// Index of the triple `(x0, xm, x1)` (`x0 <= xm <= x1` in `[-6E, 8E]`,
/// `x1 - x0 <= 6E`) in [`Setup::tab_u`]: `49 (r0 - RANK_MIN) + 7 (rm - r0) +
/// (r1 - rm)`. No clamping: the table holds the clamp.
#[inline(always)]
fn tri(x0: i64, xm: i64, x1: i64) -> usize {
    let (r0, rm, r1) = (rank(x0), rank(xm), rank(x1));
    (42 * r0 + 6 * rm + r1 - 49 * RANK_MIN) as usize
}

/// The category of a rank: `clamp(rank + 1, 0, 6)`.
const fn rank_category(r: i64) -> usize {
    let c = r + 1;
    if c < 0 {
        0
    } else if c > 6 {
        6
    } else {
        c as usize
    }
}

/// The categories of [`tri`]'s index `i`.
const fn tri_categories(i: usize) -> (usize, usize, usize) {
    let r0 = (i / 49) as i64 + RANK_MIN;
    let rm = r0 + (i / 7 % 7) as i64;
    let r1 = rm + (i % 7) as i64;
    (rank_category(r0), rank_category(rm), rank_category(r1))
}

impl Setup {
    /// The setup of a ray: its main axis, and its mirroring taken from the
    /// fixed-point points themselves, so that it can never disagree with
    /// them (a zero slope is not mirrored).
    #[inline]
    fn new(ray: &IndexRay) -> &'static Setup {
        let (lower, upper) = ray.planes();
        let positive = ray.positive();
        let slope_neg = |k: usize| {
            let d = upper[k] - lower[k];
            if positive { d < 0 } else { d > 0 }
        };
        let bits = slope_neg(0) as usize | (slope_neg(1) as usize) << 1 | (!positive as usize) << 2;
        &SETUPS[ray.main() * 8 + bits]
    }

    const fn make(m: usize, mirror: [bool; 3]) -> Setup {
        let [u, v] = other_axes(m);
        let axes = [u, v, m];
        let mut octant = 0u8;
        let mut k = 0;
        while k < 3 {
            if mirror[k] {
                octant |= 1 << (2 - axes[k]);
            }
            k += 1;
        }
        let mut halves = [0u8; 8];
        let mut cand_uw = [0u8; 16];
        let mut cand_vw = [0u8; 16];
        let mut quarter_uv = [0u8; 4];
        let mut c = 0;
        while c < 8 {
            let mut h = 0u8;
            let mut k = 0;
            while k < 3 {
                let bit = ((c as u8 >> (2 - axes[k])) & 1) ^ mirror[k] as u8;
                h |= bit << k;
                k += 1;
            }
            halves[c] = h;
            let (hu, hv, hw) = (h & 1, (h >> 1) & 1, (h >> 2) & 1);
            let q_uw = 1u8 << (hw * 2 + hu);
            let q_vw = 1u8 << (hw * 2 + hv);
            let mut q = 0;
            while q < 16 {
                if q as u8 & q_uw != 0 {
                    cand_uw[q] |= 1 << c;
                }
                if q as u8 & q_vw != 0 {
                    cand_vw[q] |= 1 << c;
                }
                q += 1;
            }
            quarter_uv[(hv * 2 + hu) as usize] |= 1 << c;
            c += 1;
        }
        let (mu, mv, mw) = (mirror[0] as usize, mirror[1] as usize, mirror[2] as usize);
        let mut tab_u = [0u8; TRI];
        let mut tab_v = [0u8; TRI];
        let mut i = 0;
        while i < TRI {
            let (c0, cm, c1) = tri_categories(i);
            tab_u[i] = cand_uw[PROJECTION_CANDIDATES[mu][mw][c0][cm][c1] as usize];
            tab_v[i] = cand_vw[PROJECTION_CANDIDATES[mv][mw][c0][cm][c1] as usize];
            i += 1;
        }
        let mut order = [0u32; 256];
        let mut st = 0;
        while st < 256 {
            let ord = &CHILD_ORDER[st][octant as usize];
            let mut k = 0;
            while k < ord.len as usize {
                let c = ord.order[k];
                order[st] |= (0x80 | (halves[c as usize] as u32) << 3 | c as u32) << (8 * k);
                k += 1;
            }
            st += 1;
        }
        let mut uv_children = [0u8; 16];
        let mut q = 0;
        while q < 16 {
            let mut k = 0;
            while k < 4 {
                if q & (1 << k) != 0 {
                    uv_children[q] |= quarter_uv[k];
                }
                k += 1;
            }
            q += 1;
        }
        Setup {
            axes,
            mirror,
            octant,
            halves,
            tab_u,
            tab_v,
            order,
            uv_children,
            closed_ul: (!mirror[0] && mirror[1]) as i64,
            closed_lr: (mirror[0] && !mirror[1]) as i64,
        }
    }

    /// The ray in the root's local frame.
    fn root_seg(&self, ray: &IndexRay) -> ClipSeg {
        let (lower, upper) = ray.planes();
        // With the main axis mirrored the ray meets local w = 0 at the
        // original upper plane.
        let (near, far) = if self.mirror[2] { (upper, lower) } else { (lower, upper) };
        let flip = |k: usize, x: i64| if self.mirror[k] { E - x } else { x };
        let a = [flip(0, near[0]), flip(1, near[1])];
        let b = [flip(0, far[0]), flip(1, far[1])];
        let wo = match ray.start() {
            None => NO_CLIP,
            Some(s) => {
                let w = if self.mirror[2] { E - s } else { s };
                if w <= 0 { NO_CLIP } else { w }
            }
        };
        ClipSeg { seg: Seg { a, b }, wo }
    }

    /// The ray in the local frame of `cell`, computed directly from the root
    /// frame; `None` when the ray cannot cross `cell`.
    fn seg_for(&self, ray: &IndexRay, cell: CellBox) -> Option<ClipSeg> {
        let root = self.root_seg(ray);
        let d = cell.depth() as u32;
        let edge = cell.edge() as i64;
        let o = cell.origin();
        // The cell's lowest corner in the mirrored frame, in units of its edge.
        let k = |axis_k: usize| -> i64 {
            let orig = o[self.axes[axis_k]] as i64;
            let lo = if self.mirror[axis_k] {
                ROOT_EDGE as i64 - orig - edge
            } else {
                orig
            };
            lo / edge
        };
        let (ku, kv, kw) = (k(0), k(1), k(2));
        // i64 suffices: `IndexRay` keeps the root points within
        // [-2^28, 2^29] ticks and its start within 6 * 2^28, cells' corners
        // are below 2^28 ticks and `2^d`, `kw` below 2^14, so every product
        // and sum below stays under 2^46.
        let scale = 1i64 << d;
        let (ra, rb) = (root.seg.a, root.seg.b);
        let local = |a: i64, b: i64, kx: i64| -> i64 {
            // Root-frame line at the cell's lower main plane, shifted to the
            // cell and scaled by 2^d: (a - kx*E/2^d) * 2^d + (b - a) * kw.
            (a - kx * (E >> d)) * scale + (b - a) * kw
        };
        let au = local(ra[0], rb[0], ku);
        let av = local(ra[1], rb[1], kv);
        let du = rb[0] - ra[0];
        let dv = rb[1] - ra[1];
        let bu = au + du;
        let bv = av + dv;
        // A crossed cell [0, E] sees its points within [-sE, (s + 1)E] for a
        // slope s <= 3 (what `IndexRay` admits); anything farther cannot
        // cross. The bound is also what keeps `state_fast`'s products in
        // `i64`.
        if [au, av, bu, bv].iter().any(|x| !(-3 * E..=4 * E).contains(x)) {
            return None;
        }
        let wo = if root.wo == NO_CLIP {
            NO_CLIP
        } else {
            let w = (root.wo - kw * (E >> d)) * scale;
            if w <= 0 {
                NO_CLIP
            } else if w > 2 * E {
                return None;
            } else {
                w
            }
        };
        Some(ClipSeg {
            seg: Seg {
                a: [au, av],
                b: [bu, bv],
            },
            wo,
        })
    }

    /// The state byte of a box: bit `c` set iff the ray crosses child `c`
    /// (original child numbering).
    #[inline]
    fn state(&self, s: &ClipSeg) -> u8 {
        if s.wo != NO_CLIP {
            return self.state_direct(s);
        }
        self.state_fast(&s.seg)
    }

    /// The state byte of a box that lies wholly in front of the ray's start.
    ///
    /// Bounds (doubled local units, slope `s <= 3`): every box it is called
    /// on either is the root (points within `[-2E, 4E]`), or is crossed, or
    /// passed `seg_for`'s check; in each case the points lie within
    /// `[-6E, 8E]` and `|U1 - U0| <= 6E`, so [`tri`] indexes the tables,
    /// `|E - UM| * |dV| <= 42 E^2 < 2^62`, `|K| <= 84 E^2 < 2^62.4` and every
    /// difference formed with `E dU`, `E dV` (under `2^59.6` together) stays
    /// below `2^63`.
    #[inline(always)]
    fn state_fast(&self, s: &Seg) -> u8 {
        // Doubled local coordinates: the box is [0, 2E] with middle plane E.
        let (u0, um, u1) = (2 * s.a[0], s.a[0] + s.b[0], 2 * s.b[0]);
        let (v0, vm, v1) = (2 * s.a[1], s.a[1] + s.b[1], 2 * s.b[1]);
        let cand = self.tab_u[tri(u0, um, u1)] & self.tab_v[tri(v0, vm, v1)];
        // The uv projection. A quarter holding a candidate already has its u
        // interval and its v interval meeting the slab (that is what the uw
        // and vw projections checked), so by Helly in 1D it is crossed iff
        // the two intervals meet each other: the quarter's upper-left corner
        // lies above the line and its lower-right corner below it.
        let (du, dv) = (u1 - u0, v1 - v0);
        // (Returning `cand` early when the candidates share one uv quarter of
        // a box known to be crossed is exact too, and saves ~150 instructions
        // per ray, but measured slower: 301 vs 274 ns/ray, as the branch is
        // unpredictable. Branch-free, the test costs ~30 instructions.)
        if du == 0 || dv == 0 {
            // A constant coordinate's interval is the whole line.
            return cand;
        }
        // c(i, j) = (iE - UM) dV - (jE - VM) dU, the side of lattice point
        // (iE, jE) (negative: above the line), is K + (i-1) E dV - (j-1) E dU:
        // two products for the whole box. Quarter (hu, hv) is crossed iff
        // c(hu, hv+1) < 0 and c(hu+1, hv) > 0, ties included where both
        // bounds are closed (u's lower with v's upper, v's lower with u's
        // upper); the closed flags fold into K.
        let k = (E - um) * dv - (E - vm) * du;
        let (p, q) = (dv << E_LOG2, du << E_LOG2);
        let k1 = k - self.closed_ul;
        let k2 = k + self.closed_lr;
        // Both conditions of a quarter at once: the sign bit of the AND of
        // two differences that are negative exactly when each holds.
        let pq = p + q;
        let sign = |x: i64, y: i64| ((x & y) as u64 >> 63) as usize;
        let m = sign(k1 - p, -q - k2) | sign(k1, -pq - k2) << 1 | sign(k1 - pq, -k2) << 2 | sign(k1 - q, -p - k2) << 3;
        cand & self.uv_children[m]
    }

    /// The state byte by a direct interval test per child (the start, if
    /// any, as one more interval): the boxes that hold the ray's start, and
    /// the independent check of the fast path in tests.
    fn state_direct(&self, s: &ClipSeg) -> u8 {
        let [mu, mv, mw] = self.mirror;
        let (u0, u1) = (2 * s.seg.a[0], 2 * s.seg.b[0]);
        let (v0, v1) = (2 * s.seg.a[1], 2 * s.seg.b[1]);
        let sl = slab(mw);
        let clip = if s.wo == NO_CLIP {
            sl
        } else {
            (
                B {
                    n: s.wo,
                    d: E,
                    closed: true,
                },
                B {
                    n: 1,
                    d: 1,
                    closed: true,
                },
            )
        };
        let mut res = 0u8;
        for c in 0..8u8 {
            let h = self.halves[c as usize];
            let (hu, hv, hw) = ((h & 1) as i64, ((h >> 1) & 1) as i64, ((h >> 2) & 1) as i64);
            let Some(iu) = axis_interval(u0, u1 - u0, hu, mu, sl) else {
                continue;
            };
            let Some(iv) = axis_interval(v0, v1 - v0, hv, mv, sl) else {
                continue;
            };
            let iw = (
                B {
                    n: hw,
                    d: 2,
                    closed: !mw,
                },
                B {
                    n: hw + 1,
                    d: 2,
                    closed: mw,
                },
            );
            if meet(&[iu, iv, iw, sl, clip]) {
                res |= 1 << c;
            }
        }
        res
    }

    /// The ray in child `c` of a box: the child's half of the box doubled
    /// back to `[0, E]`.
    #[inline(always)]
    fn child_seg(&self, s: &Seg, c: u8) -> Seg {
        child_seg(s, self.halves[c as usize])
    }

    /// [`Setup::child_seg`] with the start carried along.
    fn child_seg_clip(&self, s: &ClipSeg, c: u8) -> ClipSeg {
        let upper_w = self.halves[c as usize] & 4 != 0;
        let wo = if s.wo == NO_CLIP {
            NO_CLIP
        } else {
            let w = 2 * s.wo - if upper_w { E } else { 0 };
            if w <= 0 { NO_CLIP } else { w }
        };
        ClipSeg {
            seg: self.child_seg(&s.seg, c),
            wo,
        }
    }
}

/// The inverse of [`child_seg`]: the ray in a box from the ray in its child
/// with local halves `h`. Exact: `child_seg` only doubles and shifts.
#[inline(always)]
fn parent_seg(c: &Seg, h: u8) -> Seg {
    let hu = (h & 1) as i64 * E;
    let hv = ((h >> 1) & 1) as i64 * E;
    let (a0, b0) = (c.a[0] + hu, c.b[0] + hu);
    let (a1, b1) = (c.a[1] + hv, c.b[1] + hv);
    if h & 4 != 0 {
        // Upper child: a' = A + B, b' = 2B.
        let (bu, bv) = (b0 / 2, b1 / 2);
        Seg {
            a: [a0 - bu, a1 - bv],
            b: [bu, bv],
        }
    } else {
        // Lower child: a' = 2A, b' = A + B.
        let (au, av) = (a0 / 2, a1 / 2);
        Seg {
            a: [au, av],
            b: [b0 - au, b1 - av],
        }
    }
}

/// The ray in the child with local halves `h` (`hu | hv << 1 | hw << 2`)
/// of a box: the child's half of the box doubled back to `[0, E]`.
#[inline(always)]
fn child_seg(s: &Seg, h: u8) -> Seg {
    let hu = (h & 1) as i64 * E;
    let hv = ((h >> 1) & 1) as i64 * E;
    let mid = [s.a[0] + s.b[0], s.a[1] + s.b[1]];
    let (lo, hi) = if h & 4 != 0 {
        (mid, [2 * s.b[0], 2 * s.b[1]])
    } else {
        ([2 * s.a[0], 2 * s.a[1]], mid)
    };
    Seg {
        a: [lo[0] - hu, lo[1] - hv],
        b: [hi[0] - hu, hi[1] - hv],
    }
}

/// The walk's state shared by every level: the tree, the ray's setup, and
/// the branch to the hit, filled on the way back up.
struct Walker<'a> {
    nodes: &'a [Node],
    setup: &'static Setup,
    visited: u64,
    /// On a hit: the node at each depth of the branch ...
    branch: [u32; BRANCH],
    /// ... and the child taken there (the last one is the hit leaf).
    kids: [u8; BRANCH],
    /// On a hit: the number of branch entries, and the leaf.
    len: usize,
    leaf: u32,
    kind: NodeKind,
}

impl<'a> Walker<'a> {
    /// A walker over `tree` for a ray with `setup`, before any step.
    fn new(tree: &'a Tree, setup: &'static Setup) -> Walker<'a> {
        Walker {
            nodes: tree.nodes(),
            setup,
            visited: 0,
            branch: [0; BRANCH],
            kids: [0; BRANCH],
            len: 0,
            leaf: 0,
            kind: NodeKind::BoundaryVoxel,
        }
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
}

/// Walk below `node` at `depth` (whose box lies at or after the ray's start
/// by `seg.wo`) and turn the walker's branch into the hit and `path`.
#[allow(clippy::too_many_arguments)] // Private; the arguments are the restart's whole state.
fn run(
    tree: &Tree,
    ray: &IndexRay,
    setup: &'static Setup,
    node: u32,
    cell: CellBox,
    seg: &ClipSeg,
    state: u8,
    depth: usize,
    mut path: Option<&mut Path>,
    stats: &mut Stats,
) -> Option<Hit> {
    let mut w = Walker::new(tree, setup);
    let found = if seg.wo == NO_CLIP {
        enter(&mut w, node, &seg.seg, state, depth)
    } else {
        walk_clip(&mut w, node, seg, state, depth)
    };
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

/// Count a visit to `node` (state `state`) and walk below it if the ray
/// crosses a non-empty child. The test sits in the parent so that the many
/// dead ends (crossed nodes with no non-empty child on the ray, ~4 of the
/// ~15 nodes a primary ray visits) cost no call.
#[inline(always)]
fn enter(w: &mut Walker, node: u32, seg: &Seg, state: u8, depth: usize) -> bool {
    w.visited += 1;
    let n = w.nodes[node as usize];
    let live = state & n.child_mask();
    live != 0 && walk(w, n, node, seg, live, depth)
}

/// Depth-first, front-to-back walk below `node` (record `n`, at path depth
/// `depth`), in a box wholly in front of the ray's start; `live` (not 0):
/// the crossed non-empty children, a subset of a chain and so a chain.
/// Recursion measured faster than an explicit stack here (275 vs 320
/// ns/ray on the depth-9 sphere, at about the same instruction count): the
/// call frames need no initialisation and hold only what is live, and the
/// loop's frame round trips through memory sit on its critical path. The
/// depth is bounded by `MAX_DEPTH`.
fn walk(w: &mut Walker, n: Node, node: u32, seg: &Seg, live: u8, depth: usize) -> bool {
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
        if n.leaf_mask() & bit != 0 {
            w.hit(&n, c, depth);
            w.branch[depth] = node;
            w.kids[depth] = c;
            return true;
        }
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let cs = child_seg(seg, h);
        let st = w.setup.state_fast(&cs);
        debug_assert_ne!(st, 0, "a crossed child has crossed children");
        if enter(w, j, &cs, st, depth + 1) {
            w.branch[depth] = node;
            w.kids[depth] = c;
            return true;
        }
    }
    false
}

/// As [`walk`], in a box that holds the ray's start; children in front of
/// the start continue with [`walk`].
fn walk_clip(w: &mut Walker, node: u32, seg: &ClipSeg, state: u8, depth: usize) -> bool {
    w.visited += 1;
    let n = &w.nodes[node as usize];
    let ord = child_order(state & n.child_mask(), w.setup.octant);
    debug_assert!(ord.chain, "state byte {state:#010b} is not a chain: arithmetic error");
    for &c in ord.children() {
        let bit = 1u8 << c;
        if n.leaf_mask() & bit != 0 {
            w.hit(n, c, depth);
            w.branch[depth] = node;
            w.kids[depth] = c;
            return true;
        }
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let cs = w.setup.child_seg_clip(seg, c);
        let found = if cs.wo == NO_CLIP {
            let st = w.setup.state_fast(&cs.seg);
            st != 0 && enter(w, j, &cs.seg, st, depth + 1)
        } else {
            let st = w.setup.state_direct(&cs);
            st != 0 && walk_clip(w, j, &cs, st, depth + 1)
        };
        if found {
            w.branch[depth] = node;
            w.kids[depth] = c;
            return true;
        }
    }
    false
}

/// A hit on `cell`, with the entry parameter.
fn make_hit(ray: &IndexRay, leaf: u32, kind: NodeKind, cell: CellBox) -> Hit {
    Hit {
        leaf,
        kind,
        cell,
        t: entry_t(ray, cell),
    }
}

/// Ray parameter where `ray` enters `cell`: the main coordinate where the
/// fixed-point line (the one the traversal is exact for) enters the cell,
/// clamped to the ray's start, turned into `t` (`IndexRay::t_at_main`).
/// Only this conversion rounds.
pub(crate) fn entry_t(ray: &IndexRay, cell: CellBox) -> f64 {
    let m = ray.main();
    let (lower, upper) = ray.planes();
    let positive = ray.positive();
    let lo = cell.origin();
    let edge = (cell.edge() as i64) << FRAC_BITS;
    let tick = |axis: usize| (lo[axis] as i64) << FRAC_BITS;
    // Travelling towards +main the entry is the latest of the slabs'
    // entries, towards -main the earliest of their far ends.
    let mut at = if positive { tick(m) } else { tick(m) + edge } as f64;
    for (k, axis) in other_axes(m).into_iter().enumerate() {
        let d = upper[k] - lower[k];
        if d == 0 {
            continue;
        }
        // The plane the line meets first along the direction of travel.
        let plane = if (d > 0) == positive {
            tick(axis)
        } else {
            tick(axis) + edge
        };
        let mk = (plane - lower[k]) as f64 * ROOT_TICKS as f64 / d as f64;
        at = if positive { at.max(mk) } else { at.min(mk) };
    }
    match ray.start() {
        // The start is where the ray begins: t = 0 for a ray made from an
        // origin, later for a ray clipped by coherence.
        Some(s) => {
            let s = s as f64;
            let at = if positive { at.max(s) } else { at.min(s) };
            ray.t_at_main(at).max(0.0)
        }
        None => ray.t_at_main(at),
    }
}

/// A bound of an interval of the main-axis parameter `t` (0 at the box's
/// lower main plane, 1 at the upper): the value `n / d`, `d > 0`.
#[derive(Clone, Copy, Debug)]
struct B {
    n: i64,
    d: i64,
    closed: bool,
}

impl B {
    #[inline]
    fn cmp(self, o: B) -> Ordering {
        (self.n as i128 * o.d as i128).cmp(&(o.n as i128 * self.d as i128))
    }
}

/// The parameter interval of a box's slab along the main axis.
#[inline]
fn slab(mw: bool) -> (B, B) {
    (
        B {
            n: 0,
            d: 1,
            closed: !mw,
        },
        B { n: 1, d: 1, closed: mw },
    )
}

/// The parameter interval where a coordinate `p0 + dp * t` (doubled local
/// units, `dp >= 0`) lies in half `h` (`[hE, (h+1)E)`, or `(hE, (h+1)E]`
/// when mirrored); `None` when empty. A constant coordinate inside the half
/// gives the slab.
#[inline]
fn axis_interval(p0: i64, dp: i64, h: i64, mirrored: bool, slab: (B, B)) -> Option<(B, B)> {
    let lo = h * E;
    let hi = lo + E;
    if dp == 0 {
        let inside = if mirrored {
            p0 > lo && p0 <= hi
        } else {
            p0 >= lo && p0 < hi
        };
        return inside.then_some(slab);
    }
    debug_assert!(dp > 0);
    Some((
        B {
            n: lo - p0,
            d: dp,
            closed: !mirrored,
        },
        B {
            n: hi - p0,
            d: dp,
            closed: mirrored,
        },
    ))
}

/// Whether the intervals share a point.
#[inline]
fn meet(ivs: &[(B, B)]) -> bool {
    let mut lo = ivs[0].0;
    let mut hi = ivs[0].1;
    for &(l, h) in &ivs[1..] {
        match l.cmp(lo) {
            Ordering::Greater => lo = l,
            Ordering::Equal => lo.closed &= l.closed,
            Ordering::Less => {}
        }
        match h.cmp(hi) {
            Ordering::Less => hi = h,
            Ordering::Equal => hi.closed &= h.closed,
            Ordering::Greater => {}
        }
    }
    match lo.cmp(hi) {
        Ordering::Less => true,
        Ordering::Equal => lo.closed && hi.closed,
        Ordering::Greater => false,
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn parent_seg_inverts_child_seg() {
        let mut x = 0x1234_5678_9abc_def1u64;
        let mut next = |span: i64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % (2 * span as u64 + 1)) as i64 - span
        };
        for _ in 0..100_000 {
            let s = Seg {
                a: [next(3 * E), next(3 * E)],
                b: [next(3 * E), next(3 * E)],
            };
            for h in 0..8u8 {
                let p = parent_seg(&child_seg(&s, h), h);
                assert_eq!((p.a, p.b), (s.a, s.b), "h = {h}");
            }
        }
    }

    use super::*;

    fn rng(s: &mut u64) -> u64 {
        *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// The categories the projection tables are built with equal the table
    /// crate's, on and around every plane of the range and between.
    #[test]
    fn rank_gives_the_category() {
        let mut seed = 3u64;
        let mut xs = Vec::new();
        for p in -6..=8i64 {
            for d in -2..=2 {
                xs.push(p * E + d);
            }
        }
        for _ in 0..100_000 {
            xs.push((rng(&mut seed) % (14 * E as u64)) as i64 - 6 * E);
        }
        xs.retain(|x| (-6 * E..=8 * E).contains(x));
        for &x in &xs {
            let c = (rank(x) + 1).clamp(0, 6);
            assert_eq!(c, octree_tables::category(x, E) as i64, "x = {x}");
            assert!(rank(x) >= RANK_MIN);
        }
        // Every triple `state_fast` forms, (2A, A + B, 2B) with A, B in
        // [-3E, 4E] and 0 <= B - A <= 3E, indexes the table, with the three
        // categories.
        for _ in 0..200_000 {
            let a = xs[rng(&mut seed) as usize % xs.len()] / 2 + (rng(&mut seed) % 3) as i64 - 1;
            let d = match rng(&mut seed) % 4 {
                0 => (rng(&mut seed) % 7) as i64 * E / 2,
                _ => (rng(&mut seed) % (3 * E as u64 + 1)) as i64,
            };
            let a = a.clamp(-3 * E, 4 * E);
            let b = (a + d).min(4 * E);
            let (x0, xm, x1) = (2 * a, a + b, 2 * b);
            let i = tri(x0, xm, x1);
            assert!(i < TRI, "{x0} {xm} {x1}");
            let cat = |x: i64| octree_tables::category(x, E) as usize;
            assert_eq!(tri_categories(i), (cat(x0), cat(xm), cat(x1)), "{x0} {xm} {x1}");
        }
    }

    /// The projection fast path equals the direct per-child test on random
    /// and lattice-aligned segments, for every main axis and mirroring.
    #[test]
    fn fast_state_equals_direct() {
        let mut seed = 7u64;
        let picks = [
            -E,
            -E / 2,
            -1,
            0,
            1,
            E / 4,
            E / 2 - 1,
            E / 2,
            E / 2 + 1,
            E - 1,
            E,
            E + 1,
            3 * E / 2,
            2 * E,
        ];
        let mut n = 0;
        for main in 0..3 {
            for positive in [true, false] {
                for _ in 0..20000 {
                    let mut pick = || {
                        let r = rng(&mut seed);
                        if r.is_multiple_of(3) {
                            picks[(r >> 8) as usize % picks.len()]
                        } else {
                            ((r >> 8) % (3 * E as u64)) as i64 - E
                        }
                    };
                    let lower = [pick(), pick()];
                    let mut upper = [pick(), pick()];
                    for k in 0..2 {
                        // Keep the main direction the largest.
                        upper[k] = upper[k].clamp(lower[k] - E, lower[k] + E);
                    }
                    let ray = IndexRay::from_planes(main, lower, upper, positive, None);
                    if ray.misses() {
                        continue;
                    }
                    let setup = Setup::new(&ray);
                    let seg = setup.root_seg(&ray);
                    let direct = setup.state_direct(&seg);
                    assert_eq!(setup.state(&seg), direct, "ray {ray:?}");
                    if direct != 0 {
                        n += 1;
                        // Two levels down, through every crossed child.
                        for c in 0..8u8 {
                            if direct & (1 << c) != 0 {
                                let cs = setup.child_seg_clip(&seg, c);
                                let st = setup.state_direct(&cs);
                                assert_eq!(setup.state(&cs), st, "child {c} of {ray:?}");
                                assert_ne!(st, 0, "a crossed child has crossed children");
                                for g in 0..8u8 {
                                    if st & (1 << g) != 0 {
                                        let gs = setup.child_seg_clip(&cs, g);
                                        assert_eq!(
                                            setup.state(&gs),
                                            setup.state_direct(&gs),
                                            "grandchild {c}/{g} of {ray:?}"
                                        );
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(n > 10000, "only {n} rays met the cube");
    }

    /// `Hit::t` follows the fixed-point line the traversal is exact for,
    /// not the float origin and direction it was rounded from: on a ray
    /// whose `y` barely changes, half a tick of rounding moves the `y` slab's
    /// entry by 0.03 units along the ray (a case the property tests found).
    #[cfg(feature = "reference")]
    #[test]
    fn entry_t_follows_the_fixed_point_line() {
        use octree_core::Form;
        let cell = CellBox::from_cell([9306, 7679, 4850], 14).unwrap();
        let tree = crate::testing::tree_from_leaves(14, Form::Shell, &[(cell, NodeKind::BoundaryVoxel)]);
        let ray = IndexRay::from_float(
            [9306.875, 7682.811086657149, 7486.799551969949],
            [0.0, -11.98510436288052, -11240.430215792068],
        )
        .unwrap();
        let want = crate::reference::trace(&tree, &ray).expect("the reference hits the voxel");
        let got = trace(&tree, &ray, &mut Stats::default()).expect("the traversal hits the voxel");
        assert_eq!(got.cell, want.cell);
        assert!(
            crate::testing::t_close(&ray, got.t, want.t),
            "t {} want {}",
            got.t,
            want.t
        );
    }
}
