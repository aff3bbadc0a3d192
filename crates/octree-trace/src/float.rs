//! Float parametric traversal (Revelles, Ureña & Lastra 2000, "An efficient
//! parametric algorithm for octree traversal"), the classic baseline.
//!
//! The algorithm as published, in `f32`: mirror the ray so that every
//! direction component is non-negative (bit mask `a`), compute the slab
//! parameters `t0`, `t1` of the root, halve them into `tm` at every node,
//! pick the first child from the entry plane (`first_node`) and step through
//! the children with the exit-plane automaton (`new_node`). A zero direction
//! component is handled as the paper prescribes for rays parallel to a plane:
//! the slab parameters become `±inf` by IEEE division and the middle
//! parameter is `+inf` when the origin lies below the middle plane, `-inf`
//! otherwise. Nodes whose exit parameter is behind the ray's start are
//! skipped (the usual fix for origins inside the cube).
//!
//! What this deliberately is not: exact. It is the baseline the integer
//! traversal is measured against, failures included: `0 * inf = NaN` when
//! the origin lies on a slab plane of a parallel ray, `f32` rounding of
//! far-away origins and of `t`, strict comparisons that drop rays touching
//! a box, and tie choices that need not match the half-open boundary rule
//! (see `reference`). The one liberty taken: `-0.0` direction components
//! are read as `+0.0`, as `WorldRay` stores them, so that a negative zero
//! produced by a constructor does not flip a slab to `-inf`.
//!
//! No allocation: an explicit stack of at most `MAX_DEPTH` frames.

use crate::{Hit, IndexRay, Stats};
use octree_core::{CellBox, Child, MAX_DEPTH, ROOT_EDGE, Tree};

/// One intermediate node on the stack: its slab parameters (mirrored frame),
/// its node index and cell (original frame), and the next child to visit in
/// the mirrored numbering (8 = done).
#[derive(Clone, Copy, Debug)]
struct Frame {
    t0: [f32; 3],
    t1: [f32; 3],
    tm: [f32; 3],
    node: u32,
    cell: CellBox,
    next: u8,
}

const IDLE: Frame = Frame {
    t0: [0.0; 3],
    t1: [0.0; 3],
    tm: [0.0; 3],
    node: 0,
    cell: CellBox::ROOT,
    next: 8,
};

/// First occupied leaf along `ray` by the classic parametric algorithm.
///
/// Counts `stats.nodes_visited` (intermediate nodes whose children are
/// examined) and `stats.leaves_tested` (leaf and empty child slots reached
/// in front of the ray's start). `Hit::t` is the entry parameter, clamped to
/// the start (`0` for rays made by `IndexRay::from_float`).
///
/// O(nodes on the ray), no allocation.
pub fn trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    if ray.misses() {
        return None;
    }
    let root = tree.root_child();
    if root == Child::Empty {
        return None;
    }
    let n = ROOT_EDGE as f32;
    let mut o = ray.origin().map(|c| c as f32);
    // `+ 0.0` turns -0.0 into +0.0 (module docs).
    let mut d = ray.dir().map(|c| c as f32 + 0.0);
    let mut a = 0u8;
    for axis in 0..3 {
        if d[axis] < 0.0 {
            o[axis] = n - o[axis];
            d[axis] = -d[axis];
            a |= 4 >> axis;
        }
    }
    let t0 = [0, 1, 2].map(|i| (0.0 - o[i]) / d[i]);
    let t1 = [0, 1, 2].map(|i| (n - o[i]) / d[i]);
    // The ray's own start; for `from_float` rays this is t = 0 up to the
    // rounding of the start to a tick.
    let t_min = match ray.start() {
        Some(s) => (ray.t_at_main(s as f64) as f32).max(0.0),
        None => 0.0,
    };
    // A NaN parameter compares false: the ray is dropped, as in the classic code.
    let enters = max3(t0) < min3(t1);
    if !enters || behind(t1, t_min) {
        return None;
    }
    let hit = |cell: CellBox, t0: [f32; 3], leaf: u32, kind| Hit {
        leaf,
        kind,
        cell,
        t: max3(t0).max(t_min) as f64,
    };
    let root_node = match root {
        Child::Leaf { leaf, kind } => {
            stats.leaves_tested += 1;
            return Some(hit(CellBox::ROOT, t0, leaf, kind));
        }
        Child::Node(i) => i,
        Child::Empty => unreachable!("handled above"),
    };
    let mut stack = [IDLE; MAX_DEPTH as usize];
    let mut sp = 0;
    let push = |stack: &mut [Frame; MAX_DEPTH as usize], sp: &mut usize, t0, t1, node, cell: CellBox| {
        let tm = middle(t0, t1, o, d, a, cell);
        debug_assert!(*sp < stack.len(), "nodes are never deeper than MAX_DEPTH - 1");
        stack[*sp] = Frame {
            t0,
            t1,
            tm,
            node,
            cell,
            next: first_node(t0, tm),
        };
        *sp += 1;
    };
    stats.nodes_visited += 1;
    push(&mut stack, &mut sp, t0, t1, root_node, CellBox::ROOT);
    while sp > 0 {
        let top = &mut stack[sp - 1];
        if top.next >= 8 {
            sp -= 1;
            continue;
        }
        let c = top.next;
        let mut ct0 = [0.0f32; 3];
        let mut ct1 = [0.0f32; 3];
        let mut exits = [8u8; 3];
        for axis in 0..3 {
            let bit = 4 >> axis;
            if c & bit == 0 {
                (ct0[axis], ct1[axis]) = (top.t0[axis], top.tm[axis]);
                exits[axis] = c | bit;
            } else {
                (ct0[axis], ct1[axis]) = (top.tm[axis], top.t1[axis]);
            }
        }
        top.next = new_node(ct1, exits);
        if behind(ct1, t_min) {
            continue;
        }
        let real = c ^ a;
        let cell = top.cell.child(real);
        match tree.node(top.node).child(real) {
            Child::Empty => stats.leaves_tested += 1,
            Child::Leaf { leaf, kind } => {
                stats.leaves_tested += 1;
                return Some(hit(cell, ct0, leaf, kind));
            }
            Child::Node(j) => {
                stats.nodes_visited += 1;
                push(&mut stack, &mut sp, ct0, ct1, j, cell);
            }
        }
    }
    None
}

