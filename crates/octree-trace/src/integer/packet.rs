//! The packet kernel: up to [`PACKET_LANES`] rays of one set-up (the path's
//! [`crate::Simd::lanes`]) walked down the tree together, each lane's integer
//! arithmetic done side by side in SIMD registers (`simd.rs` holds the AVX2 and AVX-512 forms of [`Wide`]; the
//! portable form here is the same arithmetic one lane after another).
//!
//! Each lane is the plain walk's ray: its points, state bytes and child
//! segments are the values [`super::trace`] computes, so each lane's hit,
//! cell, `t` and node count are the single walk's. What the lanes share is
//! everything that is not per ray: the node loads, the child loop, the leaf
//! tests, the child-index arithmetic and the stack.
//!
//! # Order
//! In the local frame of a set-up every ray travels towards `+` on every
//! axis, so along it a child's local halves `(hu, hv, hw)` never decrease:
//! the children one ray crosses, in its order, have increasing
//! `hu + 2 hv + 4 hw`. Visiting the union of the lanes' crossed children in
//! ascending local halves therefore visits each lane's own children in that
//! lane's order (on a chain any two orders that respect the componentwise
//! one agree), and a lane that has hit takes no part in later children.
//!
//! # Lanes
//! The lanes' crossed non-empty children travel as one `u128` (`Bytes`),
//! lane `l` in byte `l`: the lanes crossing child `c` are bit `c` of every
//! byte, gathered by a multiplication per eight lanes ([`lanes_of`]). A lane's vector entries
//! are computed for every child the packet visits, crossed by that lane or
//! not; only the lanes crossing it keep the result, and for those the values
//! lie within the bounds the single walk's arithmetic relies on (`state.rs`),
//! so each vector operation gives the scalar result exactly (the products
//! take 32-bit factors: `|E - UM| <= 7E < 2^31`, `0 <= dU <= 6E`). The other
//! lanes' entries are never read; their table indices are masked so that
//! every gather stays inside the padded tables.
//!
//! Rays that the kernel does not take (a start inside the cube, a set-up
//! other than the packet's, a root that is not a node) are traced alone,
//! each by its own query (`Lanes::alone`): the same answer.

use octree_core::{CellBox, Child, Node, NodeKind, Tree};

use super::setup::{POPCOUNT, RANK_MIN, Setup, TAB_LEN, TRI_MASK};

use super::entry::entry_t_lanes;
use super::{BRANCH, E, NO_CLIP};
use crate::ray::IndexRay;
use crate::{Hit, Stats};

/// The most rays one packet takes: 16 on the AVX-512 path, 8 on the others
/// ([`crate::Simd::lanes`]).
pub const PACKET_LANES: usize = 16;

/// A set of lanes, bit `l` for lane `l`.
pub(super) type Mask = u16;
/// One byte per lane, lane `l` in byte `l`.
pub(super) type Bytes = u128;

/// Bit 0 of every byte.
const LOW_BITS: u64 = 0x0101_0101_0101_0101;
/// Bit 0 of every byte of a [`Bytes`].
const LOW_BITS_WIDE: Bytes = (LOW_BITS as Bytes) << 64 | LOW_BITS as Bytes;
/// Gathers bit `8l` into bit `56 + l` (no two partial products meet).
const GATHER: u64 = 0x0102_0408_1020_4080;

/// The lanes (among the first `lanes`) whose byte in `live` has bit `c`.
#[inline(always)]
fn lanes_of(live: Bytes, c: u8, lanes: usize) -> Mask {
    let x = (live >> c) & LOW_BITS_WIDE;
    let lo = ((x as u64).wrapping_mul(GATHER) >> 56) as Mask;
    if lanes <= 8 {
        return lo;
    }
    lo | ((((x >> 64) as u64).wrapping_mul(GATHER) >> 56) as Mask) << 8
}

/// The OR of the bytes of `live`.
#[inline(always)]
fn union(live: Bytes) -> u8 {
    let x = live as u64 | (live >> 64) as u64;
    let x = x | x >> 32;
    let x = x | x >> 16;
    (x | x >> 8) as u8
}

/// Lane mask -> `0xff` in the bytes of those lanes.
#[inline(always)]
fn spread(m: Mask) -> Bytes {
    SPREAD[(m & 0xff) as usize] as Bytes | (SPREAD[(m >> 8) as usize] as Bytes) << 64
}

