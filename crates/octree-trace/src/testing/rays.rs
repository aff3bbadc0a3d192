//! Test rays: the hard rays of `docs/HARD-CASES.md`, random rays, rays
//! aimed at a tree's leaves, and generic rays (ties only by accident).

use octree_core::{CellBox, MAX_DEPTH, Tree};

use super::*;
use crate::{IndexRay, ONE, ROOT_TICKS, other_axes};

fn units(x: i64) -> i64 {
    x * ONE
}

fn float_ray(origin: [f64; 3], dir: [f64; 3]) -> IndexRay {
    IndexRay::from_float(origin, dir).expect("test rays are finite and non-zero")
}

/// The line through `p` (ticks) with slopes `num[k] / den` per main-axis
/// tick on the two other axes, as exact plane points. `den` must divide
/// `num[k] * p[main]` and `num[k] * ROOT_TICKS` for the ray to pass through
/// `p` exactly (true for a power-of-two `den <= ONE` and `p` on whole units).
fn through(main: usize, p: [i64; 3], num: [i64; 2], den: i64, positive: bool, start: Option<i64>) -> IndexRay {
    let [u, v] = other_axes(main);
    let lower = [p[u] - num[0] * p[main] / den, p[v] - num[1] * p[main] / den];
    let upper = [
        lower[0] + num[0] * ROOT_TICKS / den,
        lower[1] + num[1] * ROOT_TICKS / den,
    ];
    IndexRay::from_planes(main, lower, upper, positive, start)
}

/// A point from a triple in main-axis order: `rot(main, [a, b, c])` puts
/// `a` on `main` and `b`, `c` on the other two axes in increasing order.
fn rot(main: usize, abc: [i64; 3]) -> [i64; 3] {
    let [u, v] = other_axes(main);
    let mut p = [0; 3];
    p[main] = abc[0];
    p[u] = abc[1];
    p[v] = abc[2];
    p
}