/// Whether a node whose exit parameters are `t1` lies behind the start.
#[inline]
fn behind(t1: [f32; 3], t_min: f32) -> bool {
    t1[0] < t_min || t1[1] < t_min || t1[2] < t_min
}

/// The middle parameters of a node: the mean of the slab parameters, or for
/// a zero direction component `+inf` when the (mirrored) origin lies below
/// the node's middle plane and `-inf` otherwise.
#[inline]
fn middle(t0: [f32; 3], t1: [f32; 3], o: [f32; 3], d: [f32; 3], a: u8, cell: CellBox) -> [f32; 3] {
    [0, 1, 2].map(|axis| {
        if d[axis] != 0.0 {
            return 0.5 * (t0[axis] + t1[axis]);
        }
        let mid = cell.origin()[axis] as f32 + 0.5 * cell.edge() as f32;
        let mid = if a & (4 >> axis) != 0 {
            ROOT_EDGE as f32 - mid
        } else {
            mid
        };
        if o[axis] < mid {
            f32::INFINITY
        } else {
            f32::NEG_INFINITY
        }
    })
}

/// The first child crossed, from the entry plane (the largest `t0`).
#[inline]
fn first_node(t0: [f32; 3], tm: [f32; 3]) -> u8 {
    let mut res = 0u8;
    if t0[0] > t0[1] {
        if t0[0] > t0[2] {
            // Entry plane YZ.
            if tm[1] < t0[0] {
                res |= 2;
            }
            if tm[2] < t0[0] {
                res |= 1;
            }
            return res;
        }
    } else if t0[1] > t0[2] {
        // Entry plane XZ.
        if tm[0] < t0[1] {
            res |= 4;
        }
        if tm[2] < t0[1] {
            res |= 1;
        }
        return res;
    }
    // Entry plane XY.
    if tm[0] < t0[2] {
        res |= 4;
    }
    if tm[1] < t0[2] {
        res |= 2;
    }
    res
}

/// The next child: through the exit plane with the smallest parameter.
/// `next[axis]` is the child beyond that plane, 8 when it is the parent's.
#[inline]
fn new_node(t1: [f32; 3], next: [u8; 3]) -> u8 {
    if t1[0] < t1[1] {
        if t1[0] < t1[2] {
            return next[0];
        }
    } else if t1[1] < t1[2] {
        return next[1];
    }
    next[2]
}

/// `max(max(a, b), c)` with C++ `std::max` semantics (`a < b ? b : a`), as
/// the classic implementations compute it (NaN propagates from the left).
#[inline]
fn max3(t: [f32; 3]) -> f32 {
    let m = if t[0] < t[1] { t[1] } else { t[0] };
    if m < t[2] { t[2] } else { m }
}

