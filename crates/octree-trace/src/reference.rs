//! Exact brute-force reference traversal for tests (feature `reference`).
//!
//! This is the oracle every traversal is compared with, so it is written to be
//! obviously correct rather than fast: for every occupied leaf it computes, in
//! exact rational arithmetic, the set of main-axis coordinates `m` (ticks) at
//! which the ray lies in the leaf's half-open box, and then picks the first
//! leaf by the boundary rule below. It works in the original frame (no
//! mirroring of axes) and is O(leaves) per ray.
//!
//! # The boundary rule
//! - A leaf cell is half-open, `[lo, hi)` on every axis, i.e.
//!   `[lo * ONE, hi * ONE)` in ticks.
//! - The ray is the set of points `P(m)`, `m` real (ticks): main coordinate
//!   `m`, other coordinates `lower[k] + (upper[k] - lower[k]) * m / ROOT_TICKS`;
//!   with `start() == Some(s)` only `m >= s` (travelling towards `+main`) or
//!   `m <= s` (otherwise) belong to it, `s` included. A ray that `misses()`
//!   is empty.
//! - A leaf is crossed iff some point of the ray lies in its box. Every
//!   occupied leaf counts, boundary and interior kinds alike.
//! - The first hit is the crossed leaf whose set of ray points comes first in
//!   the direction of travel: the smallest infimum of `m` (largest supremum
//!   when travelling towards `-main`); on a tie, the leaf that contains the
//!   bounding point itself. Cells partition space, so the winner is unique.
//! - `Hit::t` is `ray.t_at_main(entry)` for the entry bound (the start when
//!   the ray starts inside the leaf), clamped to `>= 0` when the ray has a
//!   start.
//!
//! Not here: anything fast. Integer products are formed in `i128`; the
//! `IndexRay` range invariant (plane points within `[-2^14, 2 * 2^14]`
//! units unless the ray misses) bounds them by `2^89`.

use crate::order::{End, earlier, span};
use crate::{Hit, IndexRay};
use octree_core::{CellBox, Tree};

/// First leaf hit by `ray` under the boundary rule (module docs).
///
/// O(leaves), allocation only for the leaf walk of `Tree::for_each_leaf`.
pub fn trace(tree: &Tree, ray: &IndexRay) -> Option<Hit> {
    if ray.misses() {
        return None;
    }
    let positive = ray.positive();
    let mut best: Option<(End, Hit)> = None;
    tree.for_each_leaf(|cell, kind, leaf| {
        let span = span(cell, ray);
        if span.is_empty() {
            return;
        }
        // The main axis bounds every span, so the entry end always exists.
        let entry = if positive { span.lo } else { span.hi }.expect("the main axis bounds the span");
        let better = match &best {
            None => true,
            Some((b, _)) => earlier(entry, *b, positive),
        };
        if better {
            let mut t = ray.t_at_main(entry.at.to_f64());
            if ray.start().is_some() {
                t = t.max(0.0);
            }
            best = Some((entry, Hit { leaf, kind, cell, t }));
        }
    });
    best.map(|(_, hit)| hit)
}

/// The state byte of `cell` for `ray`: bit `i` set iff the ray crosses child
/// `i` (same rule as [`trace`], including the ray's start and `misses`).
///
/// # Panics
/// If `cell` is at `MAX_DEPTH` (it has no children).
pub fn crossed_children(cell: CellBox, ray: &IndexRay) -> u8 {
    assert!(
        cell.depth() < octree_core::MAX_DEPTH,
        "a cell at the maximum depth has no children"
    );
    (0..8u8)
        .filter(|&c| crosses(cell.child(c), ray))
        .fold(0, |acc, c| acc | (1 << c))
}

