//! Leaf filters (`Stop::Filter` of a `Query`, from every start): rejecting a leaf must be
//! the same as the leaf not being there. Each test rejects a pseudo-random
//! half of the leaves (decided by the leaf's cell, so every entry point sees
//! the same filter) and compares with the exact reference on the tree built
//! from the accepted leaves only, on random trees to depth 14, random and
//! hard rays; an accept-everything filter equals the plain entry points.
//! (the filter from a resume point is tested with the point locator, in
//! `octree-coherence/tests/resume.rs`.)

use octree_core::{CellBox, Form, NodeKind, Tree};
use octree_trace::testing::{hard_rays, leaves, random_ray, random_tree, tree_from_leaves};
use octree_trace::{IndexRay, Path, Query, Start, Stats, Stop, integer, reference};

/// Whether the test's filter keeps `cell`: a hash of its coordinates.
fn kept(cell: CellBox, salt: u64) -> bool {
    let c = cell.cell();
    let mut h = salt ^ (cell.depth() as u64) << 60;
    for x in c {
        h = (h ^ x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
    }
    h & 1 == 0
}

fn kept_tree(tree: &Tree, salt: u64) -> Tree {
    let keep: Vec<_> = leaves(tree).into_iter().filter(|(c, _)| kept(*c, salt)).collect();
    tree_from_leaves(tree.depth(), tree.form(), &keep)
}

fn rays(seed: u64, depth: u8) -> Vec<IndexRay> {
    let mut v: Vec<_> = (0..300).map(|k| random_ray(seed * 7919 + k, depth)).collect();
    v.extend(hard_rays(depth).into_iter().step_by(7));
    v
}

#[test]
fn rejecting_a_leaf_equals_removing_it() {
    let mut hits = 0;
    let mut rejected = 0;
    for seed in 0..24u64 {
        let depth = [2u8, 5, 9, 12, 14, 14][seed as usize % 6];
        let form = if seed % 2 == 0 { Form::Volume } else { Form::Shell };
        let tree = random_tree(seed + 500, depth, 0.5, form);
        let reduced = kept_tree(&tree, seed);
        for ray in rays(seed, depth) {
            let mut st = Stats::default();
            let mut filter = |_: u32, _: NodeKind, cell: CellBox| {
                let k = kept(cell, seed);
                rejected += !k as u64;
                k
            };
            let got = Query::new().stop(Stop::Filter(&mut filter)).run(&tree, &ray, &mut st);
            let want = reference::trace(&reduced, &ray);
            assert_eq!(got.map(|h| h.cell), want.map(|h| h.cell), "seed {seed} ray {ray:?}");
            if let (Some(g), Some(w)) = (got, want) {
                assert_eq!(g.t, integer::trace(&reduced, &ray, &mut st).unwrap().t);
                assert!(octree_trace::testing::t_close(&ray, g.t, w.t));
                hits += 1;
            }
            // The path variant reports the same hit and a branch to it.
            let mut path = Path::default();
            let with_path = Query::new()
                .stop(Stop::Filter(&mut |_, _, c| kept(c, seed)))
                .record(&mut path)
                .run(&tree, &ray, &mut st);
            assert_eq!(with_path.map(|h| h.cell), got.map(|h| h.cell));
            if let Some(h) = with_path
                && path.len > 0
            {
                let parent = path.cells[path.len as usize - 1];
                assert_eq!(parent.depth() + 1, h.cell.depth());
                // A restart at any depth of that branch finds it again.
                for d in 0..path.len as usize {
                    let mut p2 = Path::default();
                    let again = Query::new()
                        .start(Start::Fork { path: &path, depth: d })
                        .stop(Stop::Filter(&mut |_, _, c| kept(c, seed)))
                        .record(&mut p2)
                        .run(&tree, &ray, &mut st);
                    assert_eq!(again.map(|h| h.cell), Some(h.cell), "restart at depth {d}");
                }
            }
        }
    }
    assert!(hits > 1500 && rejected > 1500, "{hits} hits, {rejected} rejections");
}

#[test]
fn accepting_every_leaf_is_the_plain_trace() {
    for seed in 0..12u64 {
        let depth = [3u8, 9, 14][seed as usize % 3];
        let tree = random_tree(seed + 900, depth, 0.6, Form::Shell);
        for ray in rays(seed + 50, depth) {
            let mut st = Stats::default();
            let a = integer::trace(&tree, &ray, &mut st);
            let b = Query::new()
                .stop(Stop::Filter(&mut |_, _, _| true))
                .run(&tree, &ray, &mut st);
            assert_eq!(a, b, "{ray:?}");
        }
    }
}
