//! Packets: up to eight rays of one set-up walked down the tree together.
//!
//! Each lane is the plain walk's ray: its points, state bytes and child
//! segments are computed exactly as [`super::trace`] computes them, so each
//! lane's hit, cell, `t` and node count are the single walk's. What the
//! lanes share is everything that is not per ray: the node loads, the child
//! loop, the leaf tests, the child-index arithmetic and the recursion.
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
//! The lanes' crossed non-empty children travel as one `u64`, lane `l` in
//! byte `l`: the lanes crossing child `c` are bit `c` of every byte,
//! gathered by one multiplication ([`lanes_of`]); a lane that hits is
//! cleared in every byte at once.
//!
//! Rays that the packet walk does not take (a start inside the cube, a set-up
//! other than the packet's, a root that is not a node) are traced alone with
//! [`super::trace`]: the same answer.
//!
//! # Measured
//! `octree-render`'s `examples/frame.rs` on the iso512 tree, 1600x1200, one
//! thread, best of 5, interleaved with the build before (2-core VM):
//! - full tracing pixel by pixel 0.565 s, in 4x2-pixel packets 0.529 s
//!   (-6 %); nodes per pixel unchanged (9.77), images byte-identical.
//!   Callgrind: 3,163 -> 3,030 instructions per pixel for the whole frame
//!   (the effective-ray count included, the tree's loading subtracted).
//!   What is left is each lane's own arithmetic: its state byte
//!   (`Setup::state_fast`, ~92 instructions, about 10 per ray) and child
//!   segment. The lanes' fixed-point lines do not meet in one eye, so a box
//!   crossed by the packet's corner rays is not proven crossed by the
//!   others; sharing a decision would need a bound on the lanes' spread
//!   around one lane's arithmetic (untried).
//! - the exact schedule with its resumed rays replaced by packets from the
//!   root (cones still culling): 0.411 s against 0.365 s resumed one by one,
//!   so the exact schedule keeps resuming.
//! - full tracing one ray at a time through the top grid (`grid.rs`): 0.47 s
//!   against 0.53 s in packets (callgrind 5,063 M against 5,654 M for the
//!   frame), so the renderer traces through the grid and no longer uses
//!   this walk; it stays for callers with coherent batches of rays.

use octree_core::{CellBox, Child, Node, NodeKind, Tree};

use super::seg::{Seg, child_seg};
use super::setup::{POPCOUNT, Setup};
use super::{BRANCH, LeafFilter, NO_CLIP, make_hit};
use crate::ray::IndexRay;
use crate::{Hit, Stats};

/// Rays in one packet.
pub const PACKET_LANES: usize = 8;

/// Bit 0 of every byte.
const LOW_BITS: u64 = 0x0101_0101_0101_0101;
/// Gathers bit `8l` into bit `56 + l` (no two partial products meet).
const GATHER: u64 = 0x0102_0408_1020_4080;

/// The lanes (a byte mask) whose byte in `live` has bit `c`.
#[inline(always)]
fn lanes_of(live: u64, c: u8) -> u8 {
    (((live >> c) & LOW_BITS).wrapping_mul(GATHER) >> 56) as u8
}

/// The OR of the bytes of `live`.
#[inline(always)]
fn union(live: u64) -> u8 {
    let x = live | live >> 32;
    let x = x | x >> 16;
    (x | x >> 8) as u8
}

/// Lane mask -> `0xff` in the bytes of those lanes.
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

const ZERO: Seg = Seg { a: [0; 2], b: [0; 2] };

/// What the lanes do at a leaf: take it ([`Plain`]) or ask their own
/// filters ([`Filters`]); a lane whose filter rejects the leaf goes on
/// behind it, as the filtered single walk does.
trait Lanes {
    /// Whether [`Lanes::accept`] is asked at all.
    const TESTS_LEAVES: bool;
    /// Whether ray `i` (its index in the call's `rays`) takes `leaf` (in
    /// `cell`) as its hit.
    fn accept(&mut self, i: usize, leaf: u32, kind: NodeKind, cell: CellBox) -> bool;
    /// The single walk for ray `i`, which the packet does not take.
    fn alone(&mut self, i: usize, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit>;
}

/// Every leaf met is the hit.
struct Plain;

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

/// One [`LeafFilter`] per ray.
struct Filters<'f, F>(&'f mut [F]);

