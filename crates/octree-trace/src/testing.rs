//! Test support shared by the traversal tests (feature `reference`): tree
//! and ray generators, the hard rays of `docs/HARD-CASES.md`, the 48 cube
//! symmetries, and one comparison helper against [`crate::reference`].
//!
//! Everything here is deterministic: randomness comes from [`SplitMix64`]
//! seeded by the caller, so a failing case is reproduced from its seed.
//!
//! Not here: assertions about any particular traversal (the tests in
//! `tests/` make those), or anything used by the traversals themselves.

use std::collections::VecDeque;
use std::fmt;

use crate::{Hit, IndexRay, ONE, ROOT_TICKS, Stats, other_axes, reference};
use octree_core::{CellBox, Form, Frame, MAX_DEPTH, Masks, NodeKind, ROOT_EDGE, Root, Tree, child_index};

/// The signature every traversal under test has (`integer::trace`,
/// `float::trace`).
pub type TraceFn = fn(&Tree, &IndexRay, &mut Stats) -> Option<Hit>;

/// Root edge in integer units, as `i64`.
const N: i64 = ROOT_EDGE as i64;

// ---------------------------------------------------------------------------
// Random numbers.

/// The splitmix64 generator (Steele, Lea & Flood 2014): tiny, fast, and good
/// enough for test inputs.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `lo..=hi`.
    ///
    /// # Panics
    /// If `lo > hi`.
    pub fn range(&mut self, lo: i64, hi: i64) -> i64 {
        assert!(lo <= hi, "empty range {lo}..={hi}");
        let span = (hi - lo) as u64 + 1;
        lo + (self.next_u64() % span) as i64
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// One element of a non-empty slice.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.range(0, items.len() as i64 - 1) as usize]
    }
}

// ---------------------------------------------------------------------------
// Trees.

/// One child slot of the nested tree that [`tree_from_leaves`] lays out.
enum Slot {
    Empty,
    Leaf(NodeKind),
    Node(Box<[Slot; 8]>),
}

impl Slot {
    fn empty_node() -> Slot {
        Slot::Node(Box::new(std::array::from_fn(|_| Slot::Empty)))
    }
}

/// A shell or volume tree holding exactly the given leaves (cells and kinds),
/// laid out breadth-first through `Tree::from_bfs`. No channels.
///
/// # Panics
/// If two leaves overlap, a leaf is deeper than `depth`, a kind is
/// `Intermediate`, or `Tree::from_bfs` rejects the result (for example a node
/// whose eight children are all full leaves, or an interior leaf in a shell).
pub fn tree_from_leaves(depth: u8, form: Form, leaves: &[(CellBox, NodeKind)]) -> Tree {
    let mut root = Slot::Empty;
    for &(cell, kind) in leaves {
        assert!(kind.is_leaf(), "a leaf cannot be intermediate");
        assert!(
            cell.depth() <= depth,
            "leaf {cell:?} is deeper than the tree depth {depth}"
        );
        let mut slot = &mut root;
        for level in 0..cell.depth() {
            let shift = MAX_DEPTH - level - 1;
            let bits = cell.origin().map(|o| (o >> shift) & 1 == 1);
            if let Slot::Empty = slot {
                *slot = Slot::empty_node();
            }
            slot = match slot {
                Slot::Node(children) => &mut children[child_index(bits[0], bits[1], bits[2]) as usize],
                _ => panic!("leaf {cell:?} lies inside another leaf"),
            };
        }
        assert!(
            matches!(slot, Slot::Empty),
            "leaf {cell:?} overlaps another leaf or node"
        );
        *slot = Slot::Leaf(kind);
    }
    let (root_kind, masks) = match &root {
        Slot::Empty => (Root::Empty, Vec::new()),
        Slot::Leaf(kind) => (Root::Leaf(*kind), Vec::new()),
        Slot::Node(children) => {
            let mut masks = Vec::new();
            let mut queue: VecDeque<&[Slot; 8]> = VecDeque::from([&**children]);
            while let Some(children) = queue.pop_front() {
                let mut m = Masks::default();
                for (c, slot) in children.iter().enumerate() {
                    let bit = 1u8 << c;
                    match slot {
                        Slot::Empty => {}
                        Slot::Leaf(kind) => {
                            m.child |= bit;
                            m.leaf |= bit;
                            if kind.is_boundary() {
                                m.boundary |= bit;
                            }
                            if matches!(kind, NodeKind::InteriorTerm | NodeKind::BoundaryTerm) {
                                m.term |= bit;
                            }
                        }
                        Slot::Node(grand) => {
                            m.child |= bit;
                            queue.push_back(grand);
                        }
                    }
                }
                masks.push(m);
            }
            (Root::Node, masks)
        }
    };
    Tree::from_bfs(form, depth, Frame::UNIT, root_kind, &masks, Default::default())
        .unwrap_or_else(|e| panic!("tree_from_leaves: {e}"))
}

/// Every leaf of `tree` with its cell and kind, in leaf-index order.
pub fn leaves(tree: &Tree) -> Vec<(CellBox, NodeKind)> {
    let mut res = Vec::with_capacity(tree.n_leaves() as usize);
    tree.for_each_leaf(|cell, kind, _| res.push((cell, kind)));
    res
}

/// The depth-1 tree whose root has exactly the children in `mask` (bit `i`:
/// child `i`), each a boundary voxel. `mask == 0` gives the empty tree.
pub fn all_masks_depth1(mask: u8) -> Tree {
    let leaves: Vec<_> = (0..8u8)
        .filter(|c| mask & (1 << c) != 0)
        .map(|c| (CellBox::ROOT.child(c), NodeKind::BoundaryVoxel))
        .collect();
    tree_from_leaves(1, Form::Shell, &leaves)
}

/// Most intermediate nodes [`random_tree`] makes.
const MAX_RANDOM_NODES: usize = 1536;

