//! The 48 cube symmetries (HARD-CASES 2.7.27) and main-direction ties
//! (2.2.9) for `integer::trace`.
//!
//! Axis permutations preserve the half-open boundary rule, so they are
//! tested on every ray (hard and random). Sign flips do not (a flip maps
//! `[lo, hi)` to `(N - hi, N - lo]`), so all 48 symmetries are tested on
//! generic rays, and the metamorphic comparison (traversal on the image
//! scene against the image of the traversal on the original) keeps only
//! the rays whose reference hit maps exactly; see `testing::Symmetry`.

mod suites;

use octree_trace::integer::trace;

#[test]
fn permutations_map_every_hit() {
    suites::permutations(trace, 300).assert_clean();
}

#[test]
fn all_48_symmetries_on_generic_rays() {
    let res = suites::all_symmetries_generic(trace, 150);
    res.transformed.assert_clean();
    res.metamorphic.assert_clean();
    // Generic rays should almost never meet a boundary tie.
    assert!(
        res.kept * 100 >= res.candidates * 95,
        "kept {} of {}",
        res.kept,
        res.candidates
    );
}

#[test]
fn main_axis_ties_do_not_change_the_hit() {
    suites::main_axis_ties(trace, 400).assert_clean();
}
