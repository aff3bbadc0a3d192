//! The traversal test suites, written once against a [`TraceFn`] and run by
//! the test files: `exhaustive`, `property`, `symmetry` and `watertight`
//! assert that `integer::trace` has no mismatch; `float_baseline` runs the
//! float traversal through the same suites and prints its counts.
//!
//! Every suite returns a [`Tally`] (or several) and asserts nothing itself.

// Each test file uses only some of the suites.
#![allow(dead_code, unused_macros, unused_imports)]

use octree_core::{CellBox, Form, NodeKind, ROOT_EDGE, Tree};
use octree_trace::testing::{
    SplitMix64, Tally, TraceFn, aimed_ray, all_masks_depth1, compare, generic_ray, hard_rays, random_ray, random_tree,
    symmetries, tree_from_leaves,
};
use octree_trace::{IndexRay, LeafFilter, ONE, ROOT_TICKS, Stats, reference};

const N: i64 = ROOT_EDGE as i64;

// ---------------------------------------------------------------------------
// Exhaustive small cubes (HARD-CASES 2.8).

/// Which window rays a suite takes: main-direction rays (`|upper - lower| <=
/// ROOT_TICKS` on both other axes, what `IndexRay::from_float` makes) or the
/// steeper rest (valid lines, but not in main-direction form).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slopes {
    /// `|upper - lower| <= ROOT_TICKS` on both other axes.
    Main,
    /// Some `|upper - lower| > ROOT_TICKS`.
    Steep,
}

fn slopes_of(lower: [i64; 2], upper: [i64; 2]) -> Slopes {
    if (0..2).all(|k| (upper[k] - lower[k]).abs() <= ROOT_TICKS) {
        Slopes::Main
    } else {
        Slopes::Steep
    }
}

/// The window coordinates for depth `depth`, in ticks: every half cell from
/// two cells below the cube to two cells above it (`{-2 .. n + 2}` cells in
/// half-cell steps, `n = 2^depth`).
pub fn window(depth: u8) -> Vec<i64> {
    let n = 1i64 << depth;
    let half = (N >> depth) * ONE / 2;
    (-4..=2 * n + 4).map(|k| k * half).collect()
}

/// Every ray of the window for one main axis and direction (whole lines, no
/// start), filtered by slope class.
pub fn window_rays(depth: u8, main: usize, positive: bool, slopes: Slopes) -> Vec<IndexRay> {
    let w = window(depth);
    let mut rays = Vec::new();
    for &l0 in &w {
        for &l1 in &w {
            for &u0 in &w {
                for &u1 in &w {
                    let (lower, upper) = ([l0, l1], [u0, u1]);
                    if slopes_of(lower, upper) == slopes {
                        rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                    }
                }
            }
        }
    }
    rays
}

/// All 256 depth-1 trees against every window ray of one main axis and
/// direction.
pub fn depth1_all_masks(trace: TraceFn, main: usize, positive: bool, slopes: Slopes) -> Tally {
    let trees: Vec<Tree> = (0..=255u8).map(all_masks_depth1).collect();
    let mut tally = Tally::new(format!(
        "depth 1, 256 masks, main {main} {}, {slopes:?} slopes",
        if positive { "+" } else { "-" }
    ));
    for ray in window_rays(1, main, positive, slopes) {
        for (mask, tree) in trees.iter().enumerate() {
            tally.run(trace, tree, &ray, reference::trace(tree, &ray), || {
                format!("mask {mask:#010b}")
            });
        }
    }
    tally
}

