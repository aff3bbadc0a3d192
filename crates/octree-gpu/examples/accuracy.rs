//! The surfel renderer against full tracing, per scene and surfel shape:
//! the share of pixels whose leaf differs from the CPU ray caster's, hit or
//! miss mismatches (silhouettes), PSNR, the hit-distance error in voxels,
//! and frame times (GPU: fastest of `REPS` after a warm-up frame; CPU: full
//! tracing on all cores, fastest of `REPS`). Prints one markdown table.
//! Usage: `cargo run --release -p octree-gpu --example accuracy SCENE.ron... [--size WxH]`

use octree_gpu::{Gpu, SurfelShape};
use octree_render::{FullSchedule, RenderOptions, compare, render};
use octree_scene::Scene;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut size = None;
    if let Some(i) = args.iter().position(|a| a == "--size") {
        let s = args.get(i + 1).cloned().unwrap_or_default();
        let (w, h) = s.split_once('x').expect("--size WxH");
        size = Some((w.parse::<u32>().expect("width"), h.parse::<u32>().expect("height")));
        args.drain(i..i + 2);
    }
    if args.is_empty() {
        eprintln!("usage: accuracy SCENE.ron... [--size WxH]");
        std::process::exit(2);
    }
    let reps: usize = std::env::var("REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(3);
    let gpu = Gpu::new().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    println!("adapter: {}", gpu.adapter());
    println!();
    println!(
        "| scene | size | leaves | shape | planes | leaf differs | hit/miss differs | PSNR dB | depth p50 / p99 vox | GPU frame s | CPU full s | upload s | GPU MB |"
    );
    println!("|---|---|---:|---|---|---:|---:|---:|---|---:|---:|---:|---:|");
    for path in &args {
        let scene = Scene::load(std::path::Path::new(path)).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
        let tree = scene.build(0, None, &|_| {}).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
        let mut cam = scene.view(&tree);
        if let Some((w, h)) = size {
            cam = cam.with_size(w, h).expect("size");
        }
        let sh = scene.shading();
        let voxel = (1u32 << (14 - tree.depth() as u32)) as f64 / tree.frame().scale();
        let name = std::path::Path::new(path)
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .to_string();
        let has_planes = tree.channels().surface.is_some();
        for planes in if has_planes { vec![false, true] } else { vec![false] } {
            let o = RenderOptions {
                threads: 0,
                want_depth: true,
                want_ids: true,
                surface: planes,
                simd: None,
            };
            let mut cpu_best = f64::INFINITY;
            let mut cpu = None;
            for _ in 0..reps {
                let f = render(&tree, &cam, &sh, &FullSchedule, &o).expect("renders");
                cpu_best = cpu_best.min(f.stats.seconds);
                cpu = Some(f);
            }
            let cpu = cpu.expect("one frame");
            for shape in [SurfelShape::Cube, SurfelShape::Square, SurfelShape::Disc] {
                let Ok(up) = gpu.upload(&tree, &sh, shape, planes) else {
                    println!("| {name} | | | {} | | (needs normals) | | | | | | | |", shape.name());
                    continue;
                };
                let mut best = f64::INFINITY;
                let mut frame = None;
                for _ in 0..reps {
                    let f = gpu.render(&tree, &up, &cam, &sh, true, true).expect("draws");
                    best = best.min(f.stats.seconds);
                    frame = Some(f);
                }
                let f = frame.expect("one frame");
                let c = compare(&f, &cpu).expect("same size").with_depth_error(&f, &cpu, voxel);
                println!(
                    "| {name} | {}x{} | {} | {} | {} | {:.4} % | {:.4} % | {} | {:.3} / {:.3} | {:.3} | {:.3} | {:.3} | {:.1} |",
                    cam.width(),
                    cam.height(),
                    tree.n_leaves(),
                    shape.name(),
                    if planes { "yes" } else { "no" },
                    c.leaf_mismatch_pct.unwrap_or(0.0),
                    c.hit_miss_mismatches.unwrap_or(0) as f64 * 100.0 / c.pixels as f64,
                    c.psnr_db.map_or("inf".to_string(), |p| format!("{p:.2}")),
                    c.depth_error_p50_voxels.unwrap_or(0.0),
                    c.depth_error_p99_voxels.unwrap_or(0.0),
                    best,
                    cpu_best,
                    up.upload_seconds(),
                    up.bytes() as f64 / 1e6,
                );
            }
        }
    }
}
