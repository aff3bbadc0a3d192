//! Watertightness (HARD-CASES 2.8): walls (4 x 4 leaves), quads
//! (four leaves around an edge) and 2 x 2 x 2 blocks at depths 10 and 14,
//! at a generic spot and straddling the root mid-planes; rays through every
//! shared edge and corner point, including rays lying in the shared faces,
//! as exact whole lines, started at the point, and as float rays from far
//! away. `integer::trace` must match the
//! reference on every ray and never miss where the reference hits.

mod suites;

use octree_trace::integer::trace;

fn run(depth: u8) {
    let res = suites::watertight(trace, depth);
    assert!(res.crossing > 10_000, "{} crossing rays", res.crossing);
    assert_eq!(res.leaks, 0, "{} leaks\n{}", res.leaks, res.tally.report());
    res.tally.assert_clean();
}

#[test]
fn walls_and_quads_depth10() {
    run(10);
}

#[test]
fn walls_and_quads_depth14() {
    run(14);
}