/// Seeded random trees of `depth` against the window rays of every main
/// axis and direction; `sample` keeps one ray in `sample` (by a seeded
/// choice), 1 = all.
pub fn small_random_trees(trace: TraceFn, depth: u8, seeds: std::ops::Range<u64>, sample: u64) -> Tally {
    let mut tally = Tally::new(format!("depth {depth}, trees {seeds:?}, 1 in {sample} window rays"));
    let mut rng = SplitMix64::new(depth as u64);
    for seed in seeds {
        let form = if seed % 2 == 0 { Form::Volume } else { Form::Shell };
        let density = [0.3, 0.5, 0.8][seed as usize % 3];
        let tree = random_tree(seed, depth, density, form);
        for main in 0..3 {
            for positive in [true, false] {
                for ray in window_rays(depth, main, positive, Slopes::Main) {
                    if sample > 1 && rng.range(0, sample as i64 - 1) != 0 {
                        continue;
                    }
                    tally.run(trace, &tree, &ray, reference::trace(&tree, &ray), || {
                        format!("random_tree({seed}, {depth}, {density}, {form:?})")
                    });
                }
            }
        }
    }
    tally
}

// ---------------------------------------------------------------------------
// Random scenes (HARD-CASES 2.8 property tests), deterministic form.

/// One random scene: a random tree, and for each seed one `random_ray` and
/// one `aimed_ray` at the tree's leaves.
pub fn scene(trace: TraceFn, tree_seed: u64, depth: u8, density: f64, form: Form, ray_seeds: &[u64]) -> Tally {
    let tree = random_tree(tree_seed, depth, density, form);
    let mut tally = Tally::new(format!("random_tree({tree_seed}, {depth}, {density}, {form:?})"));
    let context = || format!("random_tree({tree_seed}, {depth}, {density}, {form:?})");
    for &s in ray_seeds {
        for (how, ray) in [("random_ray", random_ray(s, depth)), ("aimed_ray", aimed_ray(s, &tree))] {
            tally.run(trace, &tree, &ray, reference::trace(&tree, &ray), || {
                format!("{}, {how}({s})", context())
            });
        }
    }
    tally
}

/// The hard rays of every depth in random trees of that depth (both forms).
pub fn hard_rays_in_random_trees(trace: TraceFn, depths: &[u8]) -> Tally {
    let mut tally = Tally::new("hard rays in random trees");
    for &depth in depths {
        let rays = hard_rays(depth);
        for (seed, form, density) in [(1, Form::Shell, 0.3), (2, Form::Volume, 0.6), (3, Form::Volume, 0.9)] {
            let tree = random_tree(seed, depth, density, form);
            for ray in &rays {
                tally.run(trace, &tree, ray, reference::trace(&tree, ray), || {
                    format!("random_tree({seed}, {depth}, {density}, {form:?})")
                });
            }
        }
    }
    tally
}

/// The hard rays against the HARD-CASES structural scenes (2.6) and the
/// floor of 2.3: empty and full trees, one voxel in each corner, one voxel
/// at the centre, voxels next to each root mid-plane at the deepest level,
/// and a floor `y in [0, v)`.
pub fn hard_rays_in_structural_trees(trace: TraceFn, depths: &[u8]) -> Tally {
    let mut tally = Tally::new("hard rays in structural trees");
    for &depth in depths {
        let rays = hard_rays(depth);
        for (name, tree) in structural_trees(depth) {
            for ray in &rays {
                tally.run(trace, &tree, ray, reference::trace(&tree, ray), || {
                    format!("{name}, depth {depth}")
                });
            }
        }
    }
    tally
}

