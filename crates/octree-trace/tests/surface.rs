//! The sub-voxel surface test (`octree_trace::surface`) on built spheres,
//! whose exact surface is known: refined hits stay inside their cells and
//! lie on the sphere within the planes' recorded fitting error; rays that
//! pass the sphere clear of that error miss, however many voxels they clip;
//! a leaf whose plane the ray misses is passed for the leaf behind it; and
//! a tree without the channel traces as before.

use octree_core::{
    BuildOptions, ChannelSpec, Form, NodeKind, NormalEncoding, Normals, Sphere, SurfaceEncoding, SurfaceFit, Surfaces,
    Tree, build,
};
use octree_trace::surface::Refine;
use octree_trace::testing::{SplitMix64, tree_from_leaves};
use octree_trace::{IndexRay, Query, Stats, Stop, WorldRay, trace};

/// The first hit on the surface planes: the surface query from the root.
fn trace_surface(tree: &octree_core::Tree, ray: &IndexRay, stats: &mut Stats) -> Option<octree_trace::Hit> {
    Query::new().surface(true).run(tree, ray, stats)
}

const BALL: Sphere = Sphere {
    centre: [0.05, -0.02, 0.01],
    radius: 0.8,
    colour: [200; 3],
};

fn ball_tree(depth: u8, normal: NormalEncoding) -> Tree {
    let opts = BuildOptions {
        depth,
        form: Form::Shell,
        channels: ChannelSpec {
            normal: Some(normal),
            surface: Some(SurfaceEncoding::Plane8),
            ..ChannelSpec::default()
        },
        frame: Some(octree_core::Frame::fit(&octree_core::Aabb::new([-1.0; 3], [1.0; 3]), 0.0).unwrap()),
        ..BuildOptions::default()
    };
    build(&BALL, &opts, &|_| {}).unwrap()
}

/// Exact first hit of a world ray with the ball, and its closest approach
/// to the centre.
fn exact(o: [f64; 3], d: [f64; 3]) -> (Option<f64>, f64) {
    let c = BALL.centre;
    let oc = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
    let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    let cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2];
    let closest = (cc - b * b).max(0.0).sqrt();
    let disc = b * b - (cc - BALL.radius * BALL.radius);
    let t = (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|t| *t >= 0.0);
    (t, closest)
}

/// Unit world rays from a sphere of radius 2.5 towards points near the ball.
fn rays(seed: u64, n: usize) -> Vec<WorldRay> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let mut dir = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let l = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt().max(1e-9);
            dir = dir.map(|c| c / l);
            let eye = dir.map(|c| 2.5 * c);
            let aim = [0, 1, 2].map(|a| BALL.centre[a] + rng.uniform(-0.85, 0.85));
            let d = [0, 1, 2].map(|a| aim[a] - eye[a]);
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            WorldRay::new(eye, d.map(|c| c / l)).unwrap()
        })
        .collect()
}