/// A random tree of the given depth limit (0..=14), leaves at mixed depths
/// and of mixed kinds: boundary voxels at every depth, boundary terms on the
/// cube's faces and, for the volume form, interior voxels at the limit and
/// interior terms above it.
///
/// `density` (clamped to `[0, 1]`) is the probability that a child slot at
/// the depth limit holds a leaf. Shallow trees (depth <= 4) make most
/// occupied slots above the limit intermediate nodes. Deeper trees make
/// about 1.4 child nodes per node, put fewer leaves near the root (a slot
/// at depth `k` holds a leaf with probability `density * (0.15 + 0.85 *
/// (k / depth)^2)`, so that rays reach the deep levels), follow four random
/// "spine" points down to the limit so that the deepest level is always
/// present, and stop subdividing after 1536 nodes, so the O(leaves)
/// reference stays cheap.
///
/// Every node has at least one child and never eight full leaves, so
/// `Tree::from_bfs` accepts the result.
///
/// # Panics
/// If `depth > 14`.
pub fn random_tree(seed: u64, depth: u8, density: f64, form: Form) -> Tree {
    assert!(depth <= MAX_DEPTH, "depth {depth} exceeds {MAX_DEPTH}");
    let mut rng = SplitMix64::new(seed ^ 0x6F63_7472_6565);
    let density = density.clamp(0.0, 1.0);
    if depth == 0 {
        if !rng.chance(density) {
            return tree_from_leaves(0, form, &[]);
        }
        let kind = random_kind(&mut rng, CellBox::ROOT, true, form);
        return tree_from_leaves(0, form, &[(CellBox::ROOT, kind)]);
    }
    let p_node = if depth <= 4 { 0.7 * density } else { 1.4 / 8.0 };
    let spines: Vec<[u32; 3]> = (0..4).map(|_| [0; 3].map(|_| rng.range(0, N - 1) as u32)).collect();
    let mut builder = TreeGen {
        rng,
        depth,
        density,
        p_node,
        form,
        spines,
        n_nodes: 1,
        leaves: Vec::new(),
    };
    builder.node(CellBox::ROOT);
    tree_from_leaves(depth, form, &builder.leaves)
}

/// The state of one [`random_tree`] generation.
struct TreeGen {
    rng: SplitMix64,
    depth: u8,
    density: f64,
    p_node: f64,
    form: Form,
    spines: Vec<[u32; 3]>,
    n_nodes: usize,
    leaves: Vec<(CellBox, NodeKind)>,
}

#[derive(Clone, Copy, PartialEq)]
enum Choice {
    Empty,
    Node,
    Leaf(NodeKind),
}

impl TreeGen {
    /// The probability that a slot at `depth` that is not a node holds a leaf.
    fn leaf_chance(&self, depth: u8) -> f64 {
        if self.depth <= 4 {
            return self.density;
        }
        let k = depth as f64 / self.depth as f64;
        self.density * (0.15 + 0.85 * k * k)
    }

    /// Fill the intermediate node `cell` (depth < limit) with children.
    fn node(&mut self, cell: CellBox) {
        let child_depth = cell.depth() + 1;
        let at_limit = child_depth == self.depth;
        let mut choice = [Choice::Empty; 8];
        for (c, ch) in choice.iter_mut().enumerate() {
            let child = cell.child(c as u8);
            let on_spine = self.spines.iter().any(|&p| contains(child, p));
            let node = !at_limit && (on_spine || self.n_nodes < MAX_RANDOM_NODES && self.rng.chance(self.p_node));
            *ch = if node {
                Choice::Node
            } else if self.rng.chance(self.leaf_chance(child_depth)) {
                Choice::Leaf(random_kind(&mut self.rng, child, at_limit, self.form))
            } else {
                Choice::Empty
            };
            if *ch == Choice::Node {
                self.n_nodes += 1;
            }
        }
        if choice.iter().all(|&c| c == Choice::Empty) {
            let c = self.rng.range(0, 7) as usize;
            choice[c] = Choice::Leaf(random_kind(&mut self.rng, cell.child(c as u8), at_limit, self.form));
        }
        let full = |c: &Choice| matches!(c, Choice::Leaf(k) if *k != NodeKind::BoundaryVoxel);
        if choice.iter().all(full) {
            // Eight full children would be one term; break the pattern.
            choice[self.rng.range(0, 7) as usize] = Choice::Leaf(NodeKind::BoundaryVoxel);
        }
        for (c, ch) in choice.into_iter().enumerate() {
            let child = cell.child(c as u8);
            match ch {
                Choice::Empty => {}
                Choice::Leaf(kind) => self.leaves.push((child, kind)),
                Choice::Node => self.node(child),
            }
        }
    }
}

fn contains(cell: CellBox, p: [u32; 3]) -> bool {
    (0..3).all(|a| cell.origin()[a] <= p[a] && p[a] < cell.origin()[a] + cell.edge())
}