/// `x` in every byte.
#[inline(always)]
fn every_byte(x: u8) -> Bytes {
    LOW_BITS_WIDE * x as Bytes
}

/// Eight-lane mask -> `0xff` in the bytes of those lanes.
static SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut m = 0;
    while m < 256 {
        let mut l = 0;
        while l < 8 {
            if m & (1 << l) != 0 {
                t[m] |= 0xff << (8 * l);
            }
            l += 1;
        }
        m += 1;
    }
    t
};

/// [`Wide::LANES`] lanes of `i64` (8 or 16) and the operations the kernel needs. Additions,
/// subtractions and shifts wrap (only lanes whose values are in bounds are
/// read); each backend gives the same value in every lane for the same
/// inputs wherever the kernel reads it.
pub(super) trait Wide: Copy {
    /// Lanes: 8 or 16.
    const LANES: usize;
    /// `x` in every lane.
    fn splat(x: i64) -> Self;
    /// The lanes from an array, lane `l` from `x[l]` (the first `LANES`).
    fn from_lanes(x: &[i64; PACKET_LANES]) -> Self;
    /// The lanes as an array (the first `LANES`; the others 0).
    fn lanes(self) -> [i64; PACKET_LANES];
    /// `self + o`.
    fn add(self, o: Self) -> Self;
    /// `self - o`.
    fn sub(self, o: Self) -> Self;
    /// `self << 1`.
    fn shl1(self) -> Self;
    /// `self << 28`.
    fn shl28(self) -> Self;
    /// `floor(self / 2^28)`, exact for `|self| < 2^40`.
    fn sra28(self) -> Self;
    /// The product of the lanes' low 32 bits, as signed 32-bit integers.
    fn mul32(self, o: Self) -> Self;
    /// Bitwise and.
    fn and(self, o: Self) -> Self;
    /// Bitwise or.
    fn or(self, o: Self) -> Self;
    /// `-1` in the lanes below zero, else `0`.
    fn neg_fill(self) -> Self;
    /// `-1` in the lanes equal to zero, else `0`.
    fn zero_fill(self) -> Self;
    /// `table[self & TRI_MASK]` in every lane.
    fn gather(self, table: &[u8; TAB_LEN]) -> Self;
    /// The candidate children of the `uw` and `vw` projections (in the low
    /// byte) from the doubled points `(x0, xm, x1)` of each: `tab_u` and
    /// `tab_v` at their [`tri`] indices, as `Setup::state_fast` looks them up.
    #[inline(always)]
    fn candidates(setup: &Setup, u: [Self; 3], v: [Self; 3]) -> Self {
        tri(u[0], u[1], u[2])
            .gather(&setup.tab_u)
            .and(tri(v[0], v[1], v[2]).gather(&setup.tab_v))
    }
    /// Lane `l`'s low byte in byte `l`.
    fn low_bytes(self) -> Bytes;
    /// `self + 1` in the lanes of `lanes`, unchanged in the others.
    fn count(self, lanes: Mask) -> Self;
    /// A hint that `nodes[k..k + 8]` (the records of a node's children) will
    /// be read soon; nothing where the backend has no prefetch.
    #[inline(always)]
    fn prefetch(_nodes: &[Node], _k: usize) {}
}

/// The portable [`Wide`]: one lane after another, no special instructions.
/// The kernel's logic on every CPU, and what tests compare the SIMD forms
/// against.
#[derive(Clone, Copy)]
pub(super) struct Portable([i64; 8]);

