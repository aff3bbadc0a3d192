//! Renders one scene with every schedule and prints time, rays, restarts,
//! fallbacks, nodes per ray and the error against full tracing.
//! Usage: `cargo run --release -p octree-render --example schedules [WIDTH HEIGHT DEPTH THREADS]`.

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Sphere, Union, build,
};
use octree_render::{
    Camera, Coherence, CoherentSchedule, ExactSchedule, FullSchedule, RenderOptions, Schedule, Shading, compare, render,
};

fn main() {
    let a: Vec<u32> = std::env::args().skip(1).filter_map(|s| s.parse().ok()).collect();
    let (w, h, depth, threads) = (
        *a.first().unwrap_or(&800),
        *a.get(1).unwrap_or(&600),
        *a.get(2).unwrap_or(&9),
        *a.get(3).unwrap_or(&1),
    );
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
    let ch = ChannelSpec {
        normal: Some(NormalEncoding::Oct16),
        colour: Some(ColourEncoding::Rgb8),
        diffuse: false,
        surface: None,
    };
    let opts = BuildOptions {
        depth: depth as u8,
        form: Form::Shell,
        channels: ch,
        threads: 2,
        ..Default::default()
    };
    let tree = build(&Union::new(members).unwrap(), &opts, &|_| {}).unwrap();
    let cam = Camera::new([3.0, 3.5, 7.0], [0.0, 0.3, 0.0], [0.0, 1.0, 0.0], 40.0, w, h).unwrap();
    let ro = RenderOptions {
        threads: threads as usize,
        want_depth: true,
        want_ids: true,
        surface: false,
        simd: None,
    };
    let sh = Shading::default();
    let full = render(&tree, &cam, &sh, &FullSchedule, &ro).unwrap();
    let mut list: Vec<Box<dyn Schedule>> = vec![Box::new(FullSchedule)];
    for k in [Coherence::Linear, Coherence::Area] {
        list.push(Box::new(CoherentSchedule::new(k, 4, 0)));
    }
    list.push(Box::new(ExactSchedule::new(4)));
    list.push(Box::new(CoherentSchedule::new(Coherence::Area, 4, 8)));
    for s in [2, 8] {
        list.push(Box::new(CoherentSchedule::new(Coherence::Area, s, 0)));
        list.push(Box::new(ExactSchedule::new(s)));
    }
    println!("{w}x{h} depth {depth}, {threads} thread(s)");
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let only = std::env::var("ONLY").ok();
    // With ONLY set, only that schedule is timed (for CPU-time measurements
    // of one schedule from outside).
    let full_reps = 1;
    let full_secs = (0..full_reps)
        .map(|_| render(&tree, &cam, &sh, &FullSchedule, &ro).unwrap().stats.seconds)
        .fold(f64::INFINITY, f64::min);
    println!("times: the fastest of {reps} runs each (REPS=n to change; ONLY=name for one schedule)");
    for s in &list {
        if only.as_deref().is_some_and(|o| o != s.name()) {
            continue;
        }
        let mut f = render(&tree, &cam, &sh, s.as_ref(), &ro).unwrap();
        // Full tracing interleaved with the schedule, so that both see the
        // same machine: the speed-up is the ratio of the two fastest runs.
        let mut full_best = full_secs;
        for _ in 1..reps {
            let g = render(&tree, &cam, &sh, s.as_ref(), &ro).unwrap();
            f.stats.seconds = f.stats.seconds.min(g.stats.seconds);
            let h = render(&tree, &cam, &sh, &FullSchedule, &ro).unwrap();
            full_best = full_best.min(h.stats.seconds);
        }
        let full_secs = full_best;
        let c = compare(&full, &f).unwrap();
        let st = &f.stats;
        println!(
            "{:14} {:7.3} s  x{:4.2}  rays {:7} restarts {:7} (depth {:.2}) fallbacks {:6} interp {:6} nodes/ray {:5.1}  leaf-mismatch {:6} ({:.3}%) psnr {:?}",
            st.schedule,
            st.seconds,
            full_secs / st.seconds,
            st.rays,
            st.fork_restarts,
            st.mean_fork_depth,
            st.fallbacks,
            st.interpolated,
            st.nodes_per_ray,
            c.leaf_mismatches.unwrap_or(0),
            100.0 * c.leaf_mismatches.unwrap_or(0) as f64 / c.pixels as f64,
            c.psnr_db.map(|p| (p * 10.0).round() / 10.0)
        );
    }
}