fn random_kind(rng: &mut SplitMix64, cell: CellBox, at_limit: bool, form: Form) -> NodeKind {
    let face = cell.touches_root_face();
    let r = rng.unit();
    match form {
        Form::Shell => {
            if face && r < 0.3 {
                NodeKind::BoundaryTerm
            } else {
                NodeKind::BoundaryVoxel
            }
        }
        Form::Volume => {
            if r < 0.5 {
                NodeKind::BoundaryVoxel
            } else if face && r < 0.7 {
                NodeKind::BoundaryTerm
            } else if at_limit {
                NodeKind::InteriorVoxel
            } else {
                NodeKind::InteriorTerm
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Rays.

fn units(x: i64) -> i64 {
    x * ONE
}

fn float_ray(origin: [f64; 3], dir: [f64; 3]) -> IndexRay {
    IndexRay::from_float(origin, dir).expect("test rays are finite and non-zero")
}

/// The line through `p` (ticks) with slopes `num[k] / den` per main-axis
/// tick on the two other axes, as exact plane points. `den` must divide
/// `num[k] * p[main]` and `num[k] * ROOT_TICKS` for the ray to pass through
/// `p` exactly (true for a power-of-two `den <= ONE` and `p` on whole units).
fn through(main: usize, p: [i64; 3], num: [i64; 2], den: i64, positive: bool, start: Option<i64>) -> IndexRay {
    let [u, v] = other_axes(main);
    let lower = [p[u] - num[0] * p[main] / den, p[v] - num[1] * p[main] / den];
    let upper = [
        lower[0] + num[0] * ROOT_TICKS / den,
        lower[1] + num[1] * ROOT_TICKS / den,
    ];
    IndexRay::from_planes(main, lower, upper, positive, start)
}

/// A point from a triple in main-axis order: `rot(main, [a, b, c])` puts
/// `a` on `main` and `b`, `c` on the other two axes in increasing order.
fn rot(main: usize, abc: [i64; 3]) -> [i64; 3] {
    let [u, v] = other_axes(main);
    let mut p = [0; 3];
    p[main] = abc[0];
    p[u] = abc[1];
    p[v] = abc[2];
    p
}

/// The hard rays of `docs/HARD-CASES.md` sections 2.1 to 2.5 for trees of
/// the given depth (voxel edge `v = 2^(14 - depth)` units; depth 0..=14):
///
/// - 2.1: axis-parallel rays on every axis and sign at `0, 1, v/2, v - 1,
///   v, v + 1, N/2 - 1, N/2, N - 1, N` and one tick off split planes; one
///   zero component on a split plane (`k v`) and at `k v - 1`; `-0.0`
///   directions next to their `+0.0` twins; near-parallel drift of one unit
///   and one tick over the cube;
/// - 2.2: the four cube diagonals and the edge lines in root mid-planes per
///   main axis and sign; shallow rays through lattice points of every depth
///   up to `depth`; 45-degree ties `|dx| = |dy|` and `|dx| = |dy| = |dz|`;
/// - 2.3: grazing rays in the planes `k v`, `k v - 1` and faces of the cube;
/// - 2.4: plane points far outside (`2^20`, `2^24`, `2^30` units: `misses`),
///   far-away origins with in-range plane points, fractional origins;
/// - 2.5: origins at cell centres of every depth, on voxel faces, edges and
///   corners and on the cube boundary; starts on split planes; rays missing
///   the cube by one unit or one tick and rays touching only a cube edge or
///   corner; tiny-magnitude directions.
///
/// Deterministic; a few thousand rays.
///
/// # Panics
/// If `depth > 14`.
pub fn hard_rays(depth: u8) -> Vec<IndexRay> {
    assert!(depth <= MAX_DEPTH, "depth {depth} exceeds {MAX_DEPTH}");
    let v = N >> depth;
    let r = ROOT_TICKS;
    let h = N / 2;
    let mut rays = Vec::new();
    let sorted = |mut xs: Vec<i64>| {
        xs.sort_unstable();
        xs.dedup();
        xs
    };

    // 2.1.1-2: axis-parallel rays, every main axis and sign.
    let s = sorted(vec![0, 1, v / 2, v - 1, v, v + 1, h - 1, h, N - 1, N]);
    for main in 0..3 {
        for positive in [true, false] {
            for &a in &s {
                for &b in &s {
                    let p = [units(a), units(b)];
                    rays.push(IndexRay::from_planes(main, p, p, positive, None));
                }
            }
            // One tick either side of a split plane and of the root mid-plane.
            let ticks = [units(v) - 1, units(v) + 1, units(h) - 1, units(h) + 1];
            for &a in &ticks {
                for &b in &ticks {
                    rays.push(IndexRay::from_planes(main, [a, b], [a, b], positive, None));
                }
            }
        }
    }

    // 2.1.3: one zero component on a split plane and one unit below it.
    let mut planes = Vec::new();
    for k in [1, 2, 3, (N / v) / 2, (N / v) - 1] {
        if k >= 1 && k * v <= N {
            planes.extend([k * v, k * v - 1]);
        }
    }
    let planes = sorted(planes);
    for main in 0..3 {
        for positive in [true, false] {
            for zero in 0..2 {
                for &c in &planes {
                    let mut lower = [units(N / 4) + 3, units(N / 4) + 3];
                    let mut upper = [units(3 * N / 4) - 7, units(N) - 1];
                    lower[zero] = units(c);
                    upper[zero] = units(c);
                    rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                    let (lo, up) = (lower[1 - zero], upper[1 - zero]);
                    lower[1 - zero] = up;
                    upper[1 - zero] = lo;
                    rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                }
            }
        }
    }

    // 2.1.4: -0.0 components next to +0.0.
    let vf = v as f64;
    let nf = N as f64;
    for main in 0..3 {
        for sign in [1.0, -1.0] {
            for (a, b) in [
                (0.5 * vf, 0.5 * vf),
                (vf, vf),
                (nf / 2.0, 0.0),
                (100.25, nf / 2.0 + 0.5),
            ] {
                let [u, w] = other_axes(main);
                let mut origin = [0.0; 3];
                origin[main] = if sign > 0.0 { -10.0 } else { nf + 10.0 };
                origin[u] = a;
                origin[w] = b;
                for zeros in [[0.0, 0.0], [-0.0, -0.0], [-0.0, 0.0]] {
                    let mut dir = [0.0; 3];
                    dir[main] = sign;
                    dir[u] = zeros[0];
                    dir[w] = zeros[1];
                    rays.push(float_ray(origin, dir));
                }
            }
        }
    }

    // 2.1.5: near-parallel, one unit and one tick of drift over the cube.
    for main in 0..3 {
        for positive in [true, false] {
            for y in [0, units(v) - 1, units(h) - ONE, units(N) - ONE] {
                for drift in [1, -1, ONE, -ONE] {
                    for z in [units(v) / 2 + 3, units(h)] {
                        rays.push(IndexRay::from_planes(main, [y, z], [y + drift, z], positive, None));
                        rays.push(IndexRay::from_planes(main, [z, y], [z, y + drift], positive, None));
                    }
                }
            }
        }
    }

    // 2.2.6-7: cube diagonals, edge lines in root mid-planes, face diagonals.
    for main in 0..3 {
        for positive in [true, false] {
            let lines: [([i64; 2], [i64; 2]); 10] = [
                ([0, 0], [r, r]),
                ([0, r], [r, 0]),
                ([r, 0], [0, r]),
                ([r, r], [0, 0]),
                ([0, r / 2], [r, r / 2]),
                ([r / 2, 0], [r / 2, r]),
                ([r, r / 2], [0, r / 2]),
                ([0, 0], [r, 0]),
                ([0, r], [r, r]),
                ([r / 2, r / 2], [r / 2, r / 2]),
            ];
            for (lower, upper) in lines {
                rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
            }
        }
    }
    for (o, d) in [
        ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]),
        ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
        ([nf / 2.0; 3], [-1.0, -1.0, -1.0]),
        ([nf / 2.0; 3], [1.0, -1.0, 1.0]),
        ([nf + 5.0, nf + 5.0, nf + 5.0], [-1.0, -1.0, -1.0]),
    ] {
        rays.push(float_ray(o, d));
    }

    // 2.2.8: shallow rays through lattice points of every depth up to `depth`.
    let slopes: [[i64; 2]; 6] = [[4, 2], [-3, 8], [8, -8], [0, 4], [16, 16], [-16, 8]];
    for d in 1..=depth {
        let e = N >> d;
        let cells = 1i64 << d;
        let odd_hi = if cells >= 2 { cells - 1 } else { 1 };
        let mid = (cells / 2) | 1;
        for abc in [[1, odd_hi, mid], [mid, 1, odd_hi]] {
            for main in 0..3 {
                let p = rot(main, abc.map(|k| units(k * e)));
                for (i, num) in slopes.iter().enumerate() {
                    rays.push(through(main, p, *num, 16, i % 2 == 0, None));
                }
                // From the lattice point itself, both ways.
                let pf = p.map(|c| c as f64 / ONE as f64);
                let mut dir = [0.31, -0.17, 0.23];
                dir[main] = 1.0;
                rays.push(float_ray(pf, dir));
                rays.push(float_ray(pf, dir.map(|c| -c)));
            }
        }
    }

    // 2.2.9: main-direction ties.
    let targets = [
        [nf / 2.0 + 0.5, nf / 3.0, nf / 4.0],
        [vf, vf, vf],
        [nf / 2.0, nf / 2.0, 3.0 * vf],
    ];
    let tie_dirs = [
        [1.0, 1.0, 0.25],
        [1.0, -1.0, 0.5],
        [-1.0, 1.0, -0.125],
        [-1.0, -1.0, 0.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
        [0.5, 1.0, -1.0],
        [1.0, 0.25, -1.0],
    ];
    for t in targets {
        for d in tie_dirs {
            let o = [0, 1, 2].map(|a| t[a] - d[a] * 20000.0);
            rays.push(float_ray(o, d));
            rays.push(float_ray(t, d));
        }
    }
    for positive in [true, false] {
        // |dy| = |dx| exactly on the planes of main x.
        rays.push(IndexRay::from_planes(
            0,
            [0, units(h) + 5],
            [r, units(h) - 9],
            positive,
            None,
        ));
        rays.push(IndexRay::from_planes(0, [r, units(v)], [0, units(v)], positive, None));
    }

    // 2.3.10: grazing rays in the planes k v, k v - 1 (one slot constant).
    let graze = sorted(vec![0, 1, v - 1, v, v + 1, h, N - v, N - 1, N]);
    for main in 0..3 {
        for positive in [true, false] {
            for slot in 0..2 {
                for &c in &graze {
                    for cc in [units(c), units(c) - 1] {
                        let mut lower = [units(N / 10), units(N / 10)];
                        let mut upper = [units(9 * N / 10) + 1, units(9 * N / 10) + 1];
                        lower[slot] = cc;
                        upper[slot] = cc;
                        rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                    }
                }
            }
        }
    }

    // 2.4.13: plane points far outside (the constructor sets `misses`), and
    // far-away origins whose plane points are in range.
    for far in [1i64 << 20, 1 << 24, 1 << 30] {
        for sign in [1, -1] {
            let f = units(sign * far);
            rays.push(IndexRay::from_planes(0, [f, 0], [f + 5, r], true, None));
            rays.push(IndexRay::from_planes(1, [0, f], [r, f], false, None));
            rays.push(IndexRay::from_planes(2, [f, f], [-f, -f], true, None));
        }
    }
    for (o, d) in [
        ([1e9, 5.5, 7.25], [-1.0, 1e-6, 0.0]),
        ([-1073741824.0, 100.0, 100.0], [1.0, 1e-4, 1e-5]),
        ([16777216.0, 16777216.0, 8000.5], [-1.0, -1.0, 0.0]),
        ([-1073741824.0, -1073741824.0, 100.0], [1.0, 1.0, 0.0]),
        ([5.0, -1e7, 5.0], [1e-3, 1.0, 1e-3]),
        ([1e12, 1e12, 1e12], [1.0, 1.0, 1.0]),
    ] {
        rays.push(float_ray(o, d));
    }
    // 2.4.15: fractional origins and directions.
    let mut rng = SplitMix64::new(0x2415 ^ depth as u64);
    for _ in 0..20 {
        let o = [0; 3].map(|_| rng.uniform(-0.2 * nf, 1.2 * nf));
        let t = [0; 3].map(|_| rng.uniform(0.0, nf));
        rays.push(float_ray(o, [0, 1, 2].map(|a| t[a] - o[a])));
    }

    // 2.5.16-17: origins at cell centres of every depth.
    let dirs = [
        [1.0, 0.3, -0.2],
        [-0.2, 1.0, 0.3],
        [0.3, -0.2, -1.0],
        [-1.0, -1.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    for d in 0..=depth {
        let e = (N >> d) as f64;
        let last = ((1i64 << d) - 1) as f64;
        for c in [[0.0, 0.0, 0.0], [last, 0.0, last], [(last / 2.0).floor(), last, 0.0]] {
            let o = c.map(|k| (k + 0.5) * e);
            for dir in dirs {
                rays.push(float_ray(o, dir));
            }
        }
    }
    // 2.5.18: origins on voxel faces, edges, corners and on the cube boundary.
    let on = [
        [vf, 0.5 * vf, 0.5 * vf],
        [vf, vf, 0.5 * vf],
        [vf, vf, vf],
        [nf / 2.0, nf / 2.0, nf / 2.0],
        [nf / 2.0, nf / 2.0 + 0.5 * vf, vf],
        [0.0, nf / 2.0 + 0.5, 100.5],
        [nf, 7.5, 9.5],
        [0.0, 0.0, 0.0],
        [nf, nf, nf],
        [nf, 0.0, nf / 2.0],
    ];
    let on_dirs = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1.0, 1.0, 1.0],
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, 1.0],
        [0.37, -0.61, 0.29],
        [-0.43, 0.21, -0.77],
    ];
    for o in on {
        for d in on_dirs {
            rays.push(float_ray(o, d));
        }
    }
    // Starts exactly on split planes, both ways.
    for main in 0..3 {
        for positive in [true, false] {
            for s in [0, units(v), units(h), r, units(N - v)] {
                let (lower, upper) = (
                    [units(N / 3) + 1, units(N / 5) + 7],
                    [units(N / 2) - 3, units(4 * N / 5)],
                );
                rays.push(IndexRay::from_planes(main, lower, upper, positive, Some(s)));
            }
        }
    }

    // 2.5.19: missing by one unit or one tick; touching only an edge or a corner.
    for main in 0..3 {
        for positive in [true, false] {
            for (a, b) in [
                (-ONE, units(h)),
                (-1, units(h)),
                (r, units(h)),
                (units(h), r + ONE),
                (-1, -1),
            ] {
                rays.push(IndexRay::from_planes(main, [a, b], [a, b], positive, None));
            }
            let touches: [([i64; 2], [i64; 2]); 6] = [
                ([0, r / 2], [-r, r / 2]),    // lower edge (main = 0, u = 0): inside
                ([2 * r, r / 2], [r, r / 2]), // upper edge (main = N, u = N): outside
                ([0, 0], [-r, -r]),           // lower corner: inside
                ([2 * r, 2 * r], [r, r]),     // upper corner: outside
                ([r, 0], [2 * r, -r]),        // (0, N, 0): outside
                ([-r, -r], [0, 0]),           // (N, 0, 0): outside
            ];
            for (lower, upper) in touches {
                rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
            }
        }
    }
    // Tiny-magnitude directions.
    for scale in [1e-6, 1e-20, 1e-35, 1e-300] {
        rays.push(float_ray([-3.0, 100.5, 7000.25], [scale, 0.3 * scale, -0.1 * scale]));
        rays.push(float_ray(
            [nf / 2.0 + 0.25, nf / 2.0 - 0.25, 3.5],
            [0.0, -scale, 0.5 * scale],
        ));
    }
    rays
}

/// A random ray for property tests, from a seed: a mix of exact plane rays
/// with arbitrary tick endpoints, plane rays snapped to the lattice of a
/// random depth (one tick off or on), float rays from inside and outside the
/// cube with some zero components, and float rays with small integer
/// directions through lattice points (ties of every kind).
pub fn random_ray(seed: u64, depth: u8) -> IndexRay {
    let mut rng = SplitMix64::new(seed ^ 0x7261_7973);
    let r = ROOT_TICKS;
    let nf = N as f64;
    let d = rng.range(0, depth.min(MAX_DEPTH) as i64) as u32;
    let step = r >> d;
    let positive = rng.chance(0.5);
    let main = rng.range(0, 2) as usize;
    match rng.range(0, 4) {
        0 => {
            let mut p = || rng.range(-r / 4, r + r / 4);
            let (lower, upper) = ([p(), p()], [p(), p()]);
            let start = if rng.chance(0.4) {
                None
            } else {
                Some(rng.range(-r / 8, r + r / 8))
            };
            IndexRay::from_planes(main, lower, upper, positive, start)
        }
        1 => {
            let cells = 1i64 << d;
            let mut p = || rng.range(-1, cells + 1) * step + rng.pick(&[-1, 0, 0, 0, 0, 1]);
            let (lower, upper) = ([p(), p()], [p(), p()]);
            let start = match rng.range(0, 2) {
                0 => None,
                1 => Some(rng.range(0, cells) * step),
                _ => Some(rng.range(0, r)),
            };
            IndexRay::from_planes(main, lower, upper, positive, start)
        }
        2 => {
            let inside = rng.chance(0.5);
            let o = [0; 3].map(|_| {
                if inside {
                    rng.uniform(0.0, nf)
                } else {
                    rng.uniform(-0.5 * nf, 1.5 * nf)
                }
            });
            let mut dir = [0; 3].map(|_| rng.uniform(-1.0, 1.0));
            if rng.chance(0.3) {
                dir[rng.range(0, 2) as usize] = 0.0;
            }
            if rng.chance(0.1) {
                dir[rng.range(0, 2) as usize] = 0.0;
            }
            if dir.iter().all(|&c| c == 0.0) {
                dir[main] = 1.0;
            }
            float_ray(o, dir)
        }
        _ => {
            let e = (N >> d) as f64;
            let cells = 1i64 << d;
            let p = [0; 3].map(|_| rng.range(0, cells) as f64 * e);
            let mut dir = [0; 3].map(|_| rng.range(-2, 2) as f64);
            if dir.iter().all(|&c| c == 0.0) {
                dir[main] = if positive { 1.0 } else { -1.0 };
            }
            let back = rng.pick(&[0.0, 0.0, 1.0, 0.5 * e, nf, 3.0 * nf]);
            let o = [0, 1, 2].map(|a| p[a] - dir[a] * back);
            float_ray(o, dir)
        }
    }
}

/// A random ray aimed at a random leaf of `tree` (uniform over leaves, so
/// mostly the deep ones), from a seed: at a corner, an edge, a face centre,
/// an interior point of the leaf or a point one tick outside it; half of
/// the time an exact plane ray with a slope in sixteenths through a lattice
/// target, otherwise a float ray from a random origin outside or inside the
/// cube (some axis-parallel, some nearly so). Falls back to [`random_ray`]
/// for a tree without leaves.
pub fn aimed_ray(seed: u64, tree: &Tree) -> IndexRay {
    let mut rng = SplitMix64::new(seed ^ 0x6169_6d65);
    let n_leaves = tree.n_leaves();
    if n_leaves == 0 {
        return random_ray(seed, tree.depth());
    }
    let want = rng.range(0, n_leaves as i64 - 1) as u32;
    let mut target_cell = CellBox::ROOT;
    tree.for_each_leaf(|cell, _, leaf| {
        if leaf == want {
            target_cell = cell;
        }
    });
    let lo = target_cell.origin().map(|o| units(o as i64));
    let e = units(target_cell.edge() as i64);
    // Offsets within the cell in eighths of its edge: 0 = corner plane, 4 = middle.
    let pick = |rng: &mut SplitMix64| rng.pick(&[0, 0, 4, 8, 8, 1, 7, 3]);
    let mut p = [0; 3].map(|_| 0i64);
    for (a, c) in p.iter_mut().enumerate() {
        *c = lo[a] + pick(&mut rng) * e / 8;
    }
    if rng.chance(0.2) {
        let a = rng.range(0, 2) as usize;
        p[a] += rng.pick(&[-1, 1]);
    }
    if rng.chance(0.5) {
        // Exact: the line through p with slopes in sixteenths, main axis random.
        let main = rng.range(0, 2) as usize;
        let mut num = [0i64; 2];
        for k in &mut num {
            *k = rng.range(-16, 16);
        }
        let positive = rng.chance(0.5);
        let start = match rng.range(0, 3) {
            0 => Some(p[main]),
            1 => Some(rng.range(0, ROOT_TICKS)),
            _ => None,
        };
        // `through` needs 16 | num * p[main]: round p[main] to 16 ticks.
        p[main] -= p[main].rem_euclid(16);
        return through(main, p, num, 16, positive, start);
    }
    let nf = N as f64;
    let target = p.map(|c| c as f64 / ONE as f64);
    let origin = if rng.chance(0.3) {
        [0; 3].map(|_| rng.uniform(0.0, nf))
    } else {
        [0; 3].map(|_| rng.uniform(-nf, 2.0 * nf))
    };
    let mut dir = [0, 1, 2].map(|a| target[a] - origin[a]);
    match rng.range(0, 9) {
        // An axis-parallel or face-parallel ray through the target.
        0 | 1 => dir[rng.range(0, 2) as usize] = 0.0,
        // Nearly parallel: a component scaled down by up to 10^-6.
        2 => dir[rng.range(0, 2) as usize] *= rng.pick(&[1e-3, 1e-4, 1e-6]),
        _ => {}
    }
    if dir.iter().all(|&c| c == 0.0) {
        dir[0] = 1.0;
    }
    let back = rng.uniform(0.0, 1.2);
    float_ray([0, 1, 2].map(|a| target[a] - dir[a] * back), dir)
}

/// A generic ray from a seed: origin outside the cube at distance about
/// 1.5 N from its centre, aimed at a uniformly random point of the cube.
/// Such rays meet cell edges and corners only by accident, so every sound
/// traversal, float ones included, should agree with the reference on
/// nearly all of them.
pub fn generic_ray(seed: u64) -> IndexRay {
    let mut rng = SplitMix64::new(seed ^ 0x6765_6e65);
    let nf = N as f64;
    let c = nf / 2.0;
    let (mut dir, mut len) = ([0.0; 3], 0.0);
    while !(0.01..=1.0).contains(&len) {
        dir = [0; 3].map(|_| rng.uniform(-1.0, 1.0));
        len = dir.iter().map(|x| x * x).sum::<f64>();
    }
    let len = len.sqrt();
    let o = dir.map(|x| c + 1.5 * nf * x / len);
    let t = [0; 3].map(|_| rng.uniform(0.0, nf));
    float_ray(o, [0, 1, 2].map(|a| t[a] - o[a]))
}

// ---------------------------------------------------------------------------
// Symmetries.

/// One of the 48 symmetries of the cube: an axis permutation followed by sign
/// flips, acting on the integer frame as `x'[i] = x[perm[i]]`, then
/// `x'[i] = N - x'[i]` for flipped axes.
///
/// Trees map exactly (cells go to cells). Rays map exactly too (plane points
/// and starts are integer ticks). The boundary rule does not: a flip maps
/// the half-open `[lo, hi)` to `(N - hi, N - lo]`. So a permutation (no
/// flips, see [`Symmetry::is_permutation`]) maps every first hit to the
/// first hit, while a symmetry with flips does so only for rays that avoid
/// ties on cell boundaries (faces they lie in, edges and corners they pass
/// through). The tests therefore compare flipped scenes on generic rays, and
/// keep only those whose reference hit is itself invariant; see
/// `tests/symmetry.rs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Symmetry {
    /// `perm[i]`: the old axis that becomes axis `i`.
    perm: [usize; 3],
    /// Bit `i` set: axis `i` (after permuting) is flipped.
    flips: u8,
}

/// The 48 cube symmetries, the identity first.
pub fn symmetries() -> [Symmetry; 48] {
    const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    std::array::from_fn(|i| Symmetry {
        perm: PERMS[i / 8],
        flips: (i % 8) as u8,
    })
}

impl Symmetry {
    /// `perm[i]`: the old axis that becomes axis `i`.
    pub fn perm(&self) -> [usize; 3] {
        self.perm
    }

    /// Bit `i`: axis `i` is flipped.
    pub fn flips(&self) -> u8 {
        self.flips
    }

    /// Whether this symmetry only permutes axes (it then preserves the
    /// boundary rule exactly).
    pub fn is_permutation(&self) -> bool {
        self.flips == 0
    }

    fn flipped(&self, axis: usize) -> bool {
        self.flips & (1 << axis) != 0
    }

    /// The image of a point (integer units).
    pub fn apply_point(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| {
            let x = p[self.perm[i]];
            if self.flipped(i) { N as f64 - x } else { x }
        })
    }

    /// The image of a cell.
    pub fn apply_cell(&self, cell: CellBox) -> CellBox {
        let e = cell.edge();
        let o = cell.origin();
        let origin = [0, 1, 2].map(|i| {
            let x = o[self.perm[i]];
            if self.flipped(i) { ROOT_EDGE - x - e } else { x }
        });
        CellBox::from_cell(origin.map(|x| x / e), cell.depth()).expect("a symmetry maps cells to cells")
    }

    /// The image of a tree: the same leaves (kinds kept) at the image cells.
    /// Leaf indices change; compare hits by cell and kind.
    pub fn apply_tree(&self, tree: &Tree) -> Tree {
        let leaves: Vec<_> = leaves(tree).into_iter().map(|(c, k)| (self.apply_cell(c), k)).collect();
        tree_from_leaves(tree.depth(), tree.form(), &leaves)
    }

    /// The image of a ray, exactly: plane points, start and direction of
    /// travel are mapped in ticks and the result made with
    /// `IndexRay::from_planes` (so its `origin`, `dir` and `t` scale are
    /// those of a plane ray, not the original's).
    pub fn apply_ray(&self, ray: &IndexRay) -> IndexRay {
        let r = ROOT_TICKS;
        let old_main = ray.main();
        let new_main = (0..3).find(|&i| self.perm[i] == old_main).expect("a permutation");
        let flip_main = self.flipped(new_main);
        let old_others = other_axes(old_main);
        let (lower, upper) = ray.planes();
        // The new lower plane is the old lower plane unless the main axis flips.
        let (at_new_lower, at_new_upper) = if flip_main { (upper, lower) } else { (lower, upper) };
        let map = |pts: [i64; 2]| {
            other_axes(new_main).map(|i| {
                let slot = old_others
                    .iter()
                    .position(|&a| a == self.perm[i])
                    .expect("another axis");
                if self.flipped(i) { r - pts[slot] } else { pts[slot] }
            })
        };
        let positive = ray.positive() != flip_main;
        let start = ray.start().map(|s| if flip_main { r - s } else { s });
        let mut res = IndexRay::from_planes(new_main, map(at_new_lower), map(at_new_upper), positive, start);
        res.misses |= ray.misses();
        res
    }

    /// The image of a hit's cell and kind (what a mapped hit must equal).
    pub fn apply_hit(&self, hit: &Hit) -> (CellBox, NodeKind) {
        (self.apply_cell(hit.cell), hit.kind)
    }
}