/// The hard rays of `docs/HARD-CASES.md` sections 2.1 to 2.5 for trees of
/// the given depth (voxel edge `v = 2^(MAX_DEPTH - depth)` units; depth 0..=MAX_DEPTH):
///
/// - 2.1: axis-parallel rays on every axis and sign at `0, 1, v/2, v - 1,
///   v, v + 1, N/2 - 1, N/2, N - 1, N` and one tick off split planes; one
///   zero component on a split plane (`k v`) and at `k v - 1`; `-0.0`
///   directions next to their `+0.0` twins; near-parallel drift of one unit
///   and one tick over the cube;
/// - 2.2: the four cube diagonals and the edge lines in root mid-planes per
///   main axis and sign; shallow rays through lattice points of every depth
///   up to `depth`; 45-degree ties `|dx| = |dy|` and `|dx| = |dy| = |dz|`;
/// - 2.3: grazing rays in the planes `k v`, `k v - 1` and faces of the cube;
/// - 2.4: plane points far outside (`2^20`, `2^24`, `2^30` units: `misses`),
///   far-away origins with in-range plane points, fractional origins;
/// - 2.5: origins at cell centres of every depth, on voxel faces, edges and
///   corners and on the cube boundary; starts on split planes; rays missing
///   the cube by one unit or one tick and rays touching only a cube edge or
///   corner; tiny-magnitude directions.
///
/// Deterministic; a few thousand rays.
///
/// # Panics
/// If `depth > MAX_DEPTH`.
pub fn hard_rays(depth: u8) -> Vec<IndexRay> {
    assert!(depth <= MAX_DEPTH, "depth {depth} exceeds {MAX_DEPTH}");
    let v = N >> depth;
    let r = ROOT_TICKS;
    let h = N / 2;
    let mut rays = Vec::new();
    let sorted = |mut xs: Vec<i64>| {
        xs.sort_unstable();
        xs.dedup();
        xs
    };

    // 2.1.1-2: axis-parallel rays, every main axis and sign.
    let s = sorted(vec![0, 1, v / 2, v - 1, v, v + 1, h - 1, h, N - 1, N]);
    for main in 0..3 {
        for positive in [true, false] {
            for &a in &s {
                for &b in &s {
                    let p = [units(a), units(b)];
                    rays.push(IndexRay::from_planes(main, p, p, positive, None));
                }
            }
            // One tick either side of a split plane and of the root mid-plane.
            let ticks = [units(v) - 1, units(v) + 1, units(h) - 1, units(h) + 1];
            for &a in &ticks {
                for &b in &ticks {
                    rays.push(IndexRay::from_planes(main, [a, b], [a, b], positive, None));
                }
            }
        }
    }

    // 2.1.3: one zero component on a split plane and one unit below it.
    let mut planes = Vec::new();
    for k in [1, 2, 3, (N / v) / 2, (N / v) - 1] {
        if k >= 1 && k * v <= N {
            planes.extend([k * v, k * v - 1]);
        }
    }
    let planes = sorted(planes);
    for main in 0..3 {
        for positive in [true, false] {
            for zero in 0..2 {
                for &c in &planes {
                    let mut lower = [units(N / 4) + 3, units(N / 4) + 3];
                    let mut upper = [units(3 * N / 4) - 7, units(N) - 1];
                    lower[zero] = units(c);
                    upper[zero] = units(c);
                    rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                    let (lo, up) = (lower[1 - zero], upper[1 - zero]);
                    lower[1 - zero] = up;
                    upper[1 - zero] = lo;
                    rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                }
            }
        }
    }

    // 2.1.4: -0.0 components next to +0.0.
    let vf = v as f64;
    let nf = N as f64;
    for main in 0..3 {
        for sign in [1.0, -1.0] {
            for (a, b) in [
                (0.5 * vf, 0.5 * vf),
                (vf, vf),
                (nf / 2.0, 0.0),
                (100.25, nf / 2.0 + 0.5),
            ] {
                let [u, w] = other_axes(main);
                let mut origin = [0.0; 3];
                origin[main] = if sign > 0.0 { -10.0 } else { nf + 10.0 };
                origin[u] = a;
                origin[w] = b;
                for zeros in [[0.0, 0.0], [-0.0, -0.0], [-0.0, 0.0]] {
                    let mut dir = [0.0; 3];
                    dir[main] = sign;
                    dir[u] = zeros[0];
                    dir[w] = zeros[1];
                    rays.push(float_ray(origin, dir));
                }
            }
        }
    }

    // 2.1.5: near-parallel, one unit and one tick of drift over the cube.
    for main in 0..3 {
        for positive in [true, false] {
            for y in [0, units(v) - 1, units(h) - ONE, units(N) - ONE] {
                for drift in [1, -1, ONE, -ONE] {
                    for z in [units(v) / 2 + 3, units(h)] {
                        rays.push(IndexRay::from_planes(main, [y, z], [y + drift, z], positive, None));
                        rays.push(IndexRay::from_planes(main, [z, y], [z, y + drift], positive, None));
                    }
                }
            }
        }
    }

    // 2.2.6-7: cube diagonals, edge lines in root mid-planes, face diagonals.
    for main in 0..3 {
        for positive in [true, false] {
            let lines: [([i64; 2], [i64; 2]); 10] = [
                ([0, 0], [r, r]),
                ([0, r], [r, 0]),
                ([r, 0], [0, r]),
                ([r, r], [0, 0]),
                ([0, r / 2], [r, r / 2]),
                ([r / 2, 0], [r / 2, r]),
                ([r, r / 2], [0, r / 2]),
                ([0, 0], [r, 0]),
                ([0, r], [r, r]),
                ([r / 2, r / 2], [r / 2, r / 2]),
            ];
            for (lower, upper) in lines {
                rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
            }
        }
    }
    for (o, d) in [
        ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]),
        ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
        ([nf / 2.0; 3], [-1.0, -1.0, -1.0]),
        ([nf / 2.0; 3], [1.0, -1.0, 1.0]),
        ([nf + 5.0, nf + 5.0, nf + 5.0], [-1.0, -1.0, -1.0]),
    ] {
        rays.push(float_ray(o, d));
    }

    // 2.2.8: shallow rays through lattice points of every depth up to `depth`.
    let slopes: [[i64; 2]; 6] = [[4, 2], [-3, 8], [8, -8], [0, 4], [16, 16], [-16, 8]];
    for d in 1..=depth {
        let e = N >> d;
        let cells = 1i64 << d;
        let odd_hi = if cells >= 2 { cells - 1 } else { 1 };
        let mid = (cells / 2) | 1;
        for abc in [[1, odd_hi, mid], [mid, 1, odd_hi]] {
            for main in 0..3 {
                let p = rot(main, abc.map(|k| units(k * e)));
                for (i, num) in slopes.iter().enumerate() {
                    rays.push(through(main, p, *num, 16, i % 2 == 0, None));
                }
                // From the lattice point itself, both ways.
                let pf = p.map(|c| c as f64 / ONE as f64);
                let mut dir = [0.31, -0.17, 0.23];
                dir[main] = 1.0;
                rays.push(float_ray(pf, dir));
                rays.push(float_ray(pf, dir.map(|c| -c)));
            }
        }
    }

    // 2.2.9: main-direction ties.
    let targets = [
        [nf / 2.0 + 0.5, nf / 3.0, nf / 4.0],
        [vf, vf, vf],
        [nf / 2.0, nf / 2.0, 3.0 * vf],
    ];
    let tie_dirs = [
        [1.0, 1.0, 0.25],
        [1.0, -1.0, 0.5],
        [-1.0, 1.0, -0.125],
        [-1.0, -1.0, 0.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
        [0.5, 1.0, -1.0],
        [1.0, 0.25, -1.0],
    ];
    for t in targets {
        for d in tie_dirs {
            let o = [0, 1, 2].map(|a| t[a] - d[a] * 20000.0);
            rays.push(float_ray(o, d));
            rays.push(float_ray(t, d));
        }
    }
    for positive in [true, false] {
        // |dy| = |dx| exactly on the planes of main x.
        rays.push(IndexRay::from_planes(
            0,
            [0, units(h) + 5],
            [r, units(h) - 9],
            positive,
            None,
        ));
        rays.push(IndexRay::from_planes(0, [r, units(v)], [0, units(v)], positive, None));
    }

    // 2.3.10: grazing rays in the planes k v, k v - 1 (one slot constant).
    let graze = sorted(vec![0, 1, v - 1, v, v + 1, h, N - v, N - 1, N]);
    for main in 0..3 {
        for positive in [true, false] {
            for slot in 0..2 {
                for &c in &graze {
                    for cc in [units(c), units(c) - 1] {
                        let mut lower = [units(N / 10), units(N / 10)];
                        let mut upper = [units(9 * N / 10) + 1, units(9 * N / 10) + 1];
                        lower[slot] = cc;
                        upper[slot] = cc;
                        rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
                    }
                }
            }
        }
    }

    // 2.4.13: plane points far outside (the constructor sets `misses`), and
    // far-away origins whose plane points are in range.
    for far in [1i64 << 20, 1 << 24, 1 << 30] {
        for sign in [1, -1] {
            let f = units(sign * far);
            rays.push(IndexRay::from_planes(0, [f, 0], [f + 5, r], true, None));
            rays.push(IndexRay::from_planes(1, [0, f], [r, f], false, None));
            rays.push(IndexRay::from_planes(2, [f, f], [-f, -f], true, None));
        }
    }
    for (o, d) in [
        ([1e9, 5.5, 7.25], [-1.0, 1e-6, 0.0]),
        ([-1073741824.0, 100.0, 100.0], [1.0, 1e-4, 1e-5]),
        ([16777216.0, 16777216.0, 8000.5], [-1.0, -1.0, 0.0]),
        ([-1073741824.0, -1073741824.0, 100.0], [1.0, 1.0, 0.0]),
        ([5.0, -1e7, 5.0], [1e-3, 1.0, 1e-3]),
        ([1e12, 1e12, 1e12], [1.0, 1.0, 1.0]),
    ] {
        rays.push(float_ray(o, d));
    }
    // 2.4.15: fractional origins and directions.
    let mut rng = SplitMix64::new(0x2415 ^ depth as u64);
    for _ in 0..20 {
        let o = [0; 3].map(|_| rng.uniform(-0.2 * nf, 1.2 * nf));
        let t = [0; 3].map(|_| rng.uniform(0.0, nf));
        rays.push(float_ray(o, [0, 1, 2].map(|a| t[a] - o[a])));
    }

    // 2.5.16-17: origins at cell centres of every depth.
    let dirs = [
        [1.0, 0.3, -0.2],
        [-0.2, 1.0, 0.3],
        [0.3, -0.2, -1.0],
        [-1.0, -1.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    for d in 0..=depth {
        let e = (N >> d) as f64;
        let last = ((1i64 << d) - 1) as f64;
        for c in [[0.0, 0.0, 0.0], [last, 0.0, last], [(last / 2.0).floor(), last, 0.0]] {
            let o = c.map(|k| (k + 0.5) * e);
            for dir in dirs {
                rays.push(float_ray(o, dir));
            }
        }
    }
    // 2.5.18: origins on voxel faces, edges, corners and on the cube boundary.
    let on = [
        [vf, 0.5 * vf, 0.5 * vf],
        [vf, vf, 0.5 * vf],
        [vf, vf, vf],
        [nf / 2.0, nf / 2.0, nf / 2.0],
        [nf / 2.0, nf / 2.0 + 0.5 * vf, vf],
        [0.0, nf / 2.0 + 0.5, 100.5],
        [nf, 7.5, 9.5],
        [0.0, 0.0, 0.0],
        [nf, nf, nf],
        [nf, 0.0, nf / 2.0],
    ];
    let on_dirs = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1.0, 1.0, 1.0],
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, 1.0],
        [0.37, -0.61, 0.29],
        [-0.43, 0.21, -0.77],
    ];
    for o in on {
        for d in on_dirs {
            rays.push(float_ray(o, d));
        }
    }
    // Starts exactly on split planes, both ways.
    for main in 0..3 {
        for positive in [true, false] {
            for s in [0, units(v), units(h), r, units(N - v)] {
                let (lower, upper) = (
                    [units(N / 3) + 1, units(N / 5) + 7],
                    [units(N / 2) - 3, units(4 * N / 5)],
                );
                rays.push(IndexRay::from_planes(main, lower, upper, positive, Some(s)));
            }
        }
    }

    // 2.5.19: missing by one unit or one tick; touching only an edge or a corner.
    for main in 0..3 {
        for positive in [true, false] {
            for (a, b) in [
                (-ONE, units(h)),
                (-1, units(h)),
                (r, units(h)),
                (units(h), r + ONE),
                (-1, -1),
            ] {
                rays.push(IndexRay::from_planes(main, [a, b], [a, b], positive, None));
            }
            let touches: [([i64; 2], [i64; 2]); 6] = [
                ([0, r / 2], [-r, r / 2]),    // lower edge (main = 0, u = 0): inside
                ([2 * r, r / 2], [r, r / 2]), // upper edge (main = N, u = N): outside
                ([0, 0], [-r, -r]),           // lower corner: inside
                ([2 * r, 2 * r], [r, r]),     // upper corner: outside
                ([r, 0], [2 * r, -r]),        // (0, N, 0): outside
                ([-r, -r], [0, 0]),           // (N, 0, 0): outside
            ];
            for (lower, upper) in touches {
                rays.push(IndexRay::from_planes(main, lower, upper, positive, None));
            }
        }
    }
    // Tiny-magnitude directions.
    for scale in [1e-6, 1e-20, 1e-35, 1e-300] {
        rays.push(float_ray([-3.0, 100.5, 7000.25], [scale, 0.3 * scale, -0.1 * scale]));
        rays.push(float_ray(
            [nf / 2.0 + 0.25, nf / 2.0 - 0.25, 3.5],
            [0.0, -scale, 0.5 * scale],
        ));
    }
    rays
}