impl Portable {
    #[inline(always)]
    fn map(self, f: impl Fn(i64) -> i64) -> Self {
        Portable(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(i64, i64) -> i64) -> Self {
        let mut r = self.0;
        for (x, y) in r.iter_mut().zip(o.0) {
            *x = f(*x, y);
        }
        Portable(r)
    }
}

impl Wide for Portable {
    const LANES: usize = 8;
    #[inline(always)]
    fn splat(x: i64) -> Self {
        Portable([x; 8])
    }
    #[inline(always)]
    fn from_lanes(x: &[i64; PACKET_LANES]) -> Self {
        Portable(std::array::from_fn(|l| x[l]))
    }
    #[inline(always)]
    fn lanes(self) -> [i64; PACKET_LANES] {
        std::array::from_fn(|l| if l < 8 { self.0[l] } else { 0 })
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, i64::wrapping_add)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, i64::wrapping_sub)
    }
    #[inline(always)]
    fn shl1(self) -> Self {
        self.map(|x| x.wrapping_shl(1))
    }
    #[inline(always)]
    fn shl28(self) -> Self {
        self.map(|x| x.wrapping_shl(28))
    }
    #[inline(always)]
    fn sra28(self) -> Self {
        self.map(|x| x >> 28)
    }
    #[inline(always)]
    fn mul32(self, o: Self) -> Self {
        self.zip(o, |x, y| (x as i32 as i64) * (y as i32 as i64))
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        self.zip(o, |x, y| x & y)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self.zip(o, |x, y| x | y)
    }
    #[inline(always)]
    fn neg_fill(self) -> Self {
        self.map(|x| x >> 63)
    }
    #[inline(always)]
    fn zero_fill(self) -> Self {
        self.map(|x| -((x == 0) as i64))
    }
    #[inline(always)]
    fn gather(self, table: &[u8; TAB_LEN]) -> Self {
        self.map(|x| table[(x & TRI_MASK) as usize] as i64)
    }
    #[inline(always)]
    fn low_bytes(self) -> Bytes {
        self.0
            .iter()
            .enumerate()
            .fold(0, |m, (l, &x)| m | ((x as u8 as Bytes) << (8 * l)))
    }
    #[inline(always)]
    fn count(self, lanes: Mask) -> Self {
        let mut r = self.0;
        for (l, x) in r.iter_mut().enumerate() {
            *x += ((lanes >> l) & 1) as i64;
        }
        Portable(r)
    }
}

/// The lanes' rays in one box: [`super::seg::Seg`] lane by lane.
#[derive(Clone, Copy)]
struct Segs<V> {
    au: V,
    av: V,
    bu: V,
    bv: V,
}

/// `setup::rank` in every lane. (Functions, not closures, here and below:
/// a closure is not always inlined, and a call out of a backend's entry
/// loses its instructions.)
#[inline(always)]
pub(super) fn rank<V: Wide>(x: V) -> V {
    x.sra28().add(x.add(V::splat(E - 1)).sra28())
}

/// The [`super::setup::tri`] index of every lane's triple.
#[inline(always)]
fn tri<V: Wide>(x0: V, xm: V, x1: V) -> V {
    rank(x0)
        .mul32(V::splat(42))
        .add(rank(xm).mul32(V::splat(6)))
        .add(rank(x1))
        .add(V::splat(-49 * RANK_MIN))
}

/// Every lane's state byte in the box of `s` (in its low byte): exactly
/// `Setup::state_fast` for the lanes that cross the box.
#[inline(always)]
fn state<V: Wide>(setup: &Setup, s: &Segs<V>) -> V {
    let (u0, um, u1) = (s.au.shl1(), s.au.add(s.bu), s.bu.shl1());
    let (v0, vm, v1) = (s.av.shl1(), s.av.add(s.bv), s.bv.shl1());
    let cand = V::candidates(setup, [u0, um, u1], [v0, vm, v1]);
    let (du, dv) = (u1.sub(u0), v1.sub(v0));
    let e = V::splat(E);
    let k = e.sub(um).mul32(dv).sub(e.sub(vm).mul32(du));
    let (p, q) = (dv.shl28(), du.shl28());
    let k1 = k.sub(V::splat(setup.closed_ul));
    let k2 = k.add(V::splat(setup.closed_lr));
    let zero = V::splat(0);
    let pq = p.add(q);
    // The four quarters' conditions as `state_fast` forms them; quarter
    // `k`'s children where its condition holds.
    let uv = quarter(setup, k1.sub(p), zero.sub(q).sub(k2), 0)
        .or(quarter(setup, k1, zero.sub(pq).sub(k2), 1))
        .or(quarter(setup, k1.sub(pq), zero.sub(k2), 2))
        .or(quarter(setup, k1.sub(q), zero.sub(p).sub(k2), 3));
    // A constant coordinate's interval is the whole line: the candidates.
    cand.and(uv.or(du.zero_fill()).or(dv.zero_fill()))
}

/// The children of `uv` quarter `k` in the lanes where `x` and `y` are both
/// negative (`state_fast`'s sign test).
#[inline(always)]
fn quarter<V: Wide>(setup: &Setup, x: V, y: V, k: usize) -> V {
    x.and(y).neg_fill().and(V::splat(setup.uv_children[1 << k] as i64))
}