/// The HARD-CASES 2.6 scenes (and the 2.3 floor) at `depth >= 1`.
pub fn structural_trees(depth: u8) -> Vec<(String, Tree)> {
    let n = 1u32 << depth;
    let cell = |c: [u32; 3]| CellBox::from_cell(c, depth).expect("in range");
    let bv = NodeKind::BoundaryVoxel;
    let mut res = vec![
        ("empty".to_string(), tree_from_leaves(depth, Form::Shell, &[])),
        (
            "root leaf".to_string(),
            tree_from_leaves(depth, Form::Volume, &[(CellBox::ROOT, NodeKind::BoundaryTerm)]),
        ),
    ];
    let corners: Vec<_> = (0..8u32)
        .map(|c| cell([(c >> 2) & 1, (c >> 1) & 1, c & 1].map(|b| b * (n - 1))))
        .map(|c| (c, bv))
        .collect();
    res.push((
        "eight corner voxels".into(),
        tree_from_leaves(depth, Form::Shell, &corners),
    ));
    let h = n / 2;
    if depth >= 1 {
        // The voxel just above the centre point touches all three mid-planes.
        res.push((
            "centre voxel".into(),
            tree_from_leaves(depth, Form::Shell, &[(cell([h, h, h]), bv)]),
        ));
        let mut beside = Vec::new();
        for axis in 0..3 {
            for side in [h - 1, h] {
                let mut c = [h / 2, h / 2 + 1, h / 2 + 2].map(|x| x.min(n - 1));
                c[axis] = side;
                beside.push((cell(c), bv));
            }
        }
        beside.sort_by_key(|(c, _)| (c.origin(), c.depth()));
        beside.dedup();
        res.push((
            "voxels beside the mid-planes".into(),
            tree_from_leaves(depth, Form::Shell, &beside),
        ));
        let mut floor = Vec::new();
        let step = (n / 64).max(1);
        for x in (0..n).step_by(step as usize) {
            for z in 0..n.min(64) {
                floor.push((cell([x, 0, z * step]), bv));
            }
        }
        res.push((
            "floor y in [0, v), sampled".into(),
            tree_from_leaves(depth, Form::Shell, &floor),
        ));
    }
    res
}

/// Generic rays in random trees: the sanity check for traversals that are
/// not exact (a sound one agrees on nearly all).
pub fn generic_rays(trace: TraceFn, depths: &[u8], rays_per_tree: u64) -> Tally {
    let mut tally = Tally::new("generic rays in random trees");
    for &depth in depths {
        let tree = random_tree(depth as u64 * 7 + 1, depth, 0.5, Form::Volume);
        for i in 0..rays_per_tree {
            let ray = generic_ray(i ^ (depth as u64) << 40);
            tally.run(trace, &tree, &ray, reference::trace(&tree, &ray), || {
                format!("depth {depth} ray {i}")
            });
        }
    }
    tally
}

// ---------------------------------------------------------------------------
// Symmetries (HARD-CASES 2.7.27 and 2.2.9).

/// The trees the symmetry suites use.
pub fn symmetry_trees() -> Vec<(String, Tree)> {
    [
        (3u8, 0.6, Form::Volume),
        (5, 0.4, Form::Shell),
        (9, 0.5, Form::Volume),
        (14, 0.5, Form::Shell),
    ]
    .into_iter()
    .enumerate()
    .map(|(i, (depth, density, form))| {
        let seed = 100 + i as u64;
        (
            format!("random_tree({seed}, {depth}, {density}, {form:?})"),
            random_tree(seed, depth, density, form),
        )
    })
    .collect()
}

/// The six axis permutations (exact for every ray): for each tree, its
/// hard rays and random rays, the traversal on the permuted scene must
/// report the image of the reference hit on the original scene.
pub fn permutations(trace: TraceFn, random_per_tree: u64) -> Tally {
    let mut tally = Tally::new("6 axis permutations, hard and random rays");
    for (name, tree) in symmetry_trees() {
        let mut rays = hard_rays(tree.depth());
        rays.extend((0..random_per_tree).map(|s| random_ray(s, tree.depth())));
        let want: Vec<_> = rays.iter().map(|r| reference::trace(&tree, r)).collect();
        for s in symmetries().into_iter().filter(|s| s.is_permutation()) {
            let img = s.apply_tree(&tree);
            for (ray, want) in rays.iter().zip(&want) {
                let r2 = s.apply_ray(ray);
                let got = trace(&img, &r2, &mut tally.stats);
                let expected = reference::trace(&img, &r2);
                // The reference itself is permutation-invariant; if not, the
                // symmetry code is broken, which the assert below shows.
                assert_eq!(
                    expected.map(|h| (h.cell, h.kind)),
                    want.map(|h| s.apply_hit(&h)),
                    "reference not permutation-invariant under {s}: {name}, {ray:?}"
                );
                tally.record(compare(&r2, expected, got), || format!("{name}, symmetry {s}"));
            }
        }
    }
    tally
}