impl fmt::Display for Symmetry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = ["x", "y", "z"];
        let parts: Vec<String> = (0..3)
            .map(|i| format!("{}{}", if self.flipped(i) { "-" } else { "" }, name[self.perm[i]]))
            .collect();
        write!(f, "({})", parts.join(", "))
    }
}

// ---------------------------------------------------------------------------
// Comparison.

/// What differs between a traversal's answer and the reference's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MismatchKind {
    /// A different leaf (or a hit where the other misses).
    Leaf,
    /// The same leaf, but `t` differs by more than the tolerance.
    Distance,
}

/// A traversal's answer that differs from the expected one, with everything
/// needed to reproduce it; `Display` gives a readable report and a
/// `from_planes` call that rebuilds the ray's geometry.
#[derive(Clone, Copy, Debug)]
pub struct Mismatch {
    /// What differs.
    pub kind: MismatchKind,
    /// The ray.
    pub ray: IndexRay,
    /// The expected (reference) answer.
    pub expected: Option<Hit>,
    /// The traversal's answer.
    pub got: Option<Hit>,
}

/// `t` tolerance: relative, and absolute in integer units along the ray.
const T_REL: f64 = 1e-6;
const T_ABS_UNITS: f64 = 1e-3;

/// Whether two hit parameters agree: within `1e-6` relative, or `1e-3`
/// integer units of distance along `ray`.
pub fn t_close(ray: &IndexRay, a: f64, b: f64) -> bool {
    if a == b {
        return true;
    }
    let diff = (a - b).abs();
    let speed = ray.dir().iter().map(|c| c * c).sum::<f64>().sqrt();
    diff <= T_REL * a.abs().max(b.abs()) || diff * speed <= T_ABS_UNITS
}

