//! A query resumed at a located point (`Start::Resume`) equals the query
//! from the root, hit and recorded branch, on
//! random trees with the hard rays, random rays and rays aimed at leaves,
//! for points anywhere on the ray before its first hit (the premise the exact
//! schedule's certificate gives), including points on split planes.

use octree_coherence::Locator;
use octree_core::CellBox;
use octree_core::{Form, Tree};
use octree_trace::testing::{SplitMix64, aimed_ray, hard_rays, random_ray, random_tree};
use octree_trace::{IndexRay, Path, Query, Start, Stats, Stop};

const MARGIN: f64 = 1e-3;

/// Resume `ray` at several points before its first hit (anywhere along it for
/// a miss); returns how many resumes were checked.
fn check(tree: &Tree, ray: &IndexRay, rng: &mut SplitMix64) -> usize {
    check_with(tree, ray, rng, None)
}

/// Whether the filtered test keeps a leaf: a hash of its cell, so that
/// about half the leaves are rejected.
fn kept(cell: CellBox, salt: u64) -> bool {
    let mut h = salt ^ (cell.depth() as u64) << 60;
    for x in cell.cell() {
        h = (h ^ x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
    }
    h & 1 == 0
}

/// As [`check`], with the leaf filter [`kept`] of `salt` when given: the
/// resumed walk with the filter equals the filtered trace from the root,
/// resumed anywhere before the first *accepted* leaf.
fn check_with(tree: &Tree, ray: &IndexRay, rng: &mut SplitMix64, salt: Option<u64>) -> usize {
    let mut st = Stats::default();
    let mut keep = |_, _, c| salt.is_none_or(|s| kept(c, s));
    let mut full_path = Path::default();
    let full = Query::new()
        .stop(Stop::Filter(&mut keep))
        .record(&mut full_path)
        .run(tree, ray, &mut st);
    let (o, d) = (ray.origin(), ray.dir());
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    // Parameters to try: before the hit's entry (less a tick's worth), or
    // along the whole cube for a miss.
    let t_end = match full {
        Some(h) => h.t - 1e-3 / len,
        None => 3.0 * 16384.0 / len,
    };
    if t_end <= 0.0 {
        return 0;
    }
    let mut loc = Locator::new(tree);
    let mut checked = 0;
    for k in 0..6 {
        let f = match k {
            0 => 0.0,
            1 => 0.999,
            _ => rng.range(0, 1_000_000) as f64 / 1e6,
        };
        let mut t = f * t_end;
        let a = rng.range(0, 2) as usize;
        if k == 5 && d[a] != 0.0 {
            // Move along the ray to where one coordinate lies on a split
            // plane: no child can be assumed there.
            let plane = ((o[a] + t * d[a]) / 256.0).round() * 256.0;
            let ts = (plane - o[a]) / d[a];
            if ts < 0.0 || ts >= t_end {
                continue;
            }
            t = ts;
        }
        let mut p = [0, 1, 2].map(|a| o[a] + t * d[a]);
        if k == 5 {
            p[a] = ((p[a] / 256.0).round()) * 256.0;
        }
        let Some(at) = loc.resume_at(p, MARGIN) else { continue };
        let mut path = Path::default();
        let got = Query::new()
            .start(Start::Resume(at))
            .stop(Stop::Filter(&mut keep))
            .record(&mut path)
            .run(tree, ray, &mut st);
        if salt.is_none() {
            // Without a filter, the plain stop (the filter's walk is the
            // same but for the leaf tests).
            let plain = Query::new().start(Start::Resume(at)).run(tree, ray, &mut st);
            assert_eq!(plain, got, "resumed at {p:?} (t = {t}): plain stop");
        }
        match (full, got) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                assert_eq!((a.leaf, a.cell), (b.leaf, b.cell), "resumed at {p:?} (t = {t})");
                assert!((a.t - b.t).abs() <= 1e-9 * a.t.abs().max(1.0), "t {} vs {}", a.t, b.t);
                assert_eq!(path, full_path, "resumed at {p:?} (t = {t}): the recorded branch");
            }
            _ => panic!("resumed at {p:?} (t = {t}): {full:?} vs {got:?}"),
        }
        checked += 1;
    }
    checked
}

#[test]
fn resume_equals_trace() {
    let mut rng = SplitMix64::new(20261213);
    let mut checked = 0;
    for seed in 0..40u64 {
        let depth = 3 + (seed % 8) as u8;
        let form = if seed % 2 == 0 { Form::Shell } else { Form::Volume };
        let tree = random_tree(seed, depth, 0.35, form);
        let mut rays = if seed % 8 == 0 { hard_rays(depth) } else { Vec::new() };
        rays.extend((0..300).map(|k| random_ray(seed * 1000 + k, depth)));
        rays.extend((0..300).map(|k| aimed_ray(seed * 1000 + k, &tree)));
        for r in &rays {
            checked += check(&tree, r, &mut rng);
        }
    }
    assert!(checked > 50_000, "only {checked} resumes checked");
}

#[test]
fn filtered_resume_equals_filtered_trace() {
    let mut rng = SplitMix64::new(20261218);
    let mut checked = 0;
    for seed in 0..24u64 {
        let depth = [4u8, 7, 10, 14][seed as usize % 4];
        let tree = random_tree(seed + 77, depth, 0.4, Form::Shell);
        let mut rays = if seed % 6 == 0 { hard_rays(depth) } else { Vec::new() };
        rays.extend((0..300).map(|k| random_ray(seed * 1000 + k, depth)));
        rays.extend((0..300).map(|k| aimed_ray(seed * 1000 + k, &tree)));
        for r in &rays {
            checked += check_with(&tree, r, &mut rng, Some(seed));
        }
    }
    assert!(checked > 20_000, "only {checked} resumes checked");
}