/// A random ray for property tests, from a seed: a mix of exact plane rays
/// with arbitrary tick endpoints, plane rays snapped to the lattice of a
/// random depth (one tick off or on), float rays from inside and outside the
/// cube with some zero components, and float rays with small integer
/// directions through lattice points (ties of every kind).
pub fn random_ray(seed: u64, depth: u8) -> IndexRay {
    let mut rng = SplitMix64::new(seed ^ 0x7261_7973);
    let r = ROOT_TICKS;
    let nf = N as f64;
    let d = rng.range(0, depth.min(MAX_DEPTH) as i64) as u32;
    let step = r >> d;
    let positive = rng.chance(0.5);
    let main = rng.range(0, 2) as usize;
    match rng.range(0, 4) {
        0 => {
            let mut p = || rng.range(-r / 4, r + r / 4);
            let (lower, upper) = ([p(), p()], [p(), p()]);
            let start = if rng.chance(0.4) {
                None
            } else {
                Some(rng.range(-r / 8, r + r / 8))
            };
            IndexRay::from_planes(main, lower, upper, positive, start)
        }
        1 => {
            let cells = 1i64 << d;
            let mut p = || rng.range(-1, cells + 1) * step + rng.pick(&[-1, 0, 0, 0, 0, 1]);
            let (lower, upper) = ([p(), p()], [p(), p()]);
            let start = match rng.range(0, 2) {
                0 => None,
                1 => Some(rng.range(0, cells) * step),
                _ => Some(rng.range(0, r)),
            };
            IndexRay::from_planes(main, lower, upper, positive, start)
        }
        2 => {
            let inside = rng.chance(0.5);
            let o = [0; 3].map(|_| {
                if inside {
                    rng.uniform(0.0, nf)
                } else {
                    rng.uniform(-0.5 * nf, 1.5 * nf)
                }
            });
            let mut dir = [0; 3].map(|_| rng.uniform(-1.0, 1.0));
            if rng.chance(0.3) {
                dir[rng.range(0, 2) as usize] = 0.0;
            }
            if rng.chance(0.1) {
                dir[rng.range(0, 2) as usize] = 0.0;
            }
            if dir.iter().all(|&c| c == 0.0) {
                dir[main] = 1.0;
            }
            float_ray(o, dir)
        }
        _ => {
            let e = (N >> d) as f64;
            let cells = 1i64 << d;
            let p = [0; 3].map(|_| rng.range(0, cells) as f64 * e);
            let mut dir = [0; 3].map(|_| rng.range(-2, 2) as f64);
            if dir.iter().all(|&c| c == 0.0) {
                dir[main] = if positive { 1.0 } else { -1.0 };
            }
            let back = rng.pick(&[0.0, 0.0, 1.0, 0.5 * e, nf, 3.0 * nf]);
            let o = [0, 1, 2].map(|a| p[a] - dir[a] * back);
            float_ray(o, dir)
        }
    }
}

