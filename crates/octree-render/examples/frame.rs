//! Renders frames of a built tree on issue 12's iso512 camera, one thread,
//! for profilers (`valgrind --tool=callgrind`, `perf record`): the whole
//! per-pixel cost (ray set-up, traversal, shading, pixel writes) as a user's
//! render pays it. Instructions per pixel are
//! `(Ir(REPS=n) - Ir(REPS=0)) / (n * width * height)`.
//! Usage: `REPS=2 cargo run --release -p octree-render --example frame TREE.oct [full|exact|trace|rays|effective] [WIDTH HEIGHT]`
//! (`trace`: the traversal alone, the rays made first, on `OCTANT_SIMD`'s path;
//! `rays`: only the pixel rays, made and not traced, timed alone, on `OCTANT_SIMD`'s path;
//! `effective`: only the effective-ray count)
//! (`SURFACE=1` for hits on the tree's surface planes; `BLOCK=n` for the exact schedule with `n x n` blocks instead of
//! `EXACT_BLOCK`; `CAM=ex,ey,ez,tx,ty,tz,fov` for another camera, z up; the default is
//! iso512's).

use octree_core::Tree;
use octree_render::{Camera, EXACT_BLOCK, ExactSchedule, FullSchedule, RenderOptions, Schedule, Shading, render};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: frame TREE.oct [full|exact] [WIDTH HEIGHT]");
        std::process::exit(2);
    };
    let which = args.get(1).map(String::as_str).unwrap_or("full");
    let w: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1600);
    let h: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1200);
    let reps: usize = env_or("REPS", 3);
    let tree = Tree::load(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    // CAM="ex,ey,ez,tx,ty,tz,fov" (z up) for another scene's camera.
    let c: Vec<f64> = std::env::var("CAM")
        .map(|s| {
            s.split(',')
                .map(|x| x.trim().parse().expect("CAM: seven numbers"))
                .collect()
        })
        .unwrap_or_else(|_| vec![1.2162, -0.541747, 1.12735, 0.5, 0.5, 0.32, 45.0]);
    assert_eq!(c.len(), 7, "CAM: eye, target and vertical fov, seven numbers");
    let cam = Camera::new([c[0], c[1], c[2]], [c[3], c[4], c[5]], [0.0, 0.0, 1.0], c[6], w, h).expect("camera");
    let sh = Shading::default();
    let full = FullSchedule;
    let exact = ExactSchedule::new(env_or("BLOCK", EXACT_BLOCK));
    let s: &dyn Schedule = if which == "exact" { &exact } else { &full };
    let o = RenderOptions {
        threads: env_or("THREADS", 1),
        surface: env_or("SURFACE", 0) != 0,
        ..Default::default()
    };
    if which == "effective" {
        // The effective-ray count alone (outside every timed frame, paid by
        // every render), one thread.
        let ctx = octree_render::FrameContext::new(&tree, &cam, &sh);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        let mut best = f64::INFINITY;
        let mut count = 0;
        for _ in 0..reps {
            let t0 = std::time::Instant::now();
            count = pool.install(|| octree_render::count_effective(&ctx));
            best = best.min(t0.elapsed().as_secs_f64());
        }
        println!("effective {w}x{h}: best {best:.4} s of {reps} ({count} effective rays)");
        return;
    }
    if which == "trace" {
        // The traversal alone, one thread: the frame's rays made first (in
        // packets of 4 x lanes/4 pixels), then traced through the packet
        // kernel on the process's path (`OCTANT_SIMD`), or one at a time
        // through the grid on the scalar path, as full tracing traces them.
        let (ctx, tile) = whole_image(&tree, &cam, &sh);
        let tr = ctx.tile_rays(tile);
        let simd = octree_trace::Simd::active();
        let ph = simd.lanes() as u32 / 4;
        let mut rays = Vec::new();
        for by in (0..h).step_by(ph as usize) {
            for bx in (0..w).step_by(4) {
                for py in by..(by + ph).min(h) {
                    for px in bx..(bx + 4).min(w) {
                        rays.extend(tr.pixel_ray(px, py).index);
                    }
                }
            }
        }
        let grid = octree_trace::TopGrid::new(&tree, 4);
        let mut hits = vec![None; rays.len()];
        let mut stats = vec![octree_trace::Stats::default(); rays.len()];
        let mut best = f64::INFINITY;
        for _ in 0..reps {
            let t0 = std::time::Instant::now();
            if simd == octree_trace::Simd::Scalar {
                for ((r, h), s) in rays.iter().zip(&mut hits).zip(&mut stats) {
                    *h = octree_trace::Query::new()
                        .start(octree_trace::Start::Grid(&grid))
                        .run(&tree, r, s);
                }
            } else {
                let n = simd.lanes();
                for ((r, h), s) in rays.chunks(n).zip(hits.chunks_mut(n)).zip(stats.chunks_mut(n)) {
                    octree_trace::trace_packet(simd, &tree, r, false, h, s);
                }
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        let n = hits.iter().filter(|h| h.is_some()).count();
        println!(
            "trace {w}x{h} {}: best {best:.4} s of {reps} ({n} hits of {} rays)",
            simd.name(),
            rays.len()
        );
        return;
    }
    if which == "rays" {
        // The pixel rays alone (made, not traced), one thread: the frame's
        // ray set-up, a row at a time through the fan on `OCTANT_SIMD`'s
        // path as the packet schedules make them (one at a time,
        // `pixel_ray`, on the scalar path).
        let (ctx, tile) = whole_image(&tree, &cam, &sh);
        let simd = octree_trace::Simd::active();
        let mut best = f64::INFINITY;
        let mut sum = 0i64;
        let (mut fan, mut out) = (octree_render::FanBuffers::default(), Vec::new());
        for _ in 0..reps {
            let t0 = std::time::Instant::now();
            let rays = ctx.tile_rays(tile);
            for py in 0..h {
                if simd == octree_trace::Simd::Scalar {
                    for px in 0..w {
                        if let Some(r) = rays.pixel_ray(px, py).index {
                            sum = sum.wrapping_add(r.planes().0[0]);
                        }
                    }
                    continue;
                }
                let row: Vec<(u32, u32)> = (0..w).map(|px| (px, py)).collect();
                out.clear();
                rays.pixel_rays_into(simd, &row, &mut fan, &mut out);
                for r in &out {
                    if let Some(r) = r.ray.index {
                        sum = sum.wrapping_add(r.planes().0[0]);
                    }
                }
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        println!(
            "rays {w}x{h} {}: best {best:.4} s of {reps} (checksum {sum})",
            simd.name()
        );
        return;
    }
    let mut best = f64::INFINITY;
    let mut nodes = 0;
    for _ in 0..reps {
        let f = render(&tree, &cam, &sh, s, &o).expect("renders");
        best = best.min(f.stats.seconds);
        nodes = f.stats.nodes_visited;
    }
    println!(
        "{which} {w}x{h}: best {best:.4} s of {reps}, {:.2} nodes per pixel",
        nodes as f64 / (w as f64 * h as f64)
    );
}

/// The environment variable `name` parsed, or `default` when it is unset or
/// does not parse.
fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// A frame context for the camera and the one tile that covers its image.
fn whole_image<'a>(
    tree: &'a Tree,
    cam: &'a Camera,
    sh: &'a Shading,
) -> (octree_render::FrameContext<'a>, octree_render::Tile) {
    let ctx = octree_render::FrameContext::new(tree, cam, sh);
    (ctx, octree_render::Tile::grid(cam.width(), cam.height(), [0, 0])[0])
}
