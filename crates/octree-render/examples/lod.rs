//! Speed against error of level-of-detail rendering: for LOD thresholds 0,
//! 0.5, 1, 2, 4 pixels and for max depths, frame time (fastest of `REPS`),
//! nodes visited per ray, voxel-id mismatch % and PSNR against the exact
//! render, on the default scene (rebuilt here from core solids, with the
//! camera and lights of `fixtures/scenes/default.ron`) and a sphere.
//! Usage: `cargo run --release -p octree-render --example lod [WIDTH HEIGHT DEPTH THREADS]`
//! (defaults 800 600 10 1). Prints a Markdown table.

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, ColourEncoding, ColourFilter, Form, NormalEncoding, Solid, Sphere, Tree,
    Union, build,
};
use octree_render::{
    Camera, FullSchedule, Light, Lights, LodSchedule, RenderOptions, RenderedFrame, Schedule, Shading, compare, render,
};

fn main() {
    let a: Vec<u32> = std::env::args().skip(1).filter_map(|s| s.parse().ok()).collect();
    let (w, h, depth, threads) = (
        *a.first().unwrap_or(&800),
        *a.get(1).unwrap_or(&600),
        *a.get(2).unwrap_or(&10) as u8,
        *a.get(3).unwrap_or(&1) as usize,
    );
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let ch = ChannelSpec {
        normal: Some(NormalEncoding::Oct16),
        colour: Some(ColourEncoding::Rgb8),
        diffuse: false,
        surface: None,
    };
    let opts = BuildOptions {
        depth,
        form: Form::Shell,
        channels: ch,
        threads: 2,
        ..Default::default()
    };
    let ro = RenderOptions {
        threads,
        want_depth: true,
        want_ids: true,
        surface: false,
        simd: None,
    };
    println!("{w}x{h}, build depth {depth}, {threads} render thread(s), fastest of {reps}");
    println!();
    println!("| scene | mode | ms | nodes/ray | id mismatch % | PSNR dB |");
    println!("|---|---|---:|---:|---:|---:|");

    // The default scene.
    let mut members: Vec<Box<dyn Solid + Send>> = vec![
        Box::new(BoxSolid {
            aabb: Aabb::new([-4.0, -0.25, -4.0], [4.0, 0.0, 4.0]),
            colour: [176, 170, 160],
        }),
        Box::new(BoxSolid {
            aabb: Aabb::new([-2.9, 0.0, -1.1], [-1.3, 1.6, 0.5]),
            colour: [70, 110, 200],
        }),
    ];
    for (c, r, col) in [
        ([0.5, 1.0, -0.2], 1.0, [210, 60, 50]),
        ([2.3, 0.6, -1.6], 0.6, [60, 170, 90]),
        ([1.9, 0.45, 1.4], 0.45, [230, 180, 40]),
        ([-0.9, 0.5, 2.0], 0.5, [150, 80, 190]),
    ] {
        members.push(Box::new(Sphere {
            centre: c,
            radius: r,
            colour: col,
        }));
    }
    let scene = build(&Union::new(members).unwrap(), &opts, &|_| {}).unwrap();
    let cam = Camera::new([6.4, 4.6, 8.6], [0.2, 0.2, 0.0], [0.0, 1.0, 0.0], 40.0, w, h).unwrap();
    let sh = Shading {
        lights: Lights::new(
            vec![
                Light::new([0.5, 0.9, 0.6], 0.7).unwrap(),
                Light::new([-0.8, 0.4, 0.3], 0.3).unwrap(),
            ],
            0.2,
        )
        .unwrap(),
        background: [28, 32, 44],
        ..Shading::default()
    };
    rows("default", scene, &cam, &sh, &ro, reps);

    let sphere = build(
        &Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [200, 120, 90],
        },
        &opts,
        &|_| {},
    )
    .unwrap();
    let cam = Camera::new([1.5, 2.0, 3.5], [0.0; 3], [0.0, 1.0, 0.0], 40.0, w, h).unwrap();
    rows("sphere", sphere, &cam, &Shading::default(), &ro, reps);
}

fn fastest(
    tree: &Tree,
    cam: &Camera,
    sh: &Shading,
    s: &dyn Schedule,
    ro: &RenderOptions,
    reps: usize,
) -> RenderedFrame {
    let mut best: Option<RenderedFrame> = None;
    for _ in 0..reps.max(1) {
        let f = render(tree, cam, sh, s, ro).unwrap();
        if best.as_ref().is_none_or(|b| f.stats.seconds < b.stats.seconds) {
            best = Some(f);
        }
    }
    best.unwrap()
}

fn rows(name: &str, tree: Tree, cam: &Camera, sh: &Shading, ro: &RenderOptions, reps: usize) {
    let tree = tree.with_aggregates(ColourFilter::Mean);
    let exact = fastest(&tree, cam, sh, &FullSchedule, ro, reps);
    let row = |mode: String, f: &RenderedFrame| {
        let c = compare(f, &exact).unwrap();
        println!(
            "| {name} (depth {}) | {mode} | {:.1} | {:.2} | {:.3} | {} |",
            tree.depth(),
            f.stats.seconds * 1e3,
            f.stats.nodes_per_ray,
            c.leaf_mismatch_pct.unwrap_or(0.0),
            c.psnr_db.map_or("inf".into(), |p| format!("{p:.2}")),
        );
    };
    row("exact".into(), &exact);
    for th in [0.0, 0.5, 1.0, 2.0, 4.0] {
        let f = fastest(&tree, cam, sh, &LodSchedule { threshold: th }, ro, reps);
        if th == 0.0 {
            assert_eq!(f.rgb, exact.rgb, "threshold 0 is the exact render");
        }
        row(format!("--lod {th}"), &f);
    }
    for d in (tree.depth().saturating_sub(4)..tree.depth()).rev() {
        let t = tree.truncated(d);
        let f = fastest(&t, cam, sh, &FullSchedule, ro, reps);
        row(format!("--max-depth {d}"), &f);
    }
}
