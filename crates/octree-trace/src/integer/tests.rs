//! Unit tests of the traversal's arithmetic (the exactness suites are in
//! `tests/`).

use octree_core::{CellBox, NodeKind};

use super::seg::{Seg, child_seg, parent_seg};
use super::setup::{RANK_MIN, Setup, TRI, rank, tri, tri_categories};
use super::{E, trace};
use crate::{IndexRay, Stats};

#[test]
fn parent_seg_inverts_child_seg() {
    let mut x = 0x1234_5678_9abc_def1u64;
    let mut next = |span: i64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % (2 * span as u64 + 1)) as i64 - span
    };
    for _ in 0..100_000 {
        let s = Seg {
            a: [next(3 * E), next(3 * E)],
            b: [next(3 * E), next(3 * E)],
        };
        for h in 0..8u8 {
            let p = parent_seg(&child_seg(&s, h), h);
            assert_eq!((p.a, p.b), (s.a, s.b), "h = {h}");
        }
    }
}

fn rng(s: &mut u64) -> u64 {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The categories the projection tables are built with equal the table
/// crate's, on and around every plane of the range and between.
#[test]
fn rank_gives_the_category() {
    let mut seed = 3u64;
    let mut xs = Vec::new();
    for p in -6..=8i64 {
        for d in -2..=2 {
            xs.push(p * E + d);
        }
    }
    for _ in 0..100_000 {
        xs.push((rng(&mut seed) % (14 * E as u64)) as i64 - 6 * E);
    }
    xs.retain(|x| (-6 * E..=8 * E).contains(x));
    for &x in &xs {
        let c = (rank(x) + 1).clamp(0, 6);
        assert_eq!(c, octree_tables::category(x, E) as i64, "x = {x}");
        assert!(rank(x) >= RANK_MIN);
    }
    // Every triple `state_fast` forms, (2A, A + B, 2B) with A, B in
    // [-3E, 4E] and 0 <= B - A <= 3E, indexes the table, with the three
    // categories.
    for _ in 0..200_000 {
        let a = xs[rng(&mut seed) as usize % xs.len()] / 2 + (rng(&mut seed) % 3) as i64 - 1;
        let d = match rng(&mut seed) % 4 {
            0 => (rng(&mut seed) % 7) as i64 * E / 2,
            _ => (rng(&mut seed) % (3 * E as u64 + 1)) as i64,
        };
        let a = a.clamp(-3 * E, 4 * E);
        let b = (a + d).min(4 * E);
        let (x0, xm, x1) = (2 * a, a + b, 2 * b);
        let i = tri(x0, xm, x1);
        assert!(i < TRI, "{x0} {xm} {x1}");
        let cat = |x: i64| octree_tables::category(x, E) as usize;
        assert_eq!(tri_categories(i), (cat(x0), cat(xm), cat(x1)), "{x0} {xm} {x1}");
    }
}

/// The packet kernel's split projection tables give `tab_u`'s and
/// `tab_v`'s candidates on every segment `state_fast` meets, in every
/// set-up: `A`, `B` on a lattice of `E / 8` (every plane, gap and midpoint
/// case) in `[-3E, 4E]` with `0 <= B - A <= 3E`, and random ones.
#[test]
fn split_tables_equal_the_projection_tables() {
    let cat = |x: i64| octree_tables::category(x, E) as usize;
    let mut pairs = Vec::new();
    for i in -24..=32i64 {
        for d in 0..=24i64 {
            let (a, b) = (i * E / 8, (i + d) * E / 8);
            if b <= 4 * E {
                pairs.push((a, b));
            }
        }
    }
    let mut seed = 11u64;
    for _ in 0..50_000 {
        let a = (rng(&mut seed) % (7 * E as u64)) as i64 - 3 * E;
        let b = (a + (rng(&mut seed) % (3 * E as u64 + 1)) as i64).min(4 * E);
        pairs.push((a, b));
    }
    for id in 0..24 {
        let s = Setup::by_id(id);
        for &(a, b) in &pairs {
            let (x0, xm, x1) = (2 * a, a + b, 2 * b);
            let (c0, cm, c1) = (cat(x0), cat(xm), cat(x1));
            let i = tri(x0, xm, x1);
            assert_eq!(
                s.split_u[0][7 * c0 + cm] | s.split_u[1][7 * cm + c1],
                s.tab_u[i],
                "set-up {id}, u: {x0} {xm} {x1}"
            );
            assert_eq!(
                s.split_v[0][7 * c0 + cm] | s.split_v[1][7 * cm + c1],
                s.tab_v[i],
                "set-up {id}, v: {x0} {xm} {x1}"
            );
        }
    }
}

/// The projection fast path equals the direct per-child test on random
/// and lattice-aligned segments, for every main axis and mirroring.
#[test]
fn fast_state_equals_direct() {
    let mut seed = 7u64;
    let picks = [
        -E,
        -E / 2,
        -1,
        0,
        1,
        E / 4,
        E / 2 - 1,
        E / 2,
        E / 2 + 1,
        E - 1,
        E,
        E + 1,
        3 * E / 2,
        2 * E,
    ];
    let mut n = 0;
    for main in 0..3 {
        for positive in [true, false] {
            for _ in 0..20000 {
                let mut pick = || {
                    let r = rng(&mut seed);
                    if r.is_multiple_of(3) {
                        picks[(r >> 8) as usize % picks.len()]
                    } else {
                        ((r >> 8) % (3 * E as u64)) as i64 - E
                    }
                };
                let lower = [pick(), pick()];
                let mut upper = [pick(), pick()];
                for k in 0..2 {
                    // Keep the main direction the largest.
                    upper[k] = upper[k].clamp(lower[k] - E, lower[k] + E);
                }
                let ray = IndexRay::from_planes(main, lower, upper, positive, None);
                if ray.misses() {
                    continue;
                }
                let setup = Setup::new(&ray);
                let seg = setup.root_seg(&ray);
                let direct = setup.state_direct(&seg);
                assert_eq!(setup.state(&seg), direct, "ray {ray:?}");
                if direct != 0 {
                    n += 1;
                    // Two levels down, through every crossed child.
                    for c in 0..8u8 {
                        if direct & (1 << c) != 0 {
                            let cs = setup.child_seg_clip(&seg, c);
                            let st = setup.state_direct(&cs);
                            assert_eq!(setup.state(&cs), st, "child {c} of {ray:?}");
                            assert_ne!(st, 0, "a crossed child has crossed children");
                            for g in 0..8u8 {
                                if st & (1 << g) != 0 {
                                    let gs = setup.child_seg_clip(&cs, g);
                                    assert_eq!(
                                        setup.state(&gs),
                                        setup.state_direct(&gs),
                                        "grandchild {c}/{g} of {ray:?}"
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(n > 10000, "only {n} rays met the cube");
}

/// `Hit::t` follows the fixed-point line the traversal is exact for,
/// not the float origin and direction it was rounded from: on a ray
/// whose `y` barely changes, half a tick of rounding moves the `y` slab's
/// entry by 0.03 units along the ray (a case the property tests found).
#[cfg(feature = "reference")]
#[test]
fn entry_t_follows_the_fixed_point_line() {
    use octree_core::Form;
    let cell = CellBox::from_cell([9306, 7679, 4850], 14).unwrap();
    let tree = crate::testing::tree_from_leaves(14, Form::Shell, &[(cell, NodeKind::BoundaryVoxel)]);
    let ray = IndexRay::from_float(
        [9306.875, 7682.811086657149, 7486.799551969949],
        [0.0, -11.98510436288052, -11240.430215792068],
    )
    .unwrap();
    let want = crate::reference::trace(&tree, &ray).expect("the reference hits the voxel");
    let got = trace(&tree, &ray, &mut Stats::default()).expect("the traversal hits the voxel");
    assert_eq!(got.cell, want.cell);
    assert!(
        crate::testing::t_close(&ray, got.t, want.t),
        "t {} want {}",
        got.t,
        want.t
    );
}

#[test]
fn setup_ids_index_the_table() {
    for id in 0..24 {
        let s = Setup::by_id(id);
        assert_eq!(s.id as usize, id);
        assert_eq!(s.axes[2], id / 8, "main axis of set-up {id}");
        let bits = s.mirror[0] as usize | (s.mirror[1] as usize) << 1 | (s.mirror[2] as usize) << 2;
        assert_eq!(bits, id % 8, "mirroring of set-up {id}");
    }
}
