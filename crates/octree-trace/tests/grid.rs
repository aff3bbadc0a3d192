//! The grid walk (`Start::Grid`: the top of the tree as a dense grid crossed
//! by an exact line walk) against the exact reference and the single walk:
//! every suite of `suites` run with `testing::grid_trace`, which traces each
//! ray through a grid of depth 0 to 4 (picked from the ray) and fails when
//! its hit differs from `integer::trace`'s; the reference checks the same
//! hit. Small cubes exhaustively, random trees to depth 14 with the hard
//! rays, the structural scenes, generic rays, the 48 symmetries; then every
//! grid depth on random trees of every depth, and the filtered form.

mod suites;

use octree_core::Form;
use octree_trace::testing::{aimed_ray, compare, grid_trace, hard_rays, random_ray, random_tree};
use octree_trace::{GRID_MAX_DEPTH, IndexRay, Query, Start, Stats, Stop, TopGrid, reference, trace};
use suites::Reject;

suites::stand_in_suites!(grid_trace);

/// Random trees of every depth 0 to 14, both forms, through grids of every
/// depth: random, aimed and hard rays (starts inside and outside the cube)
/// hit what the reference and the single walk hit.
#[test]
fn every_grid_depth_on_random_scenes() {
    for depth in 0..=14u8 {
        for (k, form) in [Form::Shell, Form::Volume].into_iter().enumerate() {
            let seed = 3000 + 2 * depth as u64 + k as u64;
            let tree = random_tree(seed, depth, 0.4, form);
            let rays = suites::mixed_rays(seed, depth, &tree, 150, 5);
            for g in 0..=GRID_MAX_DEPTH {
                let grid = TopGrid::new(&tree, g);
                for (i, ray) in rays.iter().enumerate() {
                    let got = Query::new()
                        .start(Start::Grid(&grid))
                        .run(&tree, ray, &mut Stats::default());
                    assert_eq!(
                        got,
                        trace(&tree, ray, &mut Stats::default()),
                        "tree depth {depth} {form:?} grid {g} ray {i}: {ray:?}"
                    );
                    compare(ray, reference::trace(&tree, ray), got)
                        .unwrap_or_else(|m| panic!("tree depth {depth} {form:?} grid {g}: {m}"));
                }
            }
        }
    }
}

/// The filtered grid walk: the hit is the filtered walk's from the root with the same filter,
/// asked about the same leaves in the same number (a leaf coarser than the
/// grid, met in several grid cells, is asked once).
#[test]
fn filtered_grid_walk_equals_the_filtered_single_walk() {
    for depth in [1u8, 2, 3, 4, 7, 9, 14] {
        for (k, form) in [Form::Shell, Form::Volume].into_iter().enumerate() {
            let seed = 7000 + 2 * depth as u64 + k as u64;
            let tree = random_tree(seed, depth, 0.5, form);
            let hard = hard_rays(depth);
            let rays: Vec<IndexRay> = (0..160)
                .map(|s| aimed_ray(seed * 31 + s, &tree))
                .chain((0..80).map(|s| random_ray(seed * 17 + s, depth)))
                .chain(hard.iter().step_by(11).copied())
                .collect();
            for g in 0..=GRID_MAX_DEPTH {
                let grid = TopGrid::new(&tree, g);
                for (i, ray) in rays.iter().enumerate() {
                    let (mut f, mut h) = (Reject::for_ray(i), Reject::for_ray(i));
                    let got = Query::new().start(Start::Grid(&grid)).stop(Stop::Filter(&mut f)).run(
                        &tree,
                        ray,
                        &mut Stats::default(),
                    );
                    let single = Query::new()
                        .stop(Stop::Filter(&mut h))
                        .run(&tree, ray, &mut Stats::default());
                    assert_eq!(got, single, "depth {depth} {form:?} grid {g} ray {i}: {ray:?}");
                    assert_eq!(
                        f.asked, h.asked,
                        "depth {depth} {form:?} grid {g} ray {i}: leaves asked"
                    );
                }
            }
        }
    }
}