/// Every lane's ray in the child with local halves `h` (`seg::child_seg`).
#[inline(always)]
fn child<V: Wide>(s: &Segs<V>, h: u8) -> Segs<V> {
    let hu = V::splat((h & 1) as i64 * E);
    let hv = V::splat(((h >> 1) & 1) as i64 * E);
    let (mu, mv) = (s.au.add(s.bu), s.av.add(s.bv));
    if h & 4 != 0 {
        Segs {
            au: mu.sub(hu),
            av: mv.sub(hv),
            bu: s.bu.shl1().sub(hu),
            bv: s.bv.shl1().sub(hv),
        }
    } else {
        Segs {
            au: s.au.shl1().sub(hu),
            av: s.av.shl1().sub(hv),
            bu: mu.sub(hu),
            bv: mv.sub(hv),
        }
    }
}

/// What the lanes do at a leaf: take it ([`Plain`]) or ask their own
/// filters ([`Filters`]); a lane whose filter rejects the leaf goes on
/// behind it, as the filtered single walk does.
pub(super) trait Lanes {
    /// Whether [`Lanes::accept`] is asked at all.
    const TESTS_LEAVES: bool;
    /// Whether ray `i` (its index in the call's `rays`) takes `leaf` (in
    /// `cell`) as its hit.
    fn accept(&mut self, i: usize, leaf: u32, kind: NodeKind, cell: CellBox) -> bool;
    /// The lanes of `crossing` (lane `l` holds ray `base + l`) that take
    /// `leaf`; by default each lane's [`Lanes::accept`] in turn.
    #[inline(always)]
    fn accept_lanes(&mut self, base: usize, crossing: Mask, leaf: u32, kind: NodeKind, cell: CellBox) -> Mask {
        let mut taken = crossing;
        let mut m = crossing;
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            if !self.accept(base + l, leaf, kind, cell) {
                taken &= !(1 << l);
            }
        }
        taken
    }
    /// The single walk for ray `i`, which the packet does not take.
    fn alone(&mut self, i: usize, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit>;
}

/// Every leaf met is the hit.
pub(super) struct Plain;

impl Lanes for Plain {
    const TESTS_LEAVES: bool = false;
    #[inline(always)]
    fn accept(&mut self, _: usize, _: u32, _: NodeKind, _: CellBox) -> bool {
        true
    }
    fn alone(&mut self, _: usize, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
        super::trace(tree, ray, stats)
    }
}

/// One level of a packet's walk: the node (its index), the lanes' rays in
/// its box, the lanes' crossed non-empty children, and the children not yet
/// visited (in local-halves bits). The node's record itself travels in a
/// local while its level is the top one (copied through the stack it cost a
/// store-forwarding stall a step).
#[derive(Clone, Copy)]
struct Level<V> {
    segs: Segs<V>,
    live: Bytes,
    node: u32,
    order: u8,
    cell: CellBox,
}

/// The packet's results: per lane, on a hit, the leaf and the child taken at
/// each depth.
struct Out {
    kids: [[u8; BRANCH]; PACKET_LANES],
    len: [u8; PACKET_LANES],
    leaf: [u32; PACKET_LANES],
    kind: [NodeKind; PACKET_LANES],
}

/// The rays in chunks of `V::LANES` with `lanes`' leaf rule (its hooks take the
/// ray's index in `rays`), on the [`Wide`] form `V`. Inlined into each
/// backend's entry so that its vector operations compile with the
/// backend's instructions.
#[inline(always)]
pub(super) fn packets<V: Wide, L: Lanes>(
    tree: &Tree,
    rays: &[IndexRay],
    lanes: &mut L,
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    assert!(
        hits.len() == rays.len() && stats.len() == rays.len(),
        "one hit and one counter per ray"
    );
    let Child::Node(root) = tree.root_child() else {
        for (i, ((r, h), s)) in rays.iter().zip(hits.iter_mut()).zip(stats.iter_mut()).enumerate() {
            *h = lanes.alone(i, tree, r, s);
        }
        return;
    };
    let zero = Segs {
        au: V::splat(0),
        av: V::splat(0),
        bu: V::splat(0),
        bv: V::splat(0),
    };
    let mut stack = [Level {
        segs: zero,
        live: 0,
        node: root,
        order: 0,
        cell: CellBox::ROOT,
    }; BRANCH];
    for (c, ((rays, hits), stats)) in rays
        .chunks(V::LANES)
        .zip(hits.chunks_mut(V::LANES))
        .zip(stats.chunks_mut(V::LANES))
        .enumerate()
    {
        chunk::<V, L>(tree, root, c * V::LANES, rays, lanes, hits, stats, &mut stack);
    }
}