/// The result of the flip suite.
pub struct FlipTallies {
    /// The traversal on each transformed scene against the reference there.
    pub transformed: Tally,
    /// Metamorphic: the traversal on the transformed scene against the image
    /// of the traversal on the original scene, over the rays whose reference
    /// hit maps exactly (no boundary tie).
    pub metamorphic: Tally,
    /// Rays compared before the filter, and kept by it.
    pub candidates: u64,
    /// Kept by the filter.
    pub kept: u64,
}

/// All 48 symmetries on generic rays (see `testing::Symmetry` for why the
/// flips need generic rays).
pub fn all_symmetries_generic(trace: TraceFn, rays_per_tree: u64) -> FlipTallies {
    let mut res = FlipTallies {
        transformed: Tally::new("48 symmetries, generic rays, against the reference"),
        metamorphic: Tally::new("48 symmetries, generic rays, metamorphic"),
        candidates: 0,
        kept: 0,
    };
    for (name, tree) in symmetry_trees() {
        let rays: Vec<_> = (0..rays_per_tree)
            .map(|s| generic_ray(s ^ (tree.depth() as u64) << 32))
            .collect();
        let base: Vec<_> = rays
            .iter()
            .map(|r| (reference::trace(&tree, r), trace(&tree, r, &mut Stats::default())))
            .collect();
        for s in symmetries() {
            let img = s.apply_tree(&tree);
            for (ray, (want_ref, want_got)) in rays.iter().zip(&base) {
                let r2 = s.apply_ray(ray);
                let expected = reference::trace(&img, &r2);
                let got = trace(&img, &r2, &mut res.transformed.stats);
                res.transformed
                    .record(compare(&r2, expected, got), || format!("{name}, symmetry {s}"));
                res.candidates += 1;
                let map = |h: Option<octree_trace::Hit>| h.map(|h| s.apply_hit(&h));
                if expected.map(|h| (h.cell, h.kind)) != map(*want_ref) {
                    continue;
                }
                res.kept += 1;
                res.metamorphic.rays += 1;
                let ok = got.map(|h| (h.cell, h.kind)) == map(*want_got);
                if !ok {
                    res.metamorphic.wrong_leaf += 1;
                    if res.metamorphic.first.len() < 5 {
                        res.metamorphic.first.push(format!(
                            "{name}, symmetry {s}: original {:?}, transformed {:?}\n  ray {}",
                            want_got.map(|h| (h.cell, h.kind)),
                            got.map(|h| (h.cell, h.kind)),
                            octree_trace::testing::describe_ray(ray)
                        ));
                    }
                }
            }
        }
    }
    res
}