/// Compare a traversal's answer with the expected one: same leaf index,
/// kind and cell, `t` within [`t_close`].
///
/// # Errors
/// The [`Mismatch`] when they differ.
pub fn compare(ray: &IndexRay, expected: Option<Hit>, got: Option<Hit>) -> Result<(), Box<Mismatch>> {
    let kind = match (expected, got) {
        (None, None) => return Ok(()),
        (Some(e), Some(g)) if (e.leaf, e.kind, e.cell) == (g.leaf, g.kind, g.cell) => {
            if t_close(ray, e.t, g.t) {
                return Ok(());
            }
            MismatchKind::Distance
        }
        _ => MismatchKind::Leaf,
    };
    Err(Box::new(Mismatch {
        kind,
        ray: *ray,
        expected,
        got,
    }))
}

/// Trace `ray` with `trace` and compare with [`reference::trace`].
///
/// # Errors
/// The [`Mismatch`] when they differ.
pub fn check(trace: TraceFn, tree: &Tree, ray: &IndexRay) -> Result<(), Box<Mismatch>> {
    let got = trace(tree, ray, &mut Stats::default());
    compare(ray, reference::trace(tree, ray), got)
}

fn describe(hit: &Option<Hit>) -> String {
    match hit {
        None => "miss".into(),
        Some(h) => format!(
            "leaf {} {} depth {} cell {:?} (origin {:?}, edge {}) t = {}",
            h.leaf,
            h.kind.name(),
            h.cell.depth(),
            h.cell.cell(),
            h.cell.origin(),
            h.cell.edge(),
            h.t
        ),
    }
}