/// `min(min(a, b), c)` with C++ `std::min` semantics (`b < a ? b : a`).
#[inline]
fn min3(t: [f32; 3]) -> f32 {
    let m = if t[1] < t[0] { t[1] } else { t[0] };
    if t[2] < m { t[2] } else { m }
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::{Form, NodeKind, Root};

    fn one_leaf(cell: [u32; 3], depth: u8) -> Tree {
        // A chain of nodes down to one boundary voxel.
        let mut masks = Vec::new();
        for d in 0..depth {
            let shift = depth - d - 1;
            let bits = cell.map(|c| (c >> shift) & 1 == 1);
            let c = octree_core::child_index(bits[0], bits[1], bits[2]);
            let bit = 1u8 << c;
            let leaf = if d + 1 == depth { bit } else { 0 };
            masks.push(octree_core::Masks {
                child: bit,
                leaf,
                boundary: leaf,
                term: 0,
            });
        }
        Tree::from_bfs(
            Form::Shell,
            depth,
            octree_core::Frame::UNIT,
            Root::Node,
            &masks,
            Default::default(),
        )
        .unwrap()
    }

    #[test]
    fn hits_a_voxel_from_every_side() {
        let depth = 4;
        let tree = one_leaf([5, 9, 3], depth);
        let v = 1024.0;
        let centre = [5.5 * v, 9.5 * v, 3.5 * v];
        for axis in 0..3 {
            for sign in [1.0, -1.0] {
                let mut dir = [0.013, -0.021, 0.017];
                dir[axis] = sign;
                let mut origin = centre;
                origin[axis] -= sign * 20000.0;
                let ray = IndexRay::from_float(origin, dir).unwrap();
                let mut stats = Stats::default();
                let hit = trace(&tree, &ray, &mut stats).unwrap_or_else(|| panic!("axis {axis} sign {sign}"));
                assert_eq!(hit.cell.cell(), [5, 9, 3]);
                assert_eq!(hit.kind, NodeKind::BoundaryVoxel);
                let want = 20000.0 - 0.5 * v;
                assert!((hit.t - want).abs() < 1.0, "t {} want about {want}", hit.t);
                assert!(stats.nodes_visited >= depth as u64);
            }
        }
    }

    #[test]
    fn origin_inside_skips_what_is_behind() {
        let tree = one_leaf([1, 1, 1], 2);
        let v = 4096.0;
        // Inside the voxel: hit at t = 0.
        let ray = IndexRay::from_float([1.5 * v, 1.5 * v, 1.5 * v], [0.3, -1.0, 0.2]).unwrap();
        let hit = trace(&tree, &ray, &mut Stats::default()).unwrap();
        assert_eq!(hit.t, 0.0);
        // In front of it looking away: miss.
        let ray = IndexRay::from_float([2.5 * v, 1.5 * v, 1.5 * v], [1.0, 0.1, 0.1]).unwrap();
        assert!(trace(&tree, &ray, &mut Stats::default()).is_none());
    }

    #[test]
    fn parallel_rays_through_cell_interiors() {
        let tree = one_leaf([2, 0, 3], 2);
        let v = 4096.0;
        let ray = IndexRay::from_float([-5.0, 0.5 * v, 3.5 * v], [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(
            trace(&tree, &ray, &mut Stats::default()).unwrap().cell.cell(),
            [2, 0, 3]
        );
    }

    #[test]
    fn empty_tree_and_root_leaf() {
        let ray = IndexRay::from_float([-1.0, 5.0, 5.0], [1.0, 0.0, 0.0]).unwrap();
        let empty = Tree::from_bfs(
            Form::Shell,
            3,
            octree_core::Frame::UNIT,
            Root::Empty,
            &[],
            Default::default(),
        )
        .unwrap();
        assert!(trace(&empty, &ray, &mut Stats::default()).is_none());
        let full = Tree::from_bfs(
            Form::Volume,
            0,
            octree_core::Frame::UNIT,
            Root::Leaf(NodeKind::InteriorTerm),
            &[],
            Default::default(),
        )
        .unwrap();
        let hit = trace(&full, &ray, &mut Stats::default()).unwrap();
        assert_eq!(hit.cell, CellBox::ROOT);
        assert!((hit.t - 1.0).abs() < 1e-6);
    }
}
