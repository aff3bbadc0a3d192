//! Exhaustive small cubes (HARD-CASES 2.8): `integer::trace` against the
//! exact reference on every window ray of every depth-1 occupancy pattern,
//! and of seeded random depth-2 and depth-3 trees.
//!
//! The window: every pair of plane points with coordinates in
//! `{-2 .. n + 2}` cells in half-cell steps (`n = 2^depth`), each main axis,
//! both directions, whole lines. Rays whose plane points differ by more than
//! the cube edge on an axis are not in main-direction form (no
//! `IndexRay::from_float` ray looks like that); they run as separate tests.

mod suites;

use octree_trace::integer::trace;
use suites::Slopes;

fn depth1(main: usize, positive: bool) {
    suites::depth1_all_masks(trace, main, positive, Slopes::Main).assert_clean();
}

#[test]
fn depth1_all_masks_main_x_positive() {
    depth1(0, true);
}

#[test]
fn depth1_all_masks_main_x_negative() {
    depth1(0, false);
}

#[test]
fn depth1_all_masks_main_y_positive() {
    depth1(1, true);
}

#[test]
fn depth1_all_masks_main_y_negative() {
    depth1(1, false);
}

#[test]
fn depth1_all_masks_main_z_positive() {
    depth1(2, true);
}

#[test]
fn depth1_all_masks_main_z_negative() {
    depth1(2, false);
}

fn depth1_steep(main: usize) {
    let mut tally = octree_trace::testing::Tally::new(format!("depth 1, 256 masks, steep lines, main {main}"));
    for positive in [true, false] {
        tally.merge(suites::depth1_all_masks(trace, main, positive, Slopes::Steep));
    }
    tally.assert_clean();
}

/// Lines steeper than 45 degrees against the main axis, written on its planes.
#[test]
fn depth1_all_masks_steep_lines_main_x() {
    depth1_steep(0);
}

#[test]
fn depth1_all_masks_steep_lines_main_y() {
    depth1_steep(1);
}

#[test]
fn depth1_all_masks_steep_lines_main_z() {
    depth1_steep(2);
}

#[test]
fn depth2_random_trees_full_window() {
    suites::small_random_trees(trace, 2, 0..6, 1).assert_clean();
}

#[test]
fn depth3_random_trees_sampled_window() {
    suites::small_random_trees(trace, 3, 0..8, 16).assert_clean();
}