impl<F: LeafFilter> Lanes for Filters<'_, F> {
    const TESTS_LEAVES: bool = true;
    #[inline(always)]
    fn accept(&mut self, i: usize, leaf: u32, kind: NodeKind, cell: CellBox) -> bool {
        self.0[i].accept(leaf, kind, cell)
    }
    fn alone(&mut self, i: usize, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
        super::trace_with(tree, ray, &mut self.0[i], stats)
    }
}

/// The packet's walk state: per lane its node count and, on a hit, the
/// leaf and the child taken at each depth.
struct Packet<'a> {
    nodes: &'a [Node],
    /// Index in the call's `rays` of lane 0.
    base: usize,
    setup: &'static Setup,
    visited: [u64; PACKET_LANES],
    kids: [[u8; BRANCH]; PACKET_LANES],
    len: [u8; PACKET_LANES],
    leaf: [u32; PACKET_LANES],
    kind: [NodeKind; PACKET_LANES],
}

/// First hits of `rays`, each equal to [`super::trace`]'s for that ray (hit,
/// cell, `t`), with each ray's counters added to `stats` as `trace` adds
/// them. Rays are taken eight at a time; those that share a set-up (main
/// axis and mirroring) and start outside the cube walk together.
///
/// # Panics
/// If `hits` or `stats` differ from `rays` in length.
pub fn trace_packet(tree: &Tree, rays: &[IndexRay], hits: &mut [Option<Hit>], stats: &mut [Stats]) {
    packets(tree, rays, &mut Plain, hits, stats);
}

/// As [`trace_packet`], each ray's hit being the first leaf its own filter
/// (`filters[i]` for `rays[i]`) accepts: [`super::trace_with`]'s hit.
///
/// # Panics
/// If `filters`, `hits` or `stats` differ from `rays` in length.
pub fn trace_packet_with<F: LeafFilter>(
    tree: &Tree,
    rays: &[IndexRay],
    filters: &mut [F],
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    assert_eq!(filters.len(), rays.len(), "one filter per ray");
    packets(tree, rays, &mut Filters(filters), hits, stats);
}

/// The rays in chunks of eight, with `lanes`' leaf rule (its hooks take the
/// ray's index in `rays`).
fn packets<L: Lanes>(tree: &Tree, rays: &[IndexRay], lanes: &mut L, hits: &mut [Option<Hit>], stats: &mut [Stats]) {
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
    for (c, ((rays, hits), stats)) in rays
        .chunks(PACKET_LANES)
        .zip(hits.chunks_mut(PACKET_LANES))
        .zip(stats.chunks_mut(PACKET_LANES))
        .enumerate()
    {
        chunk(tree, root, c * PACKET_LANES, rays, lanes, hits, stats);
    }
}

/// One chunk of at most eight rays (the call's rays from `base` on): packets
/// by set-up, the rest alone.
fn chunk<L: Lanes>(
    tree: &Tree,
    root: u32,
    base: usize,
    rays: &[IndexRay],
    lanes: &mut L,
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    let mut segs = [ZERO; PACKET_LANES];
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
        segs[l] = seg.seg;
        setups[l] = Some(setup);
    }
    let mut todo: u8 = setups
        .iter()
        .enumerate()
        .fold(0, |m, (l, s)| m | ((s.is_some() as u8) << l));
    let nodes = tree.nodes();
    let n = nodes[root as usize];
    while todo != 0 {
        let first = todo.trailing_zeros() as usize;
        let setup = setups[first].expect("a lane to do has a set-up");
        let mut p = Packet {
            nodes,
            base,
            setup,
            visited: [0; PACKET_LANES],
            kids: [[0; BRANCH]; PACKET_LANES],
            len: [0; PACKET_LANES],
            leaf: [0; PACKET_LANES],
            kind: [NodeKind::BoundaryVoxel; PACKET_LANES],
        };
        let mut group = 0u8;
        let mut live = 0u64;
        for l in first..rays.len() {
            if todo & (1 << l) != 0 && setups[l].is_some_and(|s| std::ptr::eq(s, setup)) {
                group |= 1 << l;
                // The root's state, then its visit (as `trace`: a ray that
                // crosses no child of the root visits nothing).
                let st = setup.state_fast(&segs[l]);
                if st != 0 {
                    p.visited[l] = 1;
                    live |= ((st & n.child_mask()) as u64) << (8 * l);
                }
            }
        }
        todo &= !group;
        let hit = if live != 0 {
            walk(&mut p, lanes, n, CellBox::ROOT, &segs, live, 0)
        } else {
            0
        };
        let mut m = group;
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            stats[l].nodes_visited += p.visited[l];
            if hit & (1 << l) != 0 {
                stats[l].leaves_tested += 1;
                let mut cell = CellBox::ROOT;
                for &c in &p.kids[l][..p.len[l] as usize] {
                    cell = cell.child(c);
                }
                hits[l] = Some(make_hit(&rays[l], p.leaf[l], p.kind[l], cell));
            }
        }
    }
}

