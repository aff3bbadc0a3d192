//! Property tests (HARD-CASES 2.8): `integer::trace` against the exact
//! reference on random trees (depth 0 to 14, mixed leaf depths and kinds,
//! both forms) with random rays mixed with the hard rays of
//! `testing::hard_rays`; plus the hard rays in fixed random and structural
//! trees, deterministically.

mod suites;

use octree_core::Form;
use octree_trace::integer::trace;
use octree_trace::testing::{aimed_ray, check, hard_rays, random_ray, random_tree};
use octree_trace::{IndexRay, Stats};
use proptest::prelude::*;
use proptest::sample::Index;

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Random tree; random rays, rays aimed at its leaves and a random pick of
    /// hard rays: the same hit.
    #[test]
    fn integer_matches_reference_on_random_scenes(
        tree_seed: u64,
        depth in 0u8..=14,
        density in 0.05f64..0.95,
        shell: bool,
        ray_seeds in prop::collection::vec(any::<u64>(), 0..48),
        aimed_seeds in prop::collection::vec(any::<u64>(), 0..48),
        hard in prop::collection::vec(any::<Index>(), 0..32),
    ) {
        let form = if shell { Form::Shell } else { Form::Volume };
        let tree = random_tree(tree_seed, depth, density, form);
        let hard_all = hard_rays(depth);
        let rays = ray_seeds
            .iter()
            .map(|&s| random_ray(s, depth))
            .chain(aimed_seeds.iter().map(|&s| aimed_ray(s, &tree)))
            .chain(hard.iter().map(|i| hard_all[i.index(hard_all.len())]));
        for ray in rays {
            if let Err(m) = check(trace, &tree, &ray) {
                return Err(TestCaseError::fail(format!("random_tree({tree_seed}, {depth}, {density}, {form:?}): {m}")));
            }
        }
    }
}

/// Every hard ray in random trees of depths 1 to 14.
#[test]
fn hard_rays_in_random_trees() {
    suites::hard_rays_in_random_trees(trace, &[1, 2, 3, 5, 9, 12, 14]).assert_clean();
}

/// Every hard ray in the structural scenes of HARD-CASES 2.6 and the floor of 2.3.
#[test]
fn hard_rays_in_structural_trees() {
    suites::hard_rays_in_structural_trees(trace, &[1, 3, 9, 14]).assert_clean();
}

/// Seeded scenes, many rays each (a deterministic complement to the proptest).
#[test]
fn seeded_random_scenes() {
    let mut tally = octree_trace::testing::Tally::new("seeded random scenes");
    let seeds: Vec<u64> = (0..2000).collect();
    for (i, depth) in [4u8, 7, 10, 13, 14].into_iter().enumerate() {
        for form in [Form::Shell, Form::Volume] {
            tally.merge(suites::scene(trace, 50 + i as u64, depth, 0.5, form, &seeds));
        }
    }
    tally.assert_clean();
}

/// HARD-CASES 2.1.4: `-0.0` direction components give the same ray, and the
/// same hit, as `+0.0`.
#[test]
fn negative_zero_directions_equal_positive_zero() {
    let tree = random_tree(9, 9, 0.6, Form::Volume);
    let mut n = 0;
    for ray in hard_rays(9) {
        let d = ray.dir();
        if !d.contains(&0.0) {
            continue;
        }
        let o = ray.origin();
        let plus = IndexRay::from_float(o, d.map(|c| if c == 0.0 { 0.0 } else { c })).unwrap();
        for mask in 1..8u8 {
            let minus_dir: Vec<f64> = (0..3)
                .map(|a| {
                    if d[a] == 0.0 && mask & (1 << a) != 0 {
                        -0.0
                    } else if d[a] == 0.0 {
                        0.0
                    } else {
                        d[a]
                    }
                })
                .collect();
            let minus = IndexRay::from_float(o, [minus_dir[0], minus_dir[1], minus_dir[2]]).unwrap();
            assert_eq!(plus, minus, "from_float must normalise -0.0");
            assert_eq!(
                trace(&tree, &plus, &mut Stats::default()),
                trace(&tree, &minus, &mut Stats::default())
            );
            n += 1;
        }
    }
    assert!(n > 100, "{n} rays with zero components");
}

/// The contract's `t` is that of the fixed-point ray: `t_at_main` of the
/// exact entry coordinate on the quantised plane points. For a nearly
/// parallel float ray the unquantised origin and direction enter a leaf
/// elsewhere: here the plane points are within half a tick of the float
/// line, but the x slope is 2e-5, so the entry along z moves by about 0.4
/// units. Found by the property test (`aimed_ray`), kept as a fixed case.
#[test]
fn entry_t_is_that_of_the_fixed_point_ray() {
    let cell = octree_core::CellBox::from_cell([110, 32, 138], 8).unwrap();
    let tree =
        octree_trace::testing::tree_from_leaves(8, Form::Volume, &[(cell, octree_core::NodeKind::InteriorVoxel)]);
    let ray = IndexRay::from_float(
        [7039.98099720892, 2726.4862387243265, 9736.19916862944],
        [0.04303454572982446, -1409.7092246201337, -1975.220105749706],
    )
    .unwrap();
    if let Err(m) = check(trace, &tree, &ray) {
        panic!("{m}");
    }
}
