//! Times frames of a built tree with the sub-voxel surface test on and off,
//! full tracing and the exact schedule, interleaved, one thread, and prints
//! the fastest of each and the ratios; first it times the per-pixel ray
//! set-up alone (camera ray and integer ray for every pixel), per pixel and
//! with the screen coordinates cached per column and row (`TileRays`).
//! Usage: `cargo run --release -p octree-render --example surface TREE.oct [REPS]`
//! (the camera is issue 12's iso512 view; build `fixtures/scenes/iso512.ron`
//! with `channels.surface: Some(Plane8)` to get such a tree).

use octree_core::Tree;
use octree_render::{Camera, EXACT_BLOCK, ExactSchedule, FullSchedule, RenderOptions, Schedule, Shading, render};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: surface TREE.oct [REPS]");
        std::process::exit(2);
    };
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let tree = Tree::load(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let cam = Camera::new(
        [1.2162, -0.541747, 1.12735],
        [0.5, 0.5, 0.32],
        [0.0, 0.0, 1.0],
        45.0,
        1600,
        1200,
    )
    .expect("camera");
    let sh = Shading::default();
    let full = FullSchedule;
    let exact = ExactSchedule::new(EXACT_BLOCK);
    let runs: [(&str, &dyn Schedule, bool); 4] = [
        ("full", &full, false),
        ("full+surface", &full, true),
        ("exact", &exact, false),
        ("exact+surface", &exact, true),
    ];
    let mut best = [f64::INFINITY; 4];
    for _ in 0..reps {
        for (k, (_, s, surface)) in runs.iter().enumerate() {
            let o = RenderOptions {
                threads: 1,
                surface: *surface,
                ..Default::default()
            };
            let f = render(&tree, &cam, &sh, *s, &o).expect("renders");
            best[k] = best[k].min(f.stats.seconds);
        }
    }
    // The per-pixel ray set-up alone: camera ray, then the integer ray.
    let mut setup = f64::INFINITY;
    let mut sink = 0u64;
    for _ in 0..reps {
        let t = std::time::Instant::now();
        for py in 0..cam.height() {
            for px in 0..cam.width() {
                let r = cam.ray(px, py).to_index(tree.frame()).expect("a valid ray");
                sink = sink.wrapping_add(r.main() as u64 + r.misses() as u64);
            }
        }
        setup = setup.min(t.elapsed().as_secs_f64());
    }
    println!("ray set-up     {setup:.4} s ({sink})");
    let mut setup2 = f64::INFINITY;
    let cols: Vec<f64> = (0..cam.width()).map(|px| cam.screen_x(px as f64 + 0.5)).collect();
    for _ in 0..reps {
        let t = std::time::Instant::now();
        for py in 0..cam.height() {
            let sy = cam.screen_y(py as f64 + 0.5);
            for &sx in &cols {
                let r = cam.ray_at(sx, sy).to_index(tree.frame()).expect("a valid ray");
                sink = sink.wrapping_add(r.main() as u64 + r.misses() as u64);
            }
        }
        setup2 = setup2.min(t.elapsed().as_secs_f64());
    }
    println!("ray set-up, screen coordinates cached {setup2:.4} s ({sink})");
    for (k, (name, _, _)) in runs.iter().enumerate() {
        println!("{name:<14} {:.4} s", best[k]);
    }
    println!(
        "surface/plain: full {:.3}x, exact {:.3}x",
        best[1] / best[0],
        best[3] / best[2]
    );
}