/// A ray in words: main axis, direction, plane points (ticks and units),
/// start, origin and direction, and the call that rebuilds its geometry.
pub fn describe_ray(ray: &IndexRay) -> String {
    let axis = ["x", "y", "z"];
    let (lower, upper) = ray.planes();
    let u = |p: [i64; 2]| [p[0] as f64 / ONE as f64, p[1] as f64 / ONE as f64];
    format!(
        "main {}{} octant {:03b} lower {:?} upper {:?} ticks (units {:?} -> {:?}), start {:?}, misses {}, \
         origin {:?} dir {:?}\n    rebuild: IndexRay::from_planes({}, {:?}, {:?}, {}, {:?}) (same points), \
         or IndexRay::from_float({:?}, {:?}) (the same ray if it was made so)",
        if ray.positive() { "+" } else { "-" },
        axis[ray.main()],
        ray.octant(),
        lower,
        upper,
        u(lower),
        u(upper),
        ray.start(),
        ray.misses(),
        ray.origin(),
        ray.dir(),
        ray.main(),
        lower,
        upper,
        ray.positive(),
        ray.start(),
        ray.origin(),
        ray.dir(),
    )
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.kind {
            MismatchKind::Leaf => "wrong leaf",
            MismatchKind::Distance => "wrong t",
        };
        write!(
            f,
            "{what}\n  ray: {}\n  expected: {}\n  got:      {}",
            describe_ray(&self.ray),
            describe(&self.expected),
            describe(&self.got)
        )
    }
}