/// One chunk of at most `V::LANES` rays (the call's rays from `base` on): packets
/// by set-up, the rest alone.
#[allow(clippy::too_many_arguments)] // Private; the arguments are the chunk's whole state.
#[inline(always)]
fn chunk<V: Wide, L: Lanes>(
    tree: &Tree,
    root: u32,
    base: usize,
    rays: &[IndexRay],
    lanes: &mut L,
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
    stack: &mut [Level<V>; BRANCH],
) {
    let mut pts = [[0i64; PACKET_LANES]; 4];
    let mut setups: [Option<&'static Setup>; PACKET_LANES] = [None; PACKET_LANES];
    for (l, ray) in rays.iter().enumerate() {
        hits[l] = None;
        if ray.misses() {
            continue;
        }
        let setup = Setup::new(ray);
        let seg = setup.root_seg(ray);
        if seg.wo != NO_CLIP {
            hits[l] = lanes.alone(base + l, tree, ray, &mut stats[l]);
            continue;
        }
        pts[0][l] = seg.seg.a[0];
        pts[1][l] = seg.seg.a[1];
        pts[2][l] = seg.seg.b[0];
        pts[3][l] = seg.seg.b[1];
        setups[l] = Some(setup);
    }
    let mut todo: Mask = setups
        .iter()
        .enumerate()
        .fold(0, |m, (l, s)| m | ((s.is_some() as Mask) << l));
    while todo != 0 {
        let first = todo.trailing_zeros() as usize;
        let setup = setups[first].expect("a lane to do has a set-up");
        let mut group: Mask = 0;
        for (l, s) in setups.iter().enumerate().skip(first) {
            if todo & (1 << l) != 0 && s.is_some_and(|s| std::ptr::eq(s, setup)) {
                group |= 1 << l;
            }
        }
        todo &= !group;
        let mut out = Out {
            kids: [[0; BRANCH]; PACKET_LANES],
            len: [0; PACKET_LANES],
            leaf: [0; PACKET_LANES],
            kind: [NodeKind::BoundaryVoxel; PACKET_LANES],
        };
        let segs = Segs {
            au: V::from_lanes(&pts[0]),
            av: V::from_lanes(&pts[1]),
            bu: V::from_lanes(&pts[2]),
            bv: V::from_lanes(&pts[3]),
        };
        let (hit, visited) = walk::<V, L>(tree.nodes(), setup, base, lanes, root, segs, group, &mut out, stack);
        let visited = visited.lanes();
        let mut cells = [CellBox::ROOT; PACKET_LANES];
        let mut m = group;
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            stats[l].nodes_visited += visited[l] as u64;
            if hit & (1 << l) != 0 {
                stats[l].leaves_tested += 1;
                for &c in &out.kids[l][..out.len[l] as usize] {
                    cells[l] = cells[l].child(c);
                }
            }
        }
        // The hits' parameters, the packet's lanes side by side.
        let mut t = [0.0; PACKET_LANES];
        if V::LANES <= 8 {
            let (c8, t8) = (
                cells[..8].try_into().expect("8 lanes"),
                (&mut t[..8]).try_into().expect("8 lanes"),
            );
            entry_t_lanes::<8>(rays, c8, hit as u32, t8);
        } else {
            entry_t_lanes::<PACKET_LANES>(rays, &cells, hit as u32, &mut t);
        }
        let mut m = hit;
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            hits[l] = Some(Hit {
                leaf: out.leaf[l],
                kind: out.kind[l],
                cell: cells[l],
                t: t[l],
            });
        }
    }
}