/// Walk below `n` (at `depth`) for the lanes with a byte in `live` (each
/// lane's crossed non-empty children; the lanes' rays in `n`'s box in
/// `segs`). Returns the lanes that hit below `n`.
#[allow(clippy::too_many_arguments)] // Private; the arguments are one level's whole state.
fn walk<L: Lanes>(
    p: &mut Packet<'_>,
    lanes: &mut L,
    n: Node,
    cell: CellBox,
    segs: &[Seg; PACKET_LANES],
    mut live: u64,
    depth: usize,
) -> u8 {
    let mut hit = 0u8;
    let mut order = p.setup.to_local[union(live) as usize];
    while order != 0 {
        let h = order.trailing_zeros() as u8;
        order &= order - 1;
        let c = p.setup.child_of[h as usize];
        let crossing = lanes_of(live, c);
        if crossing == 0 {
            continue;
        }
        let bit = 1u8 << c;
        // The cell is carried only for filters (and the same for every lane).
        let cc = if L::TESTS_LEAVES { cell.child(c) } else { cell };
        let done = if n.leaf_mask() & bit != 0 {
            let mut taken = crossing;
            if let Child::Leaf { leaf, kind } = n.child(c) {
                if L::TESTS_LEAVES {
                    let mut m = crossing;
                    while m != 0 {
                        let l = m.trailing_zeros() as usize;
                        m &= m - 1;
                        if !lanes.accept(p.base + l, leaf, kind, cc) {
                            taken &= !(1 << l);
                        }
                    }
                }
                let mut m = taken;
                while m != 0 {
                    let l = m.trailing_zeros() as usize;
                    m &= m - 1;
                    p.leaf[l] = leaf;
                    p.kind[l] = kind;
                    p.kids[l][depth] = c;
                    p.len[l] = depth as u8 + 1;
                }
            }
            taken
        } else {
            let j = n.first_node() + POPCOUNT[(n.node_mask() & (bit - 1)) as usize] as u32;
            let nj = p.nodes[j as usize];
            let mask = nj.child_mask();
            let mut cs = [ZERO; PACKET_LANES];
            let mut below = 0u64;
            let mut m = crossing;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                m &= m - 1;
                let s = child_seg(&segs[l], h);
                p.visited[l] += 1;
                below |= ((p.setup.state_fast(&s) & mask) as u64) << (8 * l);
                cs[l] = s;
            }
            if below == 0 {
                continue;
            }
            let found = walk(p, lanes, nj, cc, &cs, below, depth + 1);
            let mut m = found;
            while m != 0 {
                let l = m.trailing_zeros() as usize;
                m &= m - 1;
                p.kids[l][depth] = c;
            }
            found
        };
        if done != 0 {
            hit |= done;
            live &= !SPREAD[done as usize];
            if live == 0 {
                break;
            }
        }
    }
    hit
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_of_gathers_one_bit_per_byte() {
        let live = 0x80_00_01_ff_00_03_00_05u64;
        assert_eq!(lanes_of(live, 0), 0b0011_0101);
        assert_eq!(lanes_of(live, 1), 0b0001_0100);
        assert_eq!(lanes_of(live, 7), 0b1001_0000);
        assert_eq!(union(live), 0xff);
        for m in 0..=255u8 {
            let spread = SPREAD[m as usize];
            assert_eq!(lanes_of(spread, 3), m);
        }
    }
}