#[test]
fn refined_hits_lie_in_their_cells_and_on_the_sphere() {
    for (depth, enc) in [
        (6u8, NormalEncoding::Oct32),
        (8, NormalEncoding::Oct16),
        (7, NormalEncoding::F32x3),
    ] {
        let tree = ball_tree(depth, enc);
        let f = *tree.frame();
        let fit = tree.channels().surface.as_ref().unwrap().fit;
        // Corner cells (no line meets their sliver) record a line spacing.
        assert!(
            fit.planes > 1000 && fit.mean < 0.01 && fit.max < 0.07,
            "depth {depth}: {fit:?}"
        );
        let voxel = (1u32 << (14 - depth)) as f64 / f.scale();
        let (mut plain_err, mut refined_err) = (Vec::new(), Vec::new());
        for w in rays(depth as u64, 3000) {
            let r = w.to_index(&f).unwrap();
            let mut st = Stats::default();
            let (want, closest) = exact(w.origin(), w.dir());
            let plain = trace(&tree, &r, &mut st);
            let got = trace_surface(&tree, &r, &mut st);
            let Some(h) = got else {
                // A miss is right only for a ray that passes the ball (or
                // grazes it within the fitting error).
                assert!(
                    want.is_none() || (closest - BALL.radius).abs() < 2.0 * voxel,
                    "depth {depth}: refined miss of a ray that hits"
                );
                continue;
            };
            // Inside the hit cell (integer frame, a hair of float slack).
            let p = [0, 1, 2].map(|a| r.origin()[a] + h.t * r.dir()[a]);
            let (lo, e) = (h.cell.origin(), h.cell.edge() as f64);
            for a in 0..3 {
                assert!(
                    p[a] >= lo[a] as f64 - 1e-6 * e && p[a] <= lo[a] as f64 + e * (1.0 + 1e-6),
                    "depth {depth}: {p:?} outside {:?}",
                    h.cell
                );
            }
            let plain = plain.expect("a refined hit is a hit of the plain walk or behind it");
            assert!(h.t >= plain.t - 1e-9, "refinement moves hits forward only");
            if let Some(t) = want {
                plain_err.push((plain.t - t).abs() / voxel);
                refined_err.push((h.t - t).abs() / voxel);
            }
        }
        assert!(plain_err.len() > 1000, "depth {depth}: {} hits", plain_err.len());
        let pct = |v: &mut Vec<f64>, p: f64| {
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * p) as usize]
        };
        // Along the ray: the voxel entry is off by up to a voxel diagonal
        // (more for grazing rays); the plane by its fit, magnified where
        // the ray grazes.
        let (p50, p99) = (pct(&mut plain_err, 0.5), pct(&mut plain_err, 0.99));
        let (r50, r99) = (pct(&mut refined_err, 0.5), pct(&mut refined_err, 0.99));
        eprintln!("depth {depth}: plain p50 {p50:.3} p99 {p99:.3}, refined p50 {r50:.4} p99 {r99:.4} voxels");
        assert!(p50 > 0.2 && p99 > 1.0, "depth {depth}: plain p50 {p50} p99 {p99}");
        assert!(r50 < 0.02 && r99 < 0.2, "depth {depth}: refined p50 {r50} p99 {r99}");
    }
}

#[test]
fn rays_that_pass_the_sphere_miss_the_refined_surface() {
    let depth = 8;
    let tree = ball_tree(depth, NormalEncoding::Oct16);
    let f = *tree.frame();
    let voxel = (1u32 << (14 - depth)) as f64 / f.scale();
    let fit = tree.channels().surface.as_ref().unwrap().fit;
    let (mut clipped, mut passed) = (0, 0);
    for w in rays(99, 20000) {
        let (want, closest) = exact(w.origin(), w.dir());
        // Clear of the ball by more than the fit (plus the normal's tilt
        // across a cell): no plane reaches the ray.
        if want.is_some() || closest < BALL.radius + (2.0 * fit.max as f64 + 0.02) * voxel {
            continue;
        }
        let r = w.to_index(&f).unwrap();
        let mut st = Stats::default();
        if trace(&tree, &r, &mut st).is_some() {
            clipped += 1;
            if let Some(h) = trace_surface(&tree, &r, &mut st) {
                let ch = tree.channels();
                let i = h.leaf as usize;
                let p = [0, 1, 2].map(|a| w.origin()[a] + h.t * w.dir()[a]);
                let dc = ((p[0] - BALL.centre[0]).powi(2)
                    + (p[1] - BALL.centre[1]).powi(2)
                    + (p[2] - BALL.centre[2]).powi(2))
                .sqrt();
                let cb = f.cell_to_world(&h.cell);
                let cc = [0, 1, 2].map(|a| (cb.min[a] + cb.max[a]) / 2.0);
                let nt = [0, 1, 2].map(|a| cc[a] - BALL.centre[a]);
                panic!(
                    "ray {closest} from the centre hits at distance {dc}: code {} normal {:?} true {:?} offset {:?}, t {}",
                    ch.surface.as_ref().unwrap().offsets[i],
                    ch.normal.as_ref().unwrap().get(i),
                    nt,
                    ch.surface.as_ref().unwrap().offset(i),
                    h.t
                );
            }
            passed += 1;
        }
    }
    // The silhouette the voxels get wrong: each of these rays clips a voxel.
    assert!(clipped > 50, "only {clipped} rays clip a voxel outside the ball");
    assert_eq!(passed, clipped);
}