/// HARD-CASES 2.2.9: when `|dx| = |dy| (>= |dz|)` the same line can be
/// written with main axis x or y (or z when all three tie); the choice must
/// not matter. For each line the traversal on every form must report the
/// reference's hit on the x form (the reference forms agree with each
/// other, which is asserted as a check of the construction).
pub fn main_axis_ties(trace: TraceFn, n_rays: u64) -> Tally {
    let mut tally = Tally::new("main-direction ties, every tied main axis");
    for (name, tree) in symmetry_trees() {
        let mut rng = SplitMix64::new(tree.depth() as u64 + 900);
        let cell_ticks = (N >> tree.depth()) * ONE;
        for _ in 0..n_rays {
            // A point on a 16-tick lattice (so every form is exact), half of
            // the time on the lattice of the tree's cells.
            let lattice = if rng.chance(0.5) { cell_ticks } else { 16 };
            let p = [0; 3].map(|_| rng.range(0, ROOT_TICKS / lattice) * lattice);
            let sx = rng.pick(&[16, -16]);
            let sy = rng.pick(&[16, -16]);
            let dz = rng.pick(&[16, -16, 0, 3, -5, 8]);
            let d = [sx, sy, dz];
            let start = rng.chance(0.3);
            let Some(x_form) = ray_through_main(p, d, 0, start) else {
                continue;
            };
            let want = reference::trace(&tree, &x_form);
            for main in 1..3 {
                if d[main].abs() != 16 {
                    continue;
                }
                let Some(form) = ray_through_main(p, d, main, start) else {
                    continue;
                };
                let same = reference::trace(&tree, &form);
                assert_eq!(
                    same.map(|h| h.cell),
                    want.map(|h| h.cell),
                    "reference depends on the main axis: {name}, {x_form:?} vs {form:?}"
                );
                let got = trace(&tree, &form, &mut tally.stats);
                tally.record(compare_cells(&form, want, got), || {
                    format!("{name}, x form {}", octree_trace::testing::describe_ray(&x_form))
                });
            }
        }
    }
    tally
}

/// As `testing::compare` but ignoring `t` (the two forms of one line have
/// different parameter scales).
fn compare_cells(
    ray: &IndexRay,
    expected: Option<octree_trace::Hit>,
    got: Option<octree_trace::Hit>,
) -> Result<(), Box<octree_trace::testing::Mismatch>> {
    let fix = |h: Option<octree_trace::Hit>| h.map(|h| octree_trace::Hit { t: 0.0, ..h });
    compare(ray, fix(expected), fix(got))
}

// ---------------------------------------------------------------------------
// Watertightness (HARD-CASES 2.8).

/// A wall, quad or block of leaves and the points where rays must not leak.
pub struct Tight {
    /// What it is.
    pub name: String,
    /// The tree.
    pub tree: Tree,
    /// Points (ticks) on shared edges and corners that rays pass through.
    pub points: Vec<[i64; 3]>,
    /// The box the leaves fill (units, `lo` inclusive, `hi` exclusive).
    pub solid: ([i64; 3], [i64; 3]),
}

/// The box that `leaves` fill, in units (assumes they fill it).
fn bounds(leaves: &[(CellBox, NodeKind)]) -> ([i64; 3], [i64; 3]) {
    let mut lo = [i64::MAX; 3];
    let mut hi = [i64::MIN; 3];
    for (c, _) in leaves {
        for a in 0..3 {
            lo[a] = lo[a].min(c.origin()[a] as i64);
            hi[a] = hi[a].max((c.origin()[a] + c.edge()) as i64);
        }
    }
    (lo, hi)
}

/// Whether `ray` passes through the open interior of the box `(lo, hi)`
/// (units): exact, by cross-multiplication. Such a ray runs through solid
/// matter for a positive length; missing the box is a leak, not a tie.
pub fn through_interior(ray: &IndexRay, lo: [i64; 3], hi: [i64; 3]) -> bool {
    if ray.misses() {
        return false;
    }
    let main = ray.main();
    let (lower, upper) = ray.planes();
    // The open interval (a_num / a_den, b_num / b_den) of m, dens > 0.
    let (mut a, mut b) = (
        (lo[main] as i128 * ONE as i128, 1i128),
        (hi[main] as i128 * ONE as i128, 1i128),
    );
    if let Some(s) = ray.start() {
        // The start is closed, but an open interval either way has a point
        // beyond it iff it has one on the open side.
        if ray.positive() {
            if (s as i128) * a.1 > a.0 {
                a = (s as i128, 1);
            }
        } else if (s as i128) * b.1 < b.0 {
            b = (s as i128, 1);
        }
    }
    let r = ROOT_TICKS as i128;
    for (k, axis) in octree_trace::other_axes(main).into_iter().enumerate() {
        let (l, d) = (lower[k] as i128, (upper[k] - lower[k]) as i128);
        let (p, q) = (lo[axis] as i128 * ONE as i128, hi[axis] as i128 * ONE as i128);
        if d == 0 {
            if !(p < l && l < q) {
                return false;
            }
            continue;
        }
        // p < l + d m / r < q.
        let (mut x, mut y) = (((p - l) * r, d), ((q - l) * r, d));
        if d < 0 {
            (x, y) = ((-(q - l) * r, -d), (-(p - l) * r, -d));
        }
        if x.0 * a.1 > a.0 * x.1 {
            a = x;
        }
        if y.0 * b.1 < b.0 * y.1 {
            b = y;
        }
    }
    a.0 * b.1 < b.0 * a.1
}

