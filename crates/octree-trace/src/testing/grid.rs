//! The grid walk around a ray under test: [`grid_trace`] traces a ray
//! through a [`crate::TopGrid`] of a depth picked from the ray (0 to
//! [`crate::GRID_MAX_DEPTH`]) and checks its hit against the single walk's,
//! so that every suite written against a [`TraceFn`](super::TraceFn) tests
//! the grid's line walk too.

use octree_core::Tree;

use crate::{GRID_MAX_DEPTH, Hit, IndexRay, Query, Start, Stats, TopGrid, trace};

/// The grid depth [`grid_trace`] uses for `ray`: spread over
/// `0..=GRID_MAX_DEPTH` by the ray's points.
pub fn grid_depth_for(ray: &IndexRay) -> u8 {
    let (lower, upper) = ray.planes();
    let h = (lower[0] ^ upper[1].rotate_left(13) ^ lower[1].rotate_left(29) ^ upper[0].rotate_left(43)) as u64;
    (h.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 61) as u8 % (GRID_MAX_DEPTH + 1)
}

/// [`crate::trace`] of `ray` through the grid walk ([`Start::Grid`]
/// on a grid of `tree` at [`grid_depth_for`]); returns its hit and adds its
/// counters.
///
/// # Panics
/// When the hit differs from the single walk's (a mismatch of the grid
/// walk, which the caller's test reports).
pub fn grid_trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    let grid = TopGrid::new(tree, grid_depth_for(ray));
    let hit = Query::new().start(Start::Grid(&grid)).run(tree, ray, stats);
    let single = trace(tree, ray, &mut Stats::default());
    assert_eq!(
        hit,
        single,
        "grid walk (depth {}) of {ray:?}: {hit:?}, the single walk {single:?}",
        grid.depth()
    );
    hit
}
