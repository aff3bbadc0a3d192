//! Traces primary rays at a depth-9 sphere many times, for profilers
//! (`perf record`, `valgrind --tool=callgrind`). Prints ns per ray: the
//! mean and the best repetition by wall clock, and the mean time on the CPU.
//! Usage: `cargo run --release -p octree-trace --example profile [integer|float|filter|surface] [depth]`
//! (`filter`: the walk with an accept-everything leaf filter, which carries
//! cells; `surface`: the sub-voxel surface test on a tree built with the
//! surface channel, a `Query` with `Stop::Surface`).
//! `REPS` (default 20) sets the repetitions; instructions per ray are
//! `(Ir(REPS=n) - Ir(REPS=0)) / (n * 65536)` under `valgrind --tool=callgrind`.

use octree_core::{BuildOptions, Form, Sphere, build};
use octree_trace::{Stats, WorldRay, float, integer};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("integer");
    let depth: u8 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(9);
    let opts = BuildOptions {
        depth,
        form: Form::Shell,
        threads: 2,
        channels: octree_core::ChannelSpec {
            normal: Some(octree_core::NormalEncoding::Oct16),
            surface: (which == "surface").then_some(octree_core::SurfaceEncoding::Plane8),
            ..Default::default()
        },
        ..Default::default()
    };
    let tree = build(
        &Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [255; 3],
        },
        &opts,
        &|_| {},
    )
    .expect("builds");
    eprintln!(
        "tree: {} nodes ({:.1} MB), {} leaves",
        tree.nodes().len(),
        tree.nodes().len() as f64 * 12.0 / 1e6,
        tree.n_leaves()
    );
    let eye = [1.5, 2.0, 3.5f64];
    let n = 256;
    let mut rays = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let t = [
                (i as f64 + 0.5) / n as f64 * 2.4 - 1.2,
                (j as f64 + 0.5) / n as f64 * 2.4 - 1.2,
                0.0,
            ];
            let d = [t[0] - eye[0], t[1] - eye[1], t[2] - eye[2]];
            rays.push(WorldRay::new(eye, d).unwrap().to_index(tree.frame()).unwrap());
        }
    }
    fn accept_all(tree: &octree_core::Tree, r: &octree_trace::IndexRay, st: &mut Stats) -> Option<octree_trace::Hit> {
        let mut all = |_, _, _| true;
        octree_trace::Query::new()
            .stop(octree_trace::Stop::Filter(&mut all))
            .run(tree, r, st)
    }
    fn surface(tree: &octree_core::Tree, r: &octree_trace::IndexRay, st: &mut Stats) -> Option<octree_trace::Hit> {
        octree_trace::Query::new().surface(true).run(tree, r, st)
    }
    let f = match which {
        "float" => float::trace,
        "filter" => accept_all,
        "surface" => surface,
        _ => integer::trace,
    };
    let mut st = Stats::default();
    let start = std::time::Instant::now();
    let mut hits = 0;
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    // The best repetition by wall clock, and the mean time on the CPU over
    // all of them (the scheduler's count, immune to waiting on a busy
    // machine; it advances in ticks of a few ms, so only long spans are
    // exact to a percent).
    let mut best_wall = f64::INFINITY;
    let cpu0 = on_cpu_ns();
    for _ in 0..reps {
        let t0 = std::time::Instant::now();
        for r in &rays {
            hits += f(&tree, r, &mut st).is_some() as u64;
        }
        best_wall = best_wall.min(t0.elapsed().as_nanos() as f64);
    }
    let cpu = match (cpu0, on_cpu_ns()) {
        (Some(a), Some(b)) => (b - a) as f64,
        _ => f64::NAN,
    };
    if reps == 0 {
        // The baseline run for instruction counts: everything but the traces
        // (and no panic, whose backtrace would cost ~150M instructions).
        println!("{which} depth {depth}: 0 reps");
        return;
    }
    if which == "surface" {
        // Leaves the surface test rejected, per ray (one untimed pass).
        let mut rejected = 0;
        for r in &rays {
            if let Some(mut f) = octree_trace::surface::Refine::new(&tree, r) {
                octree_trace::Query::new().stop(octree_trace::Stop::Filter(&mut f)).run(
                    &tree,
                    r,
                    &mut Stats::default(),
                );
                rejected += f.rejected();
            }
        }
        println!(
            "surface: {:.3} leaves rejected per ray",
            rejected as f64 / rays.len() as f64
        );
    }
    let n = rays.len() as f64;
    let ns = start.elapsed().as_nanos() as f64 / (reps as f64 * n);
    println!(
        "{which} depth {depth}: {ns:.0} ns/ray, {:.1} nodes/ray, {} hits/rep; best rep {:.0} ns/ray wall, {:.0} on CPU",
        st.nodes_visited as f64 / (reps as f64 * n),
        hits / reps as u64,
        best_wall / n,
        cpu / (reps as f64 * n),
    );
}

/// This thread's time on a CPU so far, ns (Linux `schedstat`); `None`
/// elsewhere.
fn on_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}
