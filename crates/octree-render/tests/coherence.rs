//! Coherence schedules against full tracing: the exact schedule equals full
//! tracing leaf for leaf and bit for bit; the paper's schedules are measured
//! (their mismatches are counted independently, from the two frames' hit
//! leaves), including the thin pole of HARD-CASES 23; colour coherence with
//! tolerance 0 is full tracing; frames do not depend on the thread count.

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Sphere, Tree, Union, build,
};
use octree_render::{
    Camera, Coherence, CoherentSchedule, ExactSchedule, FullSchedule, RenderOptions, RenderedFrame, Schedule, Shading,
    render,
};
use octree_trace::Simd;
use proptest::prelude::*;

fn channels() -> ChannelSpec {
    ChannelSpec {
        normal: Some(NormalEncoding::Oct16),
        colour: Some(ColourEncoding::Rgb8),
        diffuse: false,
        surface: None,
    }
}

fn opts(depth: u8) -> BuildOptions {
    BuildOptions {
        depth,
        form: Form::Shell,
        channels: channels(),
        threads: 2,
        ..Default::default()
    }
}

/// A wall with a thin pole in front of it (HARD-CASES 23), seen head-on.
fn pole_scene() -> (Tree, Camera) {
    let wall = BoxSolid {
        aabb: Aabb::new([-10.0, -10.0, 0.0], [10.0, 10.0, 1.0]),
        colour: [200, 200, 200],
    };
    // Pixel columns are about 0.22 apart at the pole's distance, and column
    // 48 is a reference (tiles start at 0, references every 4): the pole
    // covers columns 49 and 50 only, between references 48 and 52.
    let pole = BoxSolid {
        aabb: Aabb::new([0.25, -10.0, 4.0], [0.62, 10.0, 4.3]),
        colour: [200, 40, 40],
    };
    let tree = build(
        &Union::new(vec![Box::new(wall), Box::new(pole)]).expect("members"),
        &opts(9),
        &|_| {},
    )
    .expect("builds");
    let cam = Camera::new([0.0, 0.0, 30.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 30.0, 96, 64).expect("camera");
    (tree, cam)
}

/// A few spheres and a box on a floor.
fn spheres_scene() -> (Tree, Camera) {
    let mut members: Vec<Box<dyn octree_core::Solid + Send>> = Vec::new();
    members.push(Box::new(BoxSolid {
        aabb: Aabb::new([-4.0, -0.5, -4.0], [4.0, 0.0, 4.0]),
        colour: [180, 180, 170],
    }));
    for (i, (x, z, r)) in [(-1.5, 0.0, 1.0), (1.2, 0.8, 0.7), (0.3, -1.6, 0.5), (2.4, -1.0, 0.3)]
        .iter()
        .enumerate()
    {
        members.push(Box::new(Sphere {
            centre: [*x, *r, *z],
            radius: *r,
            colour: [60 + 40 * i as u8, 90, 200],
        }));
    }
    members.push(Box::new(BoxSolid {
        aabb: Aabb::new([-0.6, 0.0, 1.4], [0.4, 1.0, 2.4]),
        colour: [220, 160, 60],
    }));
    let tree = build(&Union::new(members).expect("members"), &opts(9), &|_| {}).expect("builds");
    let cam = Camera::new([3.0, 3.5, 7.0], [0.0, 0.3, 0.0], [0.0, 1.0, 0.0], 40.0, 101, 77).expect("camera");
    (tree, cam)
}

fn frame(tree: &Tree, cam: &Camera, s: &dyn Schedule, threads: usize) -> RenderedFrame {
    frame_on(tree, cam, s, threads, None)
}

/// [`frame`] on the packet kernel's path `simd` (`None`: the process's).
fn frame_on(tree: &Tree, cam: &Camera, s: &dyn Schedule, threads: usize, simd: Option<Simd>) -> RenderedFrame {
    let o = RenderOptions {
        threads,
        want_depth: true,
        want_ids: true,
        surface: false,
        simd,
    };
    render(tree, cam, &Shading::default(), s, &o).expect("renders")
}

/// The exact schedule's two forms: each pixel's ray resumed after its
/// block's certificate (the scalar path), and the blocks the cones do not
/// prove empty traced in packets (the process's path, where it has SIMD).
const EXACT_PATHS: [Option<Simd>; 2] = [Some(Simd::Scalar), None];

/// Pixels whose hit leaf differs, counted straight from the id buffers.
fn leaf_mismatches(a: &RenderedFrame, b: &RenderedFrame) -> usize {
    let (ia, ib) = (a.ids.as_ref().expect("ids"), b.ids.as_ref().expect("ids"));
    ia.iter().zip(ib).filter(|(x, y)| x != y).count()
}

#[test]
fn exact_schedule_equals_full_tracing() {
    for (tree, cam) in [pole_scene(), spheres_scene()] {
        let full = frame(&tree, &cam, &FullSchedule, 2);
        for spacing in [2, 4, 8] {
            for simd in EXACT_PATHS {
                let exact = frame_on(&tree, &cam, &ExactSchedule::new(spacing), 2, simd);
                assert_eq!(
                    leaf_mismatches(&full, &exact),
                    0,
                    "exact-{spacing} {simd:?}: leaves differ"
                );
                assert_eq!(full.rgb, exact.rgb, "exact-{spacing} {simd:?}: image differs");
                if simd == Some(Simd::Scalar) {
                    assert!(
                        exact.stats.fork_restarts > 0,
                        "exact-{spacing} restarted nothing: {:?}",
                        exact.stats
                    );
                }
            }
        }
    }
}

/// Solids whose boundary voxels lie on the faces of the root cube (the
/// frame is fitted to them), seen from outside at steep and grazing angles:
/// where a block's certificate ends before the cube, the exact schedule
/// resumes each ray just inside its entry face (`resume_near_entry`), not
/// from the root; it still equals full tracing leaf for leaf.
#[test]
fn exact_schedule_at_the_cube_faces_equals_full_tracing() {
    let slab = BoxSolid {
        aabb: Aabb::new([-1.0, -1.0, -1.0], [1.0, 1.0, 0.2]),
        colour: [200, 200, 200],
    };
    let post = BoxSolid {
        aabb: Aabb::new([0.7, -1.0, 0.2], [1.0, -0.4, 1.0]),
        colour: [200, 40, 40],
    };
    let ball = Sphere {
        centre: [-0.5, 0.3, 0.55],
        radius: 0.45,
        colour: [40, 200, 40],
    };
    let tree = build(
        &Union::new(vec![Box::new(slab), Box::new(post), Box::new(ball)]).expect("members"),
        &opts(7),
        &|_| {},
    )
    .expect("builds");
    let mut resumed_at_entry = 0;
    for (eye, target) in [
        ([4.0, 0.3, 0.5], [0.0, 0.0, 0.0]),
        ([3.0, -2.5, 1.8], [0.0, 0.0, 0.0]),
        // Grazing: nearly in the planes of the faces.
        ([6.0, 1.003, 0.21], [-1.0, 0.98, 0.19]),
        ([1.0005, -5.0, 0.0], [0.999, 1.0, 0.1]),
        ([0.2, 0.1, 5.0], [0.0, 0.0, 0.2]),
        ([-3.0, 3.0, -2.0], [0.3, -0.2, 0.1]),
    ] {
        let cam = Camera::new(eye, target, [0.0, 0.0, 1.0], 50.0, 97, 71).expect("camera");
        let full = frame(&tree, &cam, &FullSchedule, 1);
        for (spacing, simd) in [2, 8, 16].into_iter().flat_map(|s| EXACT_PATHS.map(|p| (s, p))) {
            let exact = frame_on(&tree, &cam, &ExactSchedule::new(spacing), 1, simd);
            assert_eq!(
                leaf_mismatches(&full, &exact),
                0,
                "{eye:?} exact-{spacing}: leaves differ"
            );
            assert_eq!(full.rgb, exact.rgb, "{eye:?} exact-{spacing}: image differs");
            assert_eq!(full.depth, exact.depth, "{eye:?} exact-{spacing}: depths differ");
            if simd != Some(Simd::Scalar) {
                continue;
            }
            // Resuming, rays traced from the root are (nearly) only those
            // that miss the cube: a hit is resumed, from a certificate or
            // the entry.
            let st = &exact.stats;
            let misses = st.root_traces + st.fork_restarts - st.hits;
            assert!(
                st.root_traces <= misses + st.hits / 50,
                "{eye:?} exact-{spacing}: {} rays from the root, {} resumed, {} hits",
                st.root_traces,
                st.fork_restarts,
                st.hits
            );
            resumed_at_entry += st.fork_restarts;
        }
    }
    assert!(resumed_at_entry > 0);
}

#[test]
fn thin_pole_fools_the_papers_schedules_and_is_counted() {
    let (tree, cam) = pole_scene();
    let full = frame(&tree, &cam, &FullSchedule, 1);
    // The pole is red, the wall grey.
    let pole_pixels = full.rgb.chunks(3).filter(|p| p[0] as u16 > p[1] as u16 + 40).count();
    assert!(pole_pixels > 0, "full tracing sees the pole");
    for kind in [Coherence::Linear, Coherence::Area] {
        let f = frame(&tree, &cam, &CoherentSchedule::new(kind, 4, 0), 1);
        let n = leaf_mismatches(&full, &f);
        // The comparison reports exactly the independent count.
        let cmp = octree_render::compare(&full, &f).expect("same size");
        assert_eq!(cmp.leaf_mismatches, Some(n as u64), "{kind:?}");
        assert!(
            n > 0,
            "{kind:?}: the pole between references should be missed somewhere"
        );
    }
}

#[test]
fn zero_colour_tolerance_is_no_colour_coherence() {
    let (tree, cam) = spheres_scene();
    for kind in [Coherence::Linear, Coherence::Area] {
        let a = frame(&tree, &cam, &CoherentSchedule::new(kind, 4, 0), 2);
        assert_eq!(a.stats.interpolated, 0, "{kind:?}");
    }
    let exact = frame(&tree, &cam, &ExactSchedule::new(4), 2);
    let full = frame(&tree, &cam, &FullSchedule, 2);
    assert_eq!(exact.rgb, full.rgb);
    let coloured = frame(&tree, &cam, &CoherentSchedule::new(Coherence::Area, 4, 8), 2);
    assert!(coloured.stats.interpolated > 0, "tolerance 8 interpolates something");
}

#[test]
fn coherent_frames_do_not_depend_on_threads_or_odd_sizes() {
    let (tree, cam) = spheres_scene();
    let schedules: [Box<dyn Schedule>; 3] = [
        Box::new(CoherentSchedule::new(Coherence::Linear, 4, 6)),
        Box::new(CoherentSchedule::new(Coherence::Area, 4, 6)),
        Box::new(ExactSchedule::new(4)),
    ];
    for s in &schedules {
        let one = frame(&tree, &cam, s.as_ref(), 1);
        for t in [2, 4] {
            let f = frame(&tree, &cam, s.as_ref(), t);
            assert_eq!(one.rgb, f.rgb, "{} with {t} threads", s.name());
            assert_eq!(one.ids, f.ids);
        }
        assert!(
            one.how.iter().all(|h| *h != octree_render::Provenance::NotWritten),
            "{} wrote every pixel",
            s.name()
        );
    }
}

/// A random scene of a few spheres (and sometimes a floor slab), built at a
/// shallow depth so that many cases run quickly.
fn random_scene(seed: u64, depth: u8) -> Tree {
    let mut x = seed | 1;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut members: Vec<Box<dyn octree_core::Solid + Send>> = Vec::new();
    let n = 1 + (next() * 5.0) as usize;
    for i in 0..n {
        members.push(Box::new(Sphere {
            centre: [next() * 4.0 - 2.0, next() * 4.0 - 2.0, next() * 4.0 - 2.0],
            radius: 0.05 + next() * 1.2,
            colour: [40 * i as u8, 200, 100],
        }));
    }
    if next() < 0.5 {
        members.push(Box::new(BoxSolid {
            aabb: Aabb::new([-3.0, -2.6, -3.0], [3.0, -2.4, 3.0]),
            colour: [180, 180, 170],
        }));
    }
    build(&Union::new(members).expect("members"), &opts(depth), &|_| {}).expect("builds")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// The exact schedule equals full tracing, leaf for leaf and bit for
    /// bit, on random scenes and cameras: far, near, inside the cube,
    /// looking anywhere, at every spacing.
    #[test]
    fn exact_schedule_property(
        seed in any::<u64>(),
        depth in 4u8..8,
        eye in prop::array::uniform3(-6.0f64..6.0),
        target in prop::array::uniform3(-2.0f64..2.0),
        fov in 10.0f64..90.0,
        spacing in 2u32..9,
        w in 17u32..48,
        h in 9u32..40,
    ) {
        let tree = random_scene(seed, depth);
        let Ok(cam) = Camera::new(eye, target, [0.0, 1.0, 0.0], fov, w, h) else {
            // Degenerate (eye on the target or looking along up): skip.
            return Ok(());
        };
        let full = frame(&tree, &cam, &FullSchedule, 1);
        let exact = frame(&tree, &cam, &ExactSchedule::new(spacing), 1);
        prop_assert_eq!(leaf_mismatches(&full, &exact), 0, "leaves differ");
        prop_assert_eq!(&full.rgb, &exact.rgb, "image differs");
        prop_assert_eq!(&full.depth, &exact.depth, "depths differ");
    }
}