/// A random ray aimed at a random leaf of `tree` (uniform over leaves, so
/// mostly the deep ones), from a seed: at a corner, an edge, a face centre,
/// an interior point of the leaf or a point one tick outside it; half of
/// the time an exact plane ray with a slope in sixteenths through a lattice
/// target, otherwise a float ray from a random origin outside or inside the
/// cube (some axis-parallel, some nearly so). Falls back to [`random_ray`]
/// for a tree without leaves.
pub fn aimed_ray(seed: u64, tree: &Tree) -> IndexRay {
    let mut rng = SplitMix64::new(seed ^ 0x6169_6d65);
    let n_leaves = tree.n_leaves();
    if n_leaves == 0 {
        return random_ray(seed, tree.depth());
    }
    let want = rng.range(0, n_leaves as i64 - 1) as u32;
    let mut target_cell = CellBox::ROOT;
    tree.for_each_leaf(|cell, _, leaf| {
        if leaf == want {
            target_cell = cell;
        }
    });
    let lo = target_cell.origin().map(|o| units(o as i64));
    let e = units(target_cell.edge() as i64);
    // Offsets within the cell in eighths of its edge: 0 = corner plane, 4 = middle.
    let pick = |rng: &mut SplitMix64| rng.pick(&[0, 0, 4, 8, 8, 1, 7, 3]);
    let mut p = [0; 3].map(|_| 0i64);
    for (a, c) in p.iter_mut().enumerate() {
        *c = lo[a] + pick(&mut rng) * e / 8;
    }
    if rng.chance(0.2) {
        let a = rng.range(0, 2) as usize;
        p[a] += rng.pick(&[-1, 1]);
    }
    if rng.chance(0.5) {
        // Exact: the line through p with slopes in sixteenths, main axis random.
        let main = rng.range(0, 2) as usize;
        let mut num = [0i64; 2];
        for k in &mut num {
            *k = rng.range(-16, 16);
        }
        let positive = rng.chance(0.5);
        let start = match rng.range(0, 3) {
            0 => Some(p[main]),
            1 => Some(rng.range(0, ROOT_TICKS)),
            _ => None,
        };
        // `through` needs 16 | num * p[main]: round p[main] to 16 ticks.
        p[main] -= p[main].rem_euclid(16);
        return through(main, p, num, 16, positive, start);
    }
    let nf = N as f64;
    let target = p.map(|c| c as f64 / ONE as f64);
    let origin = if rng.chance(0.3) {
        [0; 3].map(|_| rng.uniform(0.0, nf))
    } else {
        [0; 3].map(|_| rng.uniform(-nf, 2.0 * nf))
    };
    let mut dir = [0, 1, 2].map(|a| target[a] - origin[a]);
    match rng.range(0, 9) {
        // An axis-parallel or face-parallel ray through the target.
        0 | 1 => dir[rng.range(0, 2) as usize] = 0.0,
        // Nearly parallel: a component scaled down by up to 10^-6.
        2 => dir[rng.range(0, 2) as usize] *= rng.pick(&[1e-3, 1e-4, 1e-6]),
        _ => {}
    }
    if dir.iter().all(|&c| c == 0.0) {
        dir[0] = 1.0;
    }
    let back = rng.uniform(0.0, 1.2);
    float_ray([0, 1, 2].map(|a| target[a] - dir[a] * back), dir)
}