/// Walls and quads at `depth` (10 or 14), placed at a generic spot and
/// straddling the root mid-planes (where the shared edges belong to
/// different root children).
pub fn tight_scenes(depth: u8) -> Vec<Tight> {
    let e = (N >> depth) as u32;
    let n = 1u32 << depth;
    let cell = |c: [u32; 3]| CellBox::from_cell(c, depth).expect("in range");
    let t = |u: u32| u as i64 * ONE;
    let mut res = Vec::new();
    for (place, at) in [
        ("generic", [n / 3, n / 5, n / 7]),
        ("mid-planes", [n / 2 - 2, n / 2 - 2, n / 2 - 2]),
    ] {
        // A wall: 4 x 4 leaves in the plane x = at[0], y and z from at[1], at[2].
        for axis in 0..3 {
            let [u, v] = octree_trace::other_axes(axis);
            let mut leaves = Vec::new();
            let mut points = Vec::new();
            for i in 0..4 {
                for j in 0..4 {
                    let mut c = [0; 3];
                    c[axis] = at[axis];
                    c[u] = at[u] + i;
                    c[v] = at[v] + j;
                    leaves.push((cell(c), NodeKind::BoundaryVoxel));
                }
            }
            // Shared edges and corners on both faces and in the middle of the slab.
            for off in [0, e / 2, e] {
                for i in 0..=4 {
                    for j in 0..=8 {
                        let mut p = [0; 3];
                        p[axis] = t(at[axis] * e + off);
                        p[u] = t((at[u] + i) * e);
                        p[v] = t(at[v] * e) + j as i64 * t(e) / 2;
                        points.push(p);
                        let mut q = p;
                        q[u] = t(at[u] * e) + j as i64 * t(e) / 2;
                        q[v] = t((at[v] + i) * e);
                        points.push(q);
                    }
                }
            }
            res.push(Tight {
                name: format!("{place} 4x4 wall normal to axis {axis}, depth {depth}"),
                tree: tree_from_leaves(depth, Form::Shell, &leaves),
                points,
                solid: bounds(&leaves),
            });
        }
        // A quad: four leaves around an edge along each axis.
        for axis in 0..3 {
            let [u, v] = octree_trace::other_axes(axis);
            let mut leaves = Vec::new();
            for (i, j) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let mut c = at;
                c[u] += i;
                c[v] += j;
                leaves.push((cell(c), NodeKind::BoundaryVoxel));
            }
            let mut points = Vec::new();
            for k in 0..=4 {
                let mut p = [0; 3];
                p[axis] = t(at[axis] * e) + k * t(e) / 4;
                p[u] = t((at[u] + 1) * e);
                p[v] = t((at[v] + 1) * e);
                points.push(p);
            }
            res.push(Tight {
                name: format!("{place} quad around an edge along axis {axis}, depth {depth}"),
                tree: tree_from_leaves(depth, Form::Shell, &leaves),
                points,
                solid: bounds(&leaves),
            });
        }
        // A 2 x 2 x 2 block around one corner point.
        let leaves: Vec<_> = (0..8u32)
            .map(|c| {
                (
                    cell([at[0] + (c >> 2 & 1), at[1] + (c >> 1 & 1), at[2] + (c & 1)]),
                    NodeKind::BoundaryVoxel,
                )
            })
            .collect();
        res.push(Tight {
            name: format!("{place} 2x2x2 block around a corner, depth {depth}"),
            tree: tree_from_leaves(depth, Form::Shell, &leaves),
            points: vec![[0, 1, 2].map(|a| t((at[a] + 1) * e))],
            solid: bounds(&leaves),
        });
    }
    res
}