/// The walk of the lanes `group` (rays `segs` in the root's frame) from the
/// root node `root`: depth-first, front to back, one explicit stack for the
/// packet. Returns the lanes that hit and every lane's node count.
#[allow(clippy::too_many_arguments)] // Private; the arguments are the packet's whole state.
#[inline(always)]
fn walk<V: Wide, L: Lanes>(
    nodes: &[Node],
    setup: &Setup,
    base: usize,
    lanes: &mut L,
    root: u32,
    segs: Segs<V>,
    group: Mask,
    out: &mut Out,
    stack: &mut [Level<V>; BRANCH],
) -> (Mask, V) {
    // The root's state, then its visit (as `trace`: a ray that crosses no
    // child of the root visits nothing).
    let mut n = nodes[root as usize];
    let st = state(setup, &segs).low_bytes() & spread(group);
    let crossing = lanes_of_any(st);
    let mut visited = V::splat(0).count(crossing);
    let live = st & every_byte(n.child_mask());
    stack[0] = Level {
        segs,
        live,
        node: root,
        order: setup.to_local[union(live) as usize],
        cell: CellBox::ROOT,
    };
    // The child taken at each depth of the current branch.
    let mut path = [0u8; BRANCH];
    let mut active = group;
    let mut hit: Mask = 0;
    let mut sp = 0usize;
    loop {
        let lv = &mut stack[sp];
        let live = lv.live & spread(active);
        if lv.order == 0 || live == 0 {
            if sp == 0 {
                break;
            }
            sp -= 1;
            n = nodes[stack[sp].node as usize];
            continue;
        }
        let h = lv.order.trailing_zeros() as u8;
        lv.order &= lv.order - 1;
        let c = setup.child_of[h as usize];
        let crossing = lanes_of(live, c, V::LANES);
        if crossing == 0 {
            continue;
        }
        let bit = 1u8 << c;
        if n.leaf_mask() & bit != 0 {
            if let Child::Leaf { leaf, kind } = n.child(c) {
                let taken = if L::TESTS_LEAVES {
                    lanes.accept_lanes(base, crossing, leaf, kind, lv.cell.child(c))
                } else {
                    crossing
                };
                path[sp] = c;
                let mut m = taken;
                while m != 0 {
                    let l = m.trailing_zeros() as usize;
                    m &= m - 1;
                    out.leaf[l] = leaf;
                    out.kind[l] = kind;
                    out.kids[l] = path;
                    out.len[l] = sp as u8 + 1;
                }
                hit |= taken;
                active &= !taken;
                if active == 0 {
                    break;
                }
            }
            continue;
        }
        let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
        let nj = nodes[j as usize];
        let cs = child(&lv.segs, h);
        visited = visited.count(crossing);
        let below = state(setup, &cs).low_bytes() & spread(crossing) & every_byte(nj.child_mask());
        if below == 0 {
            continue;
        }
        let cell = if L::TESTS_LEAVES { lv.cell.child(c) } else { lv.cell };
        path[sp] = c;
        sp += 1;
        stack[sp] = Level {
            segs: cs,
            live: below,
            node: j,
            order: setup.to_local[union(below) as usize],
            cell,
        };
        // The node's children are met next: their records, contiguous from
        // `first_node` (at most 96 bytes), start on their way now.
        if nj.node_mask() != 0 {
            V::prefetch(nodes, nj.first_node() as usize);
        }
        n = nj;
    }
    (hit, visited)
}

/// The lanes whose byte in `x` is not zero.
#[inline(always)]
fn lanes_of_any(x: Bytes) -> Mask {
    let mut m: Mask = 0;
    for l in 0..PACKET_LANES {
        m |= (((x >> (8 * l)) & 0xff != 0) as Mask) << l;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_of_gathers_one_bit_per_byte() {
        let live: Bytes = 0x80_00_01_ff_00_03_00_05 | 0x02_00_00_00_00_00_40_00 << 64;
        assert_eq!(lanes_of(live, 0, 8), 0b0011_0101);
        assert_eq!(lanes_of(live, 0, 16), 0b0011_0101);
        assert_eq!(lanes_of(live, 1, 8), 0b0001_0100);
        assert_eq!(lanes_of(live, 1, 16), 0b1000_0000_0001_0100);
        assert_eq!(lanes_of(live, 6, 16), 0b0000_0010_0001_0000);
        assert_eq!(lanes_of(live, 7, 16), 0b1001_0000);
        assert_eq!(union(live), 0xff);
        assert_eq!(union(live >> 64), 0x42);
        assert_eq!(lanes_of_any(live), 0b1000_0010_1011_0101);
        for m in (0..=Mask::MAX).step_by(7) {
            let s = spread(m);
            assert_eq!(lanes_of(s, 3, 16), m);
            assert_eq!(lanes_of(s, 3, 8), m & 0xff);
            assert_eq!(lanes_of_any(s), m);
        }
    }
}
