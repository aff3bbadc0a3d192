//! Frames with the sub-voxel surface channel: the exact schedule equals full
//! tracing with refinement on (leaf, colour and depth, bit for bit, for any
//! thread count); refinement off equals the same tree without the channel
//! bit for bit; refinement moves depths onto the spheres and turns the
//! voxels' silhouette misses into misses.

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, Form, NormalEncoding, Sphere, SurfaceEncoding, Tree, Union, build,
};
use octree_render::{
    Camera, Coherence, CoherentSchedule, ExactSchedule, FullSchedule, RenderOptions, RenderedFrame, Schedule, Shading,
    render,
};
use octree_trace::Simd;

const BALLS: [([f64; 3], f64); 3] = [([-1.5, 1.0, 0.0], 1.0), ([1.2, 0.7, 0.8], 0.7), ([0.3, 0.5, -1.6], 0.5)];

/// Three balls on a floor slab, with the surface channel.
fn scene() -> (Tree, Camera) {
    let mut members: Vec<Box<dyn octree_core::Solid + Send>> = vec![Box::new(BoxSolid {
        aabb: Aabb::new([-4.0, -0.5, -4.0], [4.0, 0.0, 4.0]),
        colour: [180, 180, 170],
    })];
    for (c, r) in BALLS {
        members.push(Box::new(Sphere {
            centre: c,
            radius: r,
            colour: [90, 120, 200],
        }));
    }
    let opts = BuildOptions {
        depth: 8,
        form: Form::Shell,
        channels: ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            surface: Some(SurfaceEncoding::Plane8),
            ..ChannelSpec::default()
        },
        threads: 2,
        ..Default::default()
    };
    let tree = build(&Union::new(members).expect("members"), &opts, &|_| {}).expect("builds");
    let cam = Camera::new([3.0, 3.5, 7.0], [0.0, 0.3, 0.0], [0.0, 1.0, 0.0], 40.0, 121, 91).expect("camera");
    (tree, cam)
}

fn frame(tree: &Tree, cam: &Camera, s: &dyn Schedule, threads: usize, surface: bool) -> RenderedFrame {
    frame_on(tree, cam, s, threads, surface, None)
}

/// [`frame`] on the packet kernel's path `simd` (`None`: the process's).
fn frame_on(
    tree: &Tree,
    cam: &Camera,
    s: &dyn Schedule,
    threads: usize,
    surface: bool,
    simd: Option<Simd>,
) -> RenderedFrame {
    let o = RenderOptions {
        threads,
        want_depth: true,
        want_ids: true,
        surface,
        simd,
    };
    render(tree, cam, &Shading::default(), s, &o).expect("renders")
}

#[test]
fn exact_schedule_equals_full_tracing_with_refinement() {
    let (tree, cam) = scene();
    let full = frame(&tree, &cam, &FullSchedule, 2, true);
    for (spacing, threads) in [(4, 1), (8, 2), (8, 3)] {
        // The resumed form (scalar path) and the packets (the process's).
        for simd in [Some(Simd::Scalar), None] {
            let exact = frame_on(&tree, &cam, &ExactSchedule::new(spacing), threads, true, simd);
            assert_eq!(full.ids, exact.ids, "exact-{spacing} {simd:?}: leaves differ");
            assert_eq!(full.rgb, exact.rgb, "exact-{spacing} {simd:?}: image differs");
            assert_eq!(full.depth, exact.depth, "exact-{spacing} {simd:?}: depths differ");
            if simd.is_some() {
                assert!(exact.stats.fork_restarts > 0);
            }
        }
    }
    // The paper's schedules refine too: most of their pixels agree.
    for kind in [Coherence::Linear, Coherence::Area] {
        let f = frame(&tree, &cam, &CoherentSchedule::new(kind, 4, 0), 2, true);
        let cmp = octree_render::compare(&full, &f).expect("same size");
        assert!(
            cmp.leaf_mismatches.unwrap() < (cam.width() * cam.height() / 50) as u64,
            "{kind:?}: {cmp:?}"
        );
    }
}

#[test]
fn refinement_off_is_the_tree_without_the_channel() {
    let (tree, cam) = scene();
    let mut plain = tree.clone();
    plain.set_surface(None).unwrap();
    for s in [
        &FullSchedule as &dyn Schedule,
        &ExactSchedule::new(8),
        &CoherentSchedule::new(Coherence::Area, 4, 0),
    ] {
        let off = frame(&tree, &cam, s, 2, false);
        let without = frame(&plain, &cam, s, 2, true);
        assert_eq!(off.rgb, without.rgb, "{}", s.name());
        assert_eq!(off.ids, without.ids);
        assert_eq!(off.depth, without.depth);
    }
}

#[test]
fn refinement_puts_depths_on_the_spheres() {
    let (tree, cam) = scene();
    let on = frame(&tree, &cam, &FullSchedule, 2, true);
    let off = frame(&tree, &cam, &FullSchedule, 2, false);
    let voxel = 8.0 * 1.03 / 256.0; // the scene box edge over 2^8, about
    let (mut err_on, mut err_off) = (Vec::new(), Vec::new());
    let mut silhouette = (0, 0);
    for py in 0..cam.height() {
        for px in 0..cam.width() {
            let r = cam.ray(px, py);
            let (o, d) = (r.origin(), r.dir());
            // The exact first hit on the balls (the floor hides nothing).
            let t = BALLS
                .iter()
                .filter_map(|&(c, rad)| {
                    let oc = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
                    let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
                    let disc = b * b - (oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - rad * rad);
                    (disc >= 0.0).then(|| -b - disc.sqrt())
                })
                .fold(f64::INFINITY, f64::min);
            let i = (py * cam.width() + px) as usize;
            let (a, b) = (
                on.depth.as_ref().unwrap()[i] as f64,
                off.depth.as_ref().unwrap()[i] as f64,
            );
            let on_ball = |leaf: u32| leaf != octree_render::MISS;
            if t.is_finite() {
                // Hits on a ball (in front of the floor).
                if (a - t).abs() < 0.5 && (b - t).abs() < 0.5 {
                    err_on.push((a - t).abs() / voxel);
                    err_off.push((b - t).abs() / voxel);
                }
            } else {
                // The ray passes the balls: does it still hit something
                // nearer than the floor behind? Count hits well in front of
                // whatever the ray meets next as silhouette errors.
                let fl = if d[1] < 0.0 { -o[1] / d[1] } else { f64::INFINITY };
                silhouette.0 += (on_ball(on.ids.as_ref().unwrap()[i]) && a < fl - 0.5) as u32;
                silhouette.1 += (on_ball(off.ids.as_ref().unwrap()[i]) && b < fl - 0.5) as u32;
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(err_on.len() > 800, "{} ball pixels", err_on.len());
    let (m_on, m_off) = (mean(&err_on), mean(&err_off));
    assert!(m_off > 0.3, "voxel hits are off by a fraction of a voxel: {m_off}");
    assert!(
        m_on < 0.03,
        "refined hits lie on the spheres: {m_on} voxels (voxels {m_off})"
    );
    eprintln!("mean depth error {m_on:.4} voxels refined, {m_off:.3} voxel hits; silhouette hits {silhouette:?}");
    assert!(silhouette.1 > silhouette.0, "silhouettes: {silhouette:?}");
}