/// Whether some point of `ray` lies in the half-open box of `cell`.
pub fn crosses(cell: CellBox, ray: &IndexRay) -> bool {
    !ray.misses() && !span(cell, ray).is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{all_masks_depth1, tree_from_leaves};
    use crate::{ONE, ROOT_TICKS};
    use octree_core::{Form, NodeKind, ROOT_EDGE};

    const R: i64 = ROOT_TICKS;
    const N: f64 = ROOT_EDGE as f64;

    fn units(x: i64) -> i64 {
        x * ONE
    }

    fn cell(c: [u32; 3], depth: u8) -> CellBox {
        CellBox::from_cell(c, depth).unwrap()
    }

    /// Every node along the main diagonal: its children 0 and 7 are crossed
    /// and no others, at every depth.
    #[test]
    fn main_diagonal_crosses_children_0_and_7() {
        for positive in [true, false] {
            let ray = IndexRay::from_planes(0, [0, 0], [R, R], positive, None);
            let mut c = CellBox::ROOT;
            for depth in 0..14u8 {
                assert_eq!(crossed_children(c, &ray), 0b1000_0001, "depth {depth}");
                c = c.child(0);
            }
            let mut c = CellBox::ROOT;
            for depth in 0..14u8 {
                assert_eq!(crossed_children(c, &ray), 0b1000_0001, "depth {depth} (upper corner)");
                c = c.child(7);
            }
        }
    }

    #[test]
    fn paper_state_byte_example() {
        // The paper's example 0b0011_0001: children 0, 4, 5 for a main-x ray
        // with z rising, which crosses z = h after x = h. z(m) = h/4 + h m / R
        // reaches h at m = 3R/4.
        let h = R / 2;
        let ray = IndexRay::from_planes(0, [h / 4, h / 4], [h / 2, h / 4 + h], true, None);
        assert_eq!(crossed_children(CellBox::ROOT, &ray), 0b0011_0001);
    }

    #[test]
    fn floor_face_rule() {
        // A floor of boundary voxels: y in [0, v), full x and z, depth 3.
        let depth = 3;
        let v = (ROOT_EDGE >> depth) as i64;
        let mut leaves = Vec::new();
        for x in 0..8 {
            for z in 0..8 {
                leaves.push((cell([x, 0, z], depth), NodeKind::BoundaryVoxel));
            }
        }
        let tree = tree_from_leaves(depth, Form::Shell, &leaves);
        // Main x, in the plane y = const, z rising.
        let at_y = |y: i64| IndexRay::from_planes(0, [y, units(100)], [y, units(9000)], true, None);
        let hit = trace(&tree, &at_y(0)).expect("y = 0: the bottom face belongs to the floor");
        assert_eq!(hit.cell, cell([0, 0, 0], depth));
        assert!(
            trace(&tree, &at_y(units(v))).is_none(),
            "y = v: the top face is outside"
        );
        assert!(
            trace(&tree, &at_y(units(v) - 1)).is_some(),
            "one tick below the top face"
        );
        assert!(trace(&tree, &at_y(units(v - 1))).is_some(), "y = v - 1");
        assert!(trace(&tree, &at_y(-1)).is_none(), "one tick below the floor");
    }

    #[test]
    fn cube_faces_are_half_open() {
        let full = tree_from_leaves(1, Form::Shell, &[(CellBox::ROOT, NodeKind::BoundaryTerm)]);
        for main in 0..3 {
            for positive in [true, false] {
                let on = |a: i64, b: i64| IndexRay::from_planes(main, [a, b], [a, b], positive, None);
                assert!(trace(&full, &on(0, 0)).is_some(), "lower edge belongs to the cube");
                assert!(trace(&full, &on(R, R / 2)).is_none(), "face at N is outside");
                assert!(trace(&full, &on(R / 2, R)).is_none(), "face at N is outside");
                assert!(trace(&full, &on(R - 1, R - 1)).is_some(), "one tick inside");
                assert!(trace(&full, &on(-1, R / 2)).is_none(), "one tick outside");
            }
        }
    }

    #[test]
    fn entry_t_and_direction() {
        // Two voxels on the x axis line y = z = v/2 at depth 2; travelling +x
        // hits the left one, -x the right one.
        let depth = 2;
        let v = (ROOT_EDGE >> depth) as i64;
        let tree = tree_from_leaves(
            depth,
            Form::Shell,
            &[
                (cell([1, 0, 0], depth), NodeKind::BoundaryVoxel),
                (cell([3, 0, 0], depth), NodeKind::BoundaryVoxel),
            ],
        );
        let p = units(v / 2);
        let fwd = IndexRay::from_planes(0, [p, p], [p, p], true, None);
        let hit = trace(&tree, &fwd).unwrap();
        assert_eq!(hit.cell, cell([1, 0, 0], depth));
        assert!((hit.t - v as f64).abs() < 1e-9, "t = {}", hit.t);
        let back = IndexRay::from_planes(0, [p, p], [p, p], false, None);
        let hit = trace(&tree, &back).unwrap();
        assert_eq!(hit.cell, cell([3, 0, 0], depth));
        // Travelling -x from the far face, the entry is x = N (the open end
        // of the leaf's box): t = 0.
        assert!(hit.t.abs() < 1e-9, "t = {}", hit.t);
        // A start inside the left voxel, travelling -x: hit at t = 0.
        let inside = IndexRay::from_float([1.5 * v as f64, v as f64 / 2.0, v as f64 / 2.0], [-1.0, 0.0, 0.0]).unwrap();
        let hit = trace(&tree, &inside).unwrap();
        assert_eq!(hit.cell, cell([1, 0, 0], depth));
        assert_eq!(hit.t, 0.0);
        // Started between the two voxels travelling +x: the right one.
        let mid = IndexRay::from_float([2.5 * v as f64, v as f64 / 2.0, v as f64 / 2.0], [1.0, 0.0, 0.0]).unwrap();
        let hit = trace(&tree, &mid).unwrap();
        assert_eq!(hit.cell, cell([3, 0, 0], depth));
        assert!((hit.t - 0.5 * v as f64).abs() < 1e-9);
    }

    #[test]
    fn start_on_a_face_belongs_to_the_ray() {
        let depth = 1;
        let tree = all_masks_depth1(0b0000_0001);
        let h = R / 2;
        // Child 0 is [0, h)^3. Travelling -x, starting exactly at x = 0: the
        // start point is on the ray and in child 0.
        let p = h / 2;
        let r = IndexRay::from_planes(0, [p, p], [p, p], false, Some(0));
        assert_eq!(trace(&tree, &r).unwrap().cell, cell([0, 0, 0], depth));
        // Travelling +x starting at x = h: child 0 is behind.
        let r = IndexRay::from_planes(0, [p, p], [p, p], true, Some(h));
        assert!(trace(&tree, &r).is_none());
        // Travelling -x starting at x = h: x = h is not in child 0, but
        // every m < h is; the first hit enters at the open end h.
        let r = IndexRay::from_planes(0, [p, p], [p, p], false, Some(h));
        assert_eq!(trace(&tree, &r).unwrap().cell, cell([0, 0, 0], depth));
    }

    #[test]
    fn single_point_contact_wins_the_tie() {
        // Travelling +x with y falling through the lattice point (h, h, .):
        // the point itself lies in child 6 (x, y upper); right after it the
        // ray is in child 4 (x upper, y lower). Both have infimum h; the one
        // containing the point wins.
        let h = R / 2;
        let z = h / 2;
        let ray = IndexRay::from_planes(0, [R, z], [0, z], true, None);
        // y(m) = R - m: through (h, h) at m = h.
        assert_eq!(
            crossed_children(CellBox::ROOT, &ray),
            0b0101_0100,
            "children 2, 4 and 6"
        );
        let both = all_masks_depth1(0b0101_0000);
        assert_eq!(trace(&both, &ray).unwrap().cell, cell([1, 1, 0], 1));
        let only4 = all_masks_depth1(0b0001_0000);
        assert_eq!(trace(&only4, &ray).unwrap().cell, cell([1, 0, 0], 1));
        // Child 6 is crossed at a single point.
        let only6 = all_masks_depth1(0b0100_0000);
        let hit = trace(&only6, &ray).unwrap();
        assert!((hit.t - N / 2.0).abs() < 1e-9);
    }

    /// Under the half-open rule, a ray through the shared edge of two leaves
    /// that meet only along that edge, crossing the edge perpendicularly to
    /// the pair, touches neither: the closed edge belongs to a third cell.
    /// This is the rule's documented limit of watertightness.
    #[test]
    fn diagonal_pair_lets_the_perpendicular_ray_through_their_edge() {
        // Children 2 (y upper) and 4 (x upper) share the edge x = y = h.
        let pair = all_masks_depth1(0b0001_0100);
        let z = R / 4;
        let ray = IndexRay::from_planes(0, [0, z], [R, z], true, None);
        assert!(trace(&pair, &ray).is_none());
        // The same line crosses children 0 and 6 (and touches 6 at the edge).
        assert_eq!(crossed_children(CellBox::ROOT, &ray), 0b0100_0001);
    }

    #[test]
    fn misses_and_far_rays() {
        let full = all_masks_depth1(0xFF);
        let far = IndexRay::from_planes(0, [units(1 << 20), 0], [units(1 << 20), R], true, None);
        assert!(far.misses());
        assert!(trace(&full, &far).is_none());
        assert_eq!(crossed_children(CellBox::ROOT, &far), 0);
        // Miss the cube by one unit and by one tick.
        let by_unit = IndexRay::from_planes(1, [-ONE, R / 2], [-ONE, R / 2], true, None);
        assert!(trace(&full, &by_unit).is_none());
        let by_tick = IndexRay::from_planes(1, [R / 2, R], [R / 2, R], true, None);
        assert!(trace(&full, &by_tick).is_none());
        // Touching only the lower corner (0, 0, 0): a hit, at one point.
        let corner = IndexRay::from_planes(0, [0, 0], [-R, -R], true, None);
        assert_eq!(trace(&full, &corner).unwrap().cell, cell([0, 0, 0], 1));
        // Touching only the upper corner (N, N, N): outside.
        let corner = IndexRay::from_planes(0, [2 * R, 2 * R], [R, R], true, None);
        assert!(trace(&full, &corner).is_none());
        // Along the cube face x = N.
        let face = IndexRay::from_planes(1, [R, 0], [R, R], true, None);
        assert!(trace(&full, &face).is_none());
    }

    #[test]
    fn state_byte_agrees_with_single_child_trees() {
        let mut rng = crate::testing::SplitMix64::new(7);
        for _ in 0..2000 {
            let ray = crate::testing::random_ray(rng.next_u64(), 3);
            let byte = crossed_children(CellBox::ROOT, &ray);
            for c in 0..8u8 {
                let tree = all_masks_depth1(1 << c);
                assert_eq!(byte & (1 << c) != 0, trace(&tree, &ray).is_some(), "{ray:?} child {c}");
            }
        }
    }

    #[test]
    fn empty_and_root_leaf() {
        let empty = all_masks_depth1(0);
        let ray = IndexRay::from_planes(2, [1, 1], [R - 1, R - 1], true, None);
        assert!(trace(&empty, &ray).is_none());
        let root = tree_from_leaves(0, Form::Volume, &[(CellBox::ROOT, NodeKind::InteriorTerm)]);
        let hit = trace(&root, &ray).unwrap();
        assert_eq!(
            (hit.leaf, hit.kind, hit.cell),
            (0, NodeKind::InteriorTerm, CellBox::ROOT)
        );
        assert_eq!(hit.t, 0.0);
    }
}