/// A generic ray from a seed: origin outside the cube at distance about
/// 1.5 N from its centre, aimed at a uniformly random point of the cube.
/// Such rays meet cell edges and corners only by accident, so every sound
/// traversal, float ones included, should agree with the reference on
/// nearly all of them.
pub fn generic_ray(seed: u64) -> IndexRay {
    let mut rng = SplitMix64::new(seed ^ 0x6765_6e65);
    let nf = N as f64;
    let c = nf / 2.0;
    let (mut dir, mut len) = ([0.0; 3], 0.0);
    while !(0.01..=1.0).contains(&len) {
        dir = [0; 3].map(|_| rng.uniform(-1.0, 1.0));
        len = dir.iter().map(|x| x * x).sum::<f64>();
    }
    let len = len.sqrt();
    let o = dir.map(|x| c + 1.5 * nf * x / len);
    let t = [0; 3].map(|_| rng.uniform(0.0, nf));
    float_ray(o, [0, 1, 2].map(|a| t[a] - o[a]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hard_rays_cover_the_list() {
        for depth in [0, 1, 3, 9, MAX_DEPTH] {
            let rays = hard_rays(depth);
            assert!(rays.len() > 500, "{}", rays.len());
            assert!(rays.iter().any(|r| r.misses()));
            assert!(rays.iter().any(|r| r.start().is_none()));
            assert!(rays.iter().any(|r| r.start().is_some()));
        }
    }
}