#[test]
fn a_missed_plane_passes_to_the_leaf_behind() {
    // Two voxels in a row along +x at depth 4; a ray along x through both.
    let depth = 4;
    let at = |x: u32| octree_core::CellBox::from_cell([x, 5, 5], depth).unwrap();
    let leaves = [(at(3), NodeKind::BoundaryVoxel), (at(6), NodeKind::BoundaryVoxel)];
    let mut tree = tree_from_leaves(depth, Form::Shell, &leaves);
    let n = tree.n_leaves() as usize;
    assert_eq!(n, 2);
    // Both planes face -x; the first lies beyond its cell's far face along
    // the normal's back side... offset +0.6 edges along -x puts it outside
    // the cell on the -x side: the ray, entering at -x, starts behind it?
    // Instead: normal +y with offset 0.45 edges: the plane y = centre + 0.45 e,
    // and the ray runs at y = centre + 0.47 e in front of it (outside) in the
    // first cell; the second cell's plane has normal -x, offset 0: hit at
    // its centre.
    let e = (1u32 << (14 - depth)) as f64;
    let normals = Normals::encode(NormalEncoding::F32x3, &[[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]);
    let frame = *tree.frame();
    tree = Tree::from_bfs(
        Form::Shell,
        depth,
        frame,
        tree.root(),
        &tree.masks(),
        octree_core::Channels {
            normal: Some(normals),
            ..Default::default()
        },
    )
    .unwrap();
    // Leaf order: breadth-first, which here is x order.
    let code = |o: f64| octree_core::surface::encode_offset(o);
    tree.set_surface(Some(Surfaces {
        offsets: vec![code(0.45), code(0.0)],
        fit: SurfaceFit::default(),
    }))
    .unwrap();
    let y = 5.0 * e + 0.5 * e + 0.47 * e;
    let z = 5.5 * e;
    let ray = IndexRay::from_float([1.0, y, z], [1.0, 0.0, 0.0]).unwrap();
    let mut st = Stats::default();
    let plain = trace(&tree, &ray, &mut st).unwrap();
    assert_eq!(plain.cell, at(3));
    let mut r = Refine::new(&tree, &ray).unwrap();
    let h = Query::new()
        .stop(Stop::Filter(&mut r))
        .run(&tree, &ray, &mut st)
        .map(|h| r.apply(h))
        .unwrap();
    assert_eq!(h.cell, at(6), "the first leaf's plane is missed");
    assert_eq!(r.rejected(), 1);
    let step = 2.0 * octree_core::surface::OFFSET_RANGE / 254.0;
    assert!(
        (h.t - (6.5 * e - 1.0)).abs() <= step * e,
        "t {} at the second plane",
        h.t
    );
    // Below the first plane (y = centre + 0.40 e) the first leaf is hit at
    // the plane... the ray runs parallel to it inside the solid side: the
    // entry is the hit.
    let ray2 = IndexRay::from_float([1.0, 5.9 * e, z], [1.0, 0.0, 0.0]).unwrap();
    let h2 = trace_surface(&tree, &ray2, &mut st).unwrap();
    assert_eq!(h2.cell, at(3));
    assert!((h2.t - (3.0 * e - 1.0)).abs() < 1e-6, "t {}", h2.t);
    // Without the channel: the plain trace.
    tree.set_surface(None).unwrap();
    assert_eq!(trace_surface(&tree, &ray, &mut st), Some(plain));
}

/// The surface query in packets (`trace_packet` with `surface`) on every
/// SIMD path this CPU has: each ray's hit (leaf, cell and refined `t`) and
/// counters are its single surface query's, rays in front of the ball,
/// grazing it and missing it mixed in one call (more than one run of the
/// kernel's surface tests), and the same call on a tree without the channel
/// is the plain trace's.
#[test]
fn surface_packets_equal_the_single_surface_query() {
    let mut tree = ball_tree(7, NormalEncoding::Oct16);
    let rays: Vec<IndexRay> = rays(4242, 1500)
        .iter()
        .map(|w| w.to_index(tree.frame()).unwrap())
        .collect();
    let mut refined = 0;
    for on_planes in [true, false] {
        if !on_planes {
            tree.set_surface(None).unwrap();
        }
        for path in octree_trace::testing::simd_paths() {
            let mut hits = vec![None; rays.len()];
            let mut stats = vec![Stats::default(); rays.len()];
            octree_trace::trace_packet(path, &tree, &rays, true, &mut hits, &mut stats);
            for (i, r) in rays.iter().enumerate() {
                let mut s = Stats::default();
                let want = trace_surface(&tree, r, &mut s);
                assert_eq!(hits[i], want, "{} ray {i} planes {on_planes}", path.name());
                assert_eq!(stats[i], s, "{} ray {i}: counters", path.name());
                if on_planes {
                    let plain = trace(&tree, r, &mut Stats::default());
                    refined += (want.map(|h| h.t) != plain.map(|h| h.t)) as usize;
                } else {
                    assert_eq!(want, trace(&tree, r, &mut Stats::default()));
                }
            }
        }
    }
    assert!(refined > 500, "only {refined} hits refined");
}