/// How many first mismatches a [`Tally`] keeps for its report.
const KEEP: usize = 5;

/// Counts of rays and mismatches over one suite, with the first few
/// mismatches kept (each with a context line such as the tree) for the
/// report.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// The suite's name.
    pub name: String,
    /// Rays compared.
    pub rays: u64,
    /// Rays where the expected answer is a hit (counted by [`Tally::run`]).
    pub hits: u64,
    /// Rays with a different leaf.
    pub wrong_leaf: u64,
    /// Rays with the right leaf but a different `t`.
    pub wrong_t: u64,
    /// The traversal's counters, summed.
    pub stats: Stats,
    /// The first few mismatches, rendered.
    pub first: Vec<String>,
}

impl Tally {
    /// An empty tally.
    pub fn new(name: impl Into<String>) -> Tally {
        Tally {
            name: name.into(),
            ..Default::default()
        }
    }

    /// Trace `ray` in `tree` with `trace`, compare with `expected` (usually
    /// `reference::trace(tree, ray)`) and count; `context` names the case in
    /// the report (called only on a mismatch that is kept).
    pub fn run(
        &mut self,
        trace: TraceFn,
        tree: &Tree,
        ray: &IndexRay,
        expected: Option<Hit>,
        context: impl FnOnce() -> String,
    ) {
        let got = trace(tree, ray, &mut self.stats);
        if expected.is_some() {
            self.hits += 1;
        }
        self.record(compare(ray, expected, got), context);
    }

    /// Count one comparison.
    pub fn record(&mut self, res: Result<(), Box<Mismatch>>, context: impl FnOnce() -> String) {
        self.rays += 1;
        let err = match res {
            Ok(()) => return,
            Err(e) => e,
        };
        match err.kind {
            MismatchKind::Leaf => self.wrong_leaf += 1,
            MismatchKind::Distance => self.wrong_t += 1,
        }
        if self.first.len() < KEEP {
            self.first.push(format!("{}\n  case: {}", err, context()));
        }
    }

    /// Add another tally's counts (the kept mismatches fill up to the limit).
    pub fn merge(&mut self, other: Tally) {
        self.rays += other.rays;
        self.hits += other.hits;
        self.wrong_leaf += other.wrong_leaf;
        self.wrong_t += other.wrong_t;
        self.stats.nodes_visited += other.stats.nodes_visited;
        self.stats.leaves_tested += other.stats.leaves_tested;
        for m in other.first {
            if self.first.len() < KEEP {
                self.first.push(m);
            }
        }
    }

    /// Mismatches of either kind.
    pub fn mismatches(&self) -> u64 {
        self.wrong_leaf + self.wrong_t
    }