/// Directions (in sixteenths) for rays through the watertightness points:
/// axis-parallel, along face and space diagonals, and shallow mixes.
fn tight_dirs() -> Vec<[i64; 3]> {
    let mut dirs = Vec::new();
    for a in [-16, -8, 0, 8, 16] {
        for b in [-16, -3, 0, 5, 16] {
            for c in [-16, 0, 16] {
                if a != 0 || b != 0 || c != 0 {
                    dirs.push([a, b, c]);
                    dirs.push([b, c, a]);
                    dirs.push([c, a, b]);
                }
            }
        }
    }
    dirs.sort_unstable();
    dirs.dedup();
    dirs
}

/// The exact plane ray through `p` (ticks) with direction `d` (integers),
/// main axis chosen as `IndexRay::from_float` would; `None` when the plane
/// points would not be whole ticks. `start_at_p`: the ray starts at `p`.
pub fn ray_through(p: [i64; 3], d: [i64; 3], start_at_p: bool) -> Option<IndexRay> {
    ray_through_main(p, d, octree_trace::main_axis(d.map(|c| c as f64)), start_at_p)
}

/// As [`ray_through`] with the main axis given (`d[main] != 0`).
pub fn ray_through_main(p: [i64; 3], d: [i64; 3], main: usize, start_at_p: bool) -> Option<IndexRay> {
    let [u, v] = octree_trace::other_axes(main);
    let dm = d[main];
    if dm == 0 {
        return None;
    }
    // Along the main axis the other coordinates move by d[k] / dm per tick.
    let at = |k: usize, m: i64| -> Option<i64> {
        let num = d[k] as i128 * (m - p[main]) as i128;
        (num % dm as i128 == 0).then(|| p[k] + (num / dm as i128) as i64)
    };
    let lower = [at(u, 0)?, at(v, 0)?];
    let upper = [at(u, ROOT_TICKS)?, at(v, ROOT_TICKS)?];
    let start = start_at_p.then_some(p[main]);
    Some(IndexRay::from_planes(main, lower, upper, dm > 0, start))
}

/// The result of a watertightness run.
pub struct Leaks {
    /// Every ray against the reference.
    pub tally: Tally,
    /// Rays that pass through the interior of the solid but that the
    /// traversal misses.
    pub leaks: u64,
    /// Rays that pass through the interior of the solid (the rays the suite
    /// is about; a ray touching the solid's outside only may rightly miss).
    pub crossing: u64,
}

/// Rays through every shared edge and corner point of the walls and quads
/// of `depth`, in every direction of `tight_dirs`: exact whole lines, exact
/// lines started at the point, and float rays (`IndexRay::from_float`) from
/// about 2^17 units away.
pub fn watertight(trace: TraceFn, depth: u8) -> Leaks {
    let mut res = Leaks {
        tally: Tally::new(format!("watertight, depth {depth}")),
        leaks: 0,
        crossing: 0,
    };
    let dirs = tight_dirs();
    for scene in tight_scenes(depth) {
        for p in &scene.points {
            for d in &dirs {
                // The exact line (whole, and started at the point), and a
                // float ray from about 2^17 units away (the camera far off).
                let far = IndexRay::from_float(
                    [0, 1, 2].map(|a| p[a] as f64 / ONE as f64 - d[a] as f64 * 8192.0),
                    d.map(|c| c as f64),
                )
                .expect("finite, non-zero");
                for ray in [ray_through(*p, *d, false), ray_through(*p, *d, true), Some(far)] {
                    let Some(ray) = ray else { continue };
                    let expected = reference::trace(&scene.tree, &ray);
                    let got = trace(&scene.tree, &ray, &mut res.tally.stats);
                    if through_interior(&ray, scene.solid.0, scene.solid.1) {
                        assert!(expected.is_some(), "the reference leaks: {}, {ray:?}", scene.name);
                        res.crossing += 1;
                        if got.is_none() {
                            res.leaks += 1;
                        }
                    }
                    res.tally.record(compare(&ray, expected, got), || scene.name.clone());
                }
            }
        }
    }
    res
}

