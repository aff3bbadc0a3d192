//! The float baseline (`float::trace`, Revelles et al. 2000) through the
//! same suites as the integer traversal. Its mismatches against the exact
//! reference are counted and printed, not asserted: the numbers document
//! where the classic algorithm fails. See them with
//! `cargo test -p octree-trace --test float_baseline -- --nocapture`.
//!
//! Asserted: that every suite ran rays, and that the baseline agrees on more
//! than half of the generic random rays (so a broken baseline fails).

mod suites;

use octree_trace::float::trace;
use octree_trace::testing::Tally;
use suites::Slopes;

fn show(t: &Tally) {
    assert!(t.rays > 0, "{}: no rays", t.name);
    eprintln!("float baseline | {}", t.summary());
}

#[test]
fn exhaustive() {
    // Main-direction lines only: the steep ones (twice as many) add run time
    // and nothing the float algorithm, which never sees the plane points,
    // treats differently.
    let mut t = Tally::new("exhaustive depth 1, 256 masks");
    for main in 0..3 {
        for positive in [true, false] {
            t.merge(suites::depth1_all_masks(trace, main, positive, Slopes::Main));
        }
    }
    show(&t);
    show(&suites::small_random_trees(trace, 2, 0..6, 1));
    show(&suites::small_random_trees(trace, 3, 0..8, 16));
}

#[test]
fn property() {
    show(&suites::hard_rays_in_random_trees(trace, &[1, 2, 3, 5, 9, 12, 14]));
    show(&suites::hard_rays_in_structural_trees(trace, &[1, 3, 9, 14]));
    let mut t = Tally::new("seeded random scenes");
    let seeds: Vec<u64> = (0..2000).collect();
    for (i, depth) in [4u8, 7, 10, 13, 14].into_iter().enumerate() {
        for form in [octree_core::Form::Shell, octree_core::Form::Volume] {
            t.merge(suites::scene(trace, 50 + i as u64, depth, 0.5, form, &seeds));
        }
    }
    show(&t);
}

#[test]
fn generic_rays_mostly_agree() {
    let t = suites::generic_rays(trace, &[3, 6, 9, 12, 14], 2000);
    show(&t);
    assert!(
        2 * t.mismatches() < t.rays,
        "the float baseline looks broken:\n{}",
        t.report()
    );
}

#[test]
fn symmetry() {
    show(&suites::permutations(trace, 300));
    let res = suites::all_symmetries_generic(trace, 150);
    show(&res.transformed);
    show(&res.metamorphic);
    show(&suites::main_axis_ties(trace, 400));
}

#[test]
fn watertight() {
    for depth in [10, 14] {
        let res = suites::watertight(trace, depth);
        show(&res.tally);
        eprintln!(
            "float baseline | watertight depth {depth}: {} leaks (misses) in {} rays through the solid's interior",
            res.leaks, res.crossing
        );
    }
}