    /// One line: rays, mismatches by kind, agreement, and nodes per ray when
    /// the traversal's counters were collected.
    pub fn summary(&self) -> String {
        let agree = if self.rays == 0 {
            0.0
        } else {
            100.0 * (self.rays - self.mismatches()) as f64 / self.rays as f64
        };
        let mut s = format!(
            "{}: {} rays, {} mismatches ({} wrong leaf, {} wrong t), {:.3}% agree",
            self.name,
            self.rays,
            self.mismatches(),
            self.wrong_leaf,
            self.wrong_t,
            agree,
        );
        if self.stats.nodes_visited > 0 {
            s.push_str(&format!(
                ", {:.2} nodes/ray",
                self.stats.nodes_visited as f64 / self.rays as f64
            ));
        }
        s
    }

    /// The summary followed by the kept mismatches.
    pub fn report(&self) -> String {
        let mut s = self.summary();
        for (i, m) in self.first.iter().enumerate() {
            s.push_str(&format!("\n#{} {m}", i + 1));
        }
        s
    }

    /// # Panics
    /// If no ray was compared or any mismatched; the message is
    /// [`Tally::report`].
    pub fn assert_clean(&self) {
        assert!(self.rays > 0, "{}: no rays were compared", self.name);
        assert!(self.mismatches() == 0, "{}", self.report());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_trees_are_valid_and_mixed() {
        for depth in 0..=14u8 {
            for seed in 0..6 {
                for form in [Form::Shell, Form::Volume] {
                    let density = [0.05, 0.3, 0.9][seed as usize % 3];
                    let tree = random_tree(seed, depth, density, form);
                    assert_eq!(tree.depth(), depth);
                    assert!(tree.n_leaves() > 0 || depth == 0);
                    if depth >= 5 {
                        let ls = leaves(&tree);
                        let max = ls.iter().map(|(c, _)| c.depth()).max().unwrap();
                        let min = ls.iter().map(|(c, _)| c.depth()).min().unwrap();
                        assert_eq!(max, depth, "the spine reaches the depth limit");
                        if density > 0.1 {
                            assert!(min < depth, "mixed depths");
                        }
                        assert!(
                            tree.nodes().len() <= MAX_RANDOM_NODES + 4 * 14,
                            "spine nodes ignore the cap"
                        );
                    }
                }
            }
        }
        let counts = random_tree(3, 9, 0.5, Form::Volume).kind_counts();
        assert!(
            counts.boundary_voxel > 0 && counts.interior_term + counts.interior_voxel > 0,
            "{counts:?}"
        );
    }

    #[test]
    fn tree_from_leaves_round_trips() {
        let tree = random_tree(11, 6, 0.4, Form::Volume);
        let again = tree_from_leaves(6, Form::Volume, &leaves(&tree));
        assert_eq!(tree, again);
    }

    #[test]
    fn depth1_masks() {
        for mask in 0..=255u8 {
            let t = all_masks_depth1(mask);
            assert_eq!(t.n_leaves(), mask.count_ones());
            let mut got = 0u8;
            t.for_each_leaf(|c, _, _| got |= 1 << child_index_of(c));
            assert_eq!(got, mask);
        }
    }

    fn child_index_of(c: CellBox) -> u8 {
        let b = c.cell();
        child_index(b[0] == 1, b[1] == 1, b[2] == 1)
    }

    #[test]
    fn symmetries_are_distinct_and_map_cells_and_rays_consistently() {
        let all = symmetries();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a, b);
            }
        }
        assert!(all[0].is_permutation() && all[0].perm() == [0, 1, 2]);
        let cell = CellBox::from_cell([1, 2, 3], 3).unwrap();
        let mut rng = SplitMix64::new(5);
        for s in all {
            // A cell's centre maps to the image cell's centre.
            let e = cell.edge() as f64;
            let centre = cell.origin().map(|o| o as f64 + e / 2.0);
            let img = s.apply_cell(cell);
            let want = img.origin().map(|o| o as f64 + e / 2.0);
            assert_eq!(s.apply_point(centre), want, "{s}");
            // A ray's points map to the image ray's points.
            for _ in 0..50 {
                let ray = random_ray(rng.next_u64(), 5);
                let img = s.apply_ray(&ray);
                assert_eq!(img.misses(), ray.misses());
                let (lower, upper) = ray.planes();
                let m = rng.range(0, ROOT_TICKS);
                let point = |main: usize, lower: [i64; 2], upper: [i64; 2], m: i64| {
                    let mut p = [0.0; 3];
                    p[main] = m as f64;
                    for (k, a) in other_axes(main).into_iter().enumerate() {
                        p[a] = lower[k] as f64 + (upper[k] - lower[k]) as f64 * m as f64 / ROOT_TICKS as f64;
                    }
                    p.map(|c| c / ONE as f64)
                };
                let p = point(ray.main(), lower, upper, m);
                let q = s.apply_point(p);
                let (il, iu) = img.planes();
                let mi = (q[img.main()] * ONE as f64).round() as i64;
                let q2 = point(img.main(), il, iu, mi);
                for a in 0..3 {
                    assert!((q[a] - q2[a]).abs() < 1e-6, "{s}: {q:?} vs {q2:?}");
                }
            }
        }
    }

    #[test]
    fn hard_rays_cover_the_list() {
        for depth in [0, 1, 3, 9, 14] {
            let rays = hard_rays(depth);
            assert!(rays.len() > 500, "{}", rays.len());
            assert!(rays.iter().any(|r| r.misses()));
            assert!(rays.iter().any(|r| r.start().is_none()));
            assert!(rays.iter().any(|r| r.start().is_some()));
        }
    }

    #[test]
    fn check_reports_readably() {
        let tree = all_masks_depth1(0b1000_0001);
        let ray = IndexRay::from_planes(0, [0, 0], [ROOT_TICKS, ROOT_TICKS], true, None);
        let never: TraceFn = |_, _, _| None;
        let err = check(never, &tree, &ray).unwrap_err();
        assert_eq!(err.kind, MismatchKind::Leaf);
        let text = err.to_string();
        assert!(
            text.contains("expected: leaf 0 boundary-voxel depth 1 cell [0, 0, 0]"),
            "{text}"
        );
        assert!(text.contains("got:      miss"), "{text}");
        assert!(
            text.contains("IndexRay::from_planes(0, [0, 0], [268435456, 268435456], true, None)"),
            "{text}"
        );
        assert!(check(|t, r, _| reference::trace(t, r), &tree, &ray).is_ok());
    }
}