// ---------------------------------------------------------------------------
// Stand-ins for `integer::trace` (the packet walk, the grid walk).

/// One `#[test]` per traversal suite for `$trace`, a [`TraceFn`] that must
/// answer as `integer::trace` does: small cubes exhaustively (main and steep
/// lines), depth-2 windows, hard rays in random and structural trees to
/// depth 14, generic rays, the 48 symmetries.
macro_rules! stand_in_suites {
    ($trace:path) => {
        #[test]
        fn depth1_all_masks_every_main_axis_and_direction() {
            for main in 0..3 {
                for positive in [true, false] {
                    suites::depth1_all_masks($trace, main, positive, suites::Slopes::Main).assert_clean();
                }
            }
        }

        #[test]
        fn depth1_all_masks_steep_lines() {
            for main in 0..3 {
                suites::depth1_all_masks($trace, main, true, suites::Slopes::Steep).assert_clean();
            }
        }

        #[test]
        fn depth2_random_trees_full_window() {
            suites::small_random_trees($trace, 2, 0..3, 1).assert_clean();
        }

        #[test]
        fn hard_rays_in_random_trees() {
            suites::hard_rays_in_random_trees($trace, &[1, 2, 3, 5, 9, 12, 14]).assert_clean();
        }

        #[test]
        fn hard_rays_in_structural_trees() {
            suites::hard_rays_in_structural_trees($trace, &[1, 3, 9, 14]).assert_clean();
        }

        #[test]
        fn generic_rays() {
            suites::generic_rays($trace, &[4, 9, 14], 400).assert_clean();
        }

        #[test]
        fn all_48_symmetries_on_generic_rays() {
            let res = suites::all_symmetries_generic($trace, 60);
            res.transformed.assert_clean();
            res.metamorphic.assert_clean();
        }
    };
}
pub(crate) use stand_in_suites;

/// A leaf filter for the filtered walks' tests: rejects the leaves whose
/// index plus cell depth falls in one residue class, counting what it was
/// asked.
#[derive(Clone, Copy, Debug)]
pub struct Reject {
    pub modulus: u32,
    pub class: u32,
    pub asked: u32,
}

impl Reject {
    /// The filter of ray `i` of a test (modulus 2-4, class 0-1).
    pub fn for_ray(i: usize) -> Reject {
        Reject {
            modulus: 2 + (i % 3) as u32,
            class: (i % 2) as u32,
            asked: 0,
        }
    }
}

impl LeafFilter for Reject {
    fn accept(&mut self, leaf: u32, _: NodeKind, cell: CellBox) -> bool {
        self.asked += 1;
        (leaf + cell.depth() as u32) % self.modulus != self.class
    }
}

/// The rays of a random scene's test: `each` random rays and `each` rays
/// aimed at `tree`'s leaves (seeded from `seed`), then every `hard_step`-th
/// hard ray of `depth`.
pub fn mixed_rays(seed: u64, depth: u8, tree: &Tree, each: u64, hard_step: usize) -> Vec<IndexRay> {
    (0..each)
        .map(|s| random_ray(seed * 7919 + s, depth))
        .chain((0..each).map(|s| aimed_ray(seed * 104_729 + s, tree)))
        .chain(hard_rays(depth).iter().step_by(hard_step).copied())
        .collect()
}
