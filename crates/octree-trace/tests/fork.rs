//! Restart at a fork node (`Start::Fork` of a `Query`) against full traces and the
//! reference: restarting on the hit's own path at any depth finds the same
//! leaf, and a restart in an unrelated subtree finds only what lies there.

use octree_core::Form;
use octree_trace::testing::{random_ray, random_tree};
use octree_trace::{Path, Query, Start, Stats, reference};

#[test]
fn restart_on_own_path_finds_the_same_hit() {
    let mut checked = 0;
    for seed in 0..30u64 {
        let depth = [3u8, 6, 9, 12, 14][seed as usize % 5];
        let tree = random_tree(seed, depth, 0.5, if seed % 2 == 0 { Form::Volume } else { Form::Shell });
        for k in 0..300 {
            let ray = random_ray(seed * 7919 + k, depth);
            let mut st = Stats::default();
            let mut path = Path::default();
            let full = Query::new().record(&mut path).run(&tree, &ray, &mut st);
            assert_eq!(full.map(|h| h.cell), reference::trace(&tree, &ray).map(|h| h.cell));
            let Some(full) = full else { continue };
            for d in 0..path.len as usize {
                let mut p2 = Path::default();
                let got = Query::new()
                    .start(Start::Fork { path: &path, depth: d })
                    .record(&mut p2)
                    .run(&tree, &ray, &mut st)
                    .unwrap_or_else(|| panic!("restart at depth {d} lost the hit of {ray:?}"));
                assert_eq!(got.cell, full.cell, "restart at depth {d}");
                assert_eq!(got.leaf, full.leaf);
                assert_eq!(p2, path, "restart at depth {d} rebuilds the path");
                checked += 1;
            }
        }
    }
    assert!(checked > 1000, "only {checked} restarts checked");
}

#[test]
fn restart_elsewhere_finds_only_what_the_subtree_holds() {
    // Restarting a ray in the subtree of another ray's hit returns the first
    // leaf of that subtree on the ray, which the reference confirms: it is
    // crossed, and no leaf of the subtree is crossed earlier.
    let mut n_hit = 0;
    let mut n_none = 0;
    for seed in 0..20u64 {
        let depth = [4u8, 8, 12][seed as usize % 3];
        let tree = random_tree(100 + seed, depth, 0.6, Form::Shell);
        let mut paths = Vec::new();
        for k in 0..200 {
            let ray = random_ray(seed * 31 + k, depth);
            let mut st = Stats::default();
            let mut p = Path::default();
            if Query::new().record(&mut p).run(&tree, &ray, &mut st).is_some() && p.len > 1 {
                paths.push(p);
            }
        }
        for (k, p) in paths.iter().enumerate() {
            let ray = random_ray(seed * 131 + k as u64 + 5000, depth);
            let d = p.len as usize - 1;
            let mut st = Stats::default();
            let mut out = Path::default();
            let sub = p.cells[d];
            let got = Query::new()
                .start(Start::Fork { path: p, depth: d })
                .record(&mut out)
                .run(&tree, &ray, &mut st);
            // The reference restricted to the subtree: the first crossed leaf
            // inside `sub`.
            let restricted = octree_trace::testing::leaves(&tree)
                .into_iter()
                .filter(|(c, _)| {
                    let (o, e) = (sub.origin(), sub.edge());
                    (0..3).all(|a| c.origin()[a] >= o[a] && c.origin()[a] < o[a] + e)
                })
                .collect::<Vec<_>>();
            let sub_tree = octree_trace::testing::tree_from_leaves(tree.depth(), Form::Shell, &restricted);
            let want = reference::trace(&sub_tree, &ray);
            assert_eq!(got.map(|h| h.cell), want.map(|h| h.cell), "restart in {sub:?}");
            if got.is_some() { n_hit += 1 } else { n_none += 1 }
        }
    }
    assert!(n_hit > 20 && n_none > 20, "{n_hit} hits, {n_none} misses");
}
