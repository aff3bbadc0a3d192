//! Frames: run a [`Schedule`] over the tile grid on a local thread pool,
//! assemble the image and its optional depth and hit-leaf buffers, and count
//! and time the work.
//!
//! Timing covers tracing, shading and assembly; it excludes building the
//! thread pool and counting effective rays (a property of the view, counted
//! afterwards so every schedule reports the same number).
//!
//! Not here: the per-pixel decisions (see `schedule`), files (see `output`).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use octree_core::Tree;
use octree_trace::Simd;
use rayon::prelude::*;
use serde::Serialize;

use crate::camera::Camera;
use crate::error::{RenderError, RenderErrorKind};
use crate::schedule::{FrameContext, Provenance, Schedule, Tile, TileOut, TileStats};
use crate::shade::Shading;

/// How to run a frame. The default: all cores, no depth, no ids.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Worker threads of the frame's own pool; 0 = one per available core.
    /// The image does not depend on it.
    pub threads: usize,
    /// Keep the per-pixel hit distance.
    pub want_depth: bool,
    /// Keep the per-pixel hit leaf id.
    pub want_ids: bool,
    /// Put hits on the tree's sub-voxel surface planes when it has them
    /// (`FrameContext::with_surface`); off, frames are as without the
    /// channel, bit for bit.
    pub surface: bool,
    /// The packet kernel's path (`octree_trace::Simd`), `None` for the
    /// process's ([`Simd::active`]). Every path gives the same image; the
    /// scalar one traces one ray at a time (and the exact schedule resumes
    /// each pixel's ray, `crate::ExactSchedule`).
    ///
    /// A path this CPU lacks is an error of [`render`].
    pub simd: Option<Simd>,
}

impl RenderOptions {
    /// The thread count this resolves to (at least 1).
    pub fn resolved_threads(&self) -> usize {
        if self.threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            self.threads
        }
    }
}

/// Progress of a frame: `done` of `total` tiles finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderProgress {
    /// Tiles finished.
    pub done: u64,
    /// All tiles.
    pub total: u64,
}

/// Counters and timing of one frame (what `octree render --stats` prints,
/// and `--json` serialises).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FrameStats {
    /// The schedule (`"full"`, ...) or `"direct"`.
    pub schedule: String,
    /// The packet kernel's path the frame traced on (`"scalar"`, `"avx2"`,
    /// `"avx512"`: `octree_trace::Simd::name`), empty for renderers that do
    /// not trace rays on the CPU.
    pub simd: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Worker threads used.
    pub threads: usize,
    /// Pixels in the frame.
    pub pixels: u64,
    /// Traversals started, from the root or a fork node.
    pub rays: u64,
    /// Traversals started at the root (including fallbacks).
    pub root_traces: u64,
    /// Traversals restarted at a fork node.
    pub fork_restarts: u64,
    /// Restarts that found nothing and were traced again from the root.
    pub fallbacks: u64,
    /// Mean depth of the fork nodes restarted at (0 without restarts).
    pub mean_fork_depth: f64,
    /// Pixels filled by interpolation, not traced.
    pub interpolated: u64,
    /// Pixels proven to miss without tracing (the exact schedule's empty
    /// cones).
    pub culled: u64,
    /// Pixels whose ray meets the scene box (the paper's effective rays).
    pub effective_rays: u64,
    /// Pixels showing a hit.
    pub hits: u64,
    /// Intermediate nodes visited by all traversals.
    pub nodes_visited: u64,
    /// Leaves tested by all traversals.
    pub leaves_tested: u64,
    /// `nodes_visited / rays` (0 without rays).
    pub nodes_per_ray: f64,
    /// Leaves drawn over at least one image row (the direct renderer only;
    /// 0 for ray casting).
    pub leaves_drawn: u64,
    /// Wall-clock seconds for the frame.
    pub seconds: f64,
    /// Microseconds per traversal (0 without rays).
    pub us_per_ray: f64,
    /// Microseconds per effective ray: the paper's per-ray figure.
    pub us_per_effective_ray: f64,
}

impl FrameStats {
    /// Fill the derived ratios from the counts and `seconds` (renderers
    /// outside this crate, such as the GPU one, call it too).
    pub fn finish(&mut self) {
        let ratio = |a: f64, b: u64| if b == 0 { 0.0 } else { a / b as f64 };
        self.nodes_per_ray = ratio(self.nodes_visited as f64, self.rays);
        self.us_per_ray = ratio(self.seconds * 1e6, self.rays);
        self.us_per_effective_ray = ratio(self.seconds * 1e6, self.effective_rays);
    }

    fn from_tiles(t: &TileStats) -> FrameStats {
        FrameStats {
            rays: t.root_traces + t.fork_restarts,
            root_traces: t.root_traces,
            fork_restarts: t.fork_restarts,
            fallbacks: t.fallbacks,
            mean_fork_depth: if t.fork_restarts == 0 {
                0.0
            } else {
                t.fork_depth_sum as f64 / t.fork_restarts as f64
            },
            interpolated: t.interpolated,
            culled: t.culled,
            hits: t.hits,
            nodes_visited: t.nodes_visited,
            leaves_tested: t.leaves_tested,
            ..FrameStats::default()
        }
    }
}

/// A finished frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderedFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8, row-major from the top-left, `3 * width * height` bytes.
    pub rgb: Vec<u8>,
    /// Hit distance per pixel (world units from the eye; `f32::INFINITY` for
    /// a miss), when asked for.
    pub depth: Option<Vec<f32>>,
    /// Hit leaf index per pixel (`MISS` = `u32::MAX` for a miss), when asked
    /// for.
    pub ids: Option<Vec<u32>>,
    /// How each pixel was computed.
    pub how: Vec<Provenance>,
    /// Counters and timing.
    pub stats: FrameStats,
}

impl RenderedFrame {
    /// Colour of pixel `(px, py)`.
    pub fn pixel(&self, px: u32, py: u32) -> [u8; 3] {
        let i = 3 * (py as usize * self.width as usize + px as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// Render one frame of `tree` seen by `camera` with `schedule`.
///
/// # Errors
/// `RenderErrorKind::Tree` when the shading needs a channel the tree lacks;
/// `RenderErrorKind::Options` when the thread pool cannot be built.
pub fn render(
    tree: &Tree,
    camera: &Camera,
    shading: &Shading,
    schedule: &dyn Schedule,
    opts: &RenderOptions,
) -> Result<RenderedFrame, RenderError> {
    render_with_progress(tree, camera, shading, schedule, opts, &|_| {})
}

/// An optional frame buffer cut into bands of `band` pixels (`bands` of
/// them; all `None` without the buffer), for the parallel gather.
fn bands_of<T>(v: Option<&mut Vec<T>>, band: usize, bands: usize) -> Vec<Option<&mut [T]>> {
    match v {
        Some(v) => v.chunks_mut(band).map(Some).collect(),
        None => (0..bands).map(|_| None).collect(),
    }
}

/// As [`render`], calling `progress` (from worker threads) as tiles finish.
///
/// # Errors
/// As [`render`].
pub fn render_with_progress(
    tree: &Tree,
    camera: &Camera,
    shading: &Shading,
    schedule: &dyn Schedule,
    opts: &RenderOptions,
    progress: &(dyn Fn(RenderProgress) + Sync),
) -> Result<RenderedFrame, RenderError> {
    shading.check(tree)?;
    let threads = opts.resolved_threads();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RenderError::new(RenderErrorKind::Options(format!("cannot start {threads} threads: {e}"))))?;
    let mut ctx = FrameContext::new(tree, camera, shading).with_surface(opts.surface);
    if let Some(simd) = opts.simd {
        if !simd.available() {
            return Err(RenderError::new(RenderErrorKind::Options(format!(
                "this CPU lacks the {} path of the packet kernel",
                simd.name()
            ))));
        }
        ctx = ctx.with_simd(simd);
    }
    let (w, h) = (camera.width(), camera.height());
    let tiles = Tile::grid(w, h, schedule.tile_size());
    let total = tiles.len() as u64;
    let done = AtomicU64::new(0);

    let start = Instant::now();
    let outs: Vec<TileOut> = pool.install(|| {
        tiles
            .par_iter()
            .map(|&tile| {
                let mut out = TileOut::new(tile, shading.background);
                schedule.render_tile(&ctx, tile, &mut out);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(RenderProgress { done: d, total });
                out
            })
            .collect()
    });
    let n = w as usize * h as usize;
    let mut rgb = vec![0u8; 3 * n];
    let mut depth = opts.want_depth.then(|| vec![f32::INFINITY; n]);
    let mut ids = opts.want_ids.then(|| vec![crate::MISS; n]);
    let mut how = vec![Provenance::NotWritten; n];
    // The tiles' pixels into the frame, one band of tile rows per task (the
    // grid is row-major; every band but the last is one tile high), whole
    // rows at a time. Measured (iso512.oct, 1600x1200, exact, 2 threads,
    // fastest-to-slowest of 6 interleaved runs on a 2-core VM): 0.1311-0.1755
    // s serial per-pixel copy, 0.1283-0.1541 s this; bit-identical frames.
    // Exact's 2-thread scaling (about 1.5x there) is not this copy: 32x32
    // tiles instead of 128x128 changed nothing at 2 threads and cost 5 % on
    // one.
    let cols = tiles.iter().take_while(|t| t.y0 == 0).count().max(1);
    let band = tiles.first().map_or(1, |t| t.height as usize) * w as usize;
    let bands = n.div_ceil(band.max(1));
    let mut id_bands = bands_of(ids.as_mut(), band, bands);
    let mut depth_bands = bands_of(depth.as_mut(), band, bands);
    pool.install(|| {
        rgb.par_chunks_mut(3 * band)
            .zip(how.par_chunks_mut(band))
            .zip(id_bands.par_iter_mut())
            .zip(depth_bands.par_iter_mut())
            .enumerate()
            .for_each(|(r, (((rgb, how), ids), depth))| {
                let base = r * band;
                for out in &outs[r * cols..((r + 1) * cols).min(outs.len())] {
                    let t = out.tile();
                    let (c, l, d, p) = out.buffers();
                    for row in 0..t.height as usize {
                        let src = row * t.width as usize;
                        let dst = (t.y0 as usize + row) * w as usize + t.x0 as usize - base;
                        let len = t.width as usize;
                        rgb[3 * dst..3 * (dst + len)].copy_from_slice(c[src..src + len].as_flattened());
                        how[dst..dst + len].copy_from_slice(&p[src..src + len]);
                        if let Some(ids) = ids {
                            ids[dst..dst + len].copy_from_slice(&l[src..src + len]);
                        }
                        if let Some(depth) = depth {
                            depth[dst..dst + len].copy_from_slice(&d[src..src + len]);
                        }
                    }
                }
            });
    });
    let mut sums = TileStats::default();
    for out in &outs {
        sums.add(out.stats());
    }
    let seconds = start.elapsed().as_secs_f64();

    let mut stats = FrameStats::from_tiles(&sums);
    stats.schedule = schedule.name().to_string();
    stats.simd = ctx.simd().name().to_string();
    stats.width = w;
    stats.height = h;
    stats.threads = threads;
    stats.pixels = n as u64;
    stats.seconds = seconds;
    stats.effective_rays = pool.install(|| count_effective(&ctx));
    stats.finish();
    Ok(RenderedFrame {
        width: w,
        height: h,
        rgb,
        depth,
        ids,
        how,
        stats,
    })
}

/// Pixels whose ray meets the scene box (the frame statistics' effective
/// rays; in parallel, by rows, on the caller's thread pool):
/// [`FrameContext::is_effective`] of every pixel, made with the per-column
/// part of the directions and the eye in the frame computed once
/// ([`crate::schedule::TileRays::meets_cube`]): 232 -> 160 instructions a
/// pixel (callgrind, iso512, 800x600), and with the direction left
/// unnormalised (no square root and three divisions a pixel) 149 -> 102 and
/// 0.077 -> 0.033 s at 1600x1200 on one thread (`examples/frame.rs TREE
/// effective`, fastest of 5, three rounds). The count is not part of the
/// timed frame, but every command run and every viewer frame pays it.
pub fn count_effective(ctx: &FrameContext<'_>) -> u64 {
    let cam = ctx.camera();
    let rays = ctx.tile_rays(Tile {
        x0: 0,
        y0: 0,
        width: cam.width(),
        height: cam.height(),
    });
    (0..cam.height())
        .into_par_iter()
        .map(|py| (0..cam.width()).filter(|&px| rays.meets_cube(px, py)).count() as u64)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FullSchedule;
    use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, NormalEncoding, Sphere, build};

    fn sphere_tree() -> Tree {
        let s = Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [200, 80, 40],
        };
        let opts = BuildOptions {
            depth: 6,
            channels: ChannelSpec {
                normal: Some(NormalEncoding::Oct16),
                colour: Some(ColourEncoding::Rgb8),
                diffuse: false,
                surface: None,
            },
            ..BuildOptions::default()
        };
        build(&s, &opts, &|_| {}).unwrap()
    }

    #[test]
    fn frame_is_identical_for_any_thread_count() {
        let tree = sphere_tree();
        let cam = Camera::new([0.3, 0.4, 3.0], [0.0; 3], [0.0, 1.0, 0.0], 50.0, 97, 61).unwrap();
        let shading = Shading::default();
        let frames: Vec<RenderedFrame> = [1, 2, 4]
            .iter()
            .map(|&threads| {
                let opts = RenderOptions {
                    threads,
                    want_depth: true,
                    want_ids: true,
                    surface: false,
                    simd: None,
                };
                render(&tree, &cam, &shading, &FullSchedule, &opts).unwrap()
            })
            .collect();
        for f in &frames[1..] {
            assert_eq!(f.rgb, frames[0].rgb);
            assert_eq!(f.ids, frames[0].ids);
            assert_eq!(
                f.depth
                    .as_ref()
                    .map(|d| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
                frames[0]
                    .depth
                    .as_ref()
                    .map(|d| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            );
            assert_eq!(f.how, frames[0].how);
            assert_eq!(f.stats.nodes_visited, frames[0].stats.nodes_visited);
        }
        let s = &frames[0].stats;
        assert_eq!(s.pixels, 97 * 61);
        assert_eq!(s.rays, s.pixels);
        assert!(s.effective_rays > 0 && s.effective_rays <= s.pixels);
        assert!(frames[0].how.iter().all(|&h| h == Provenance::Traced));
    }

    /// The colour a tile reuses for a pixel that hits its predecessor's leaf
    /// (`TileOut::put`) is that leaf's own colour: every hit pixel of the
    /// full and the exact schedule equals `Shading::shade_leaf` of its leaf,
    /// on a frame where many neighbours share a leaf.
    #[test]
    fn a_reused_colour_is_the_leafs_own() {
        let tree = sphere_tree();
        let cam = Camera::new([0.3, 0.4, 3.0], [0.0; 3], [0.0, 1.0, 0.0], 50.0, 240, 180).unwrap();
        let shading = Shading::default();
        assert!(shading.colour_per_leaf(&tree));
        let opts = RenderOptions {
            threads: 2,
            want_depth: false,
            want_ids: true,
            surface: false,
            simd: None,
        };
        for schedule in [&FullSchedule as &dyn Schedule, &crate::ExactSchedule::default()] {
            let f = render(&tree, &cam, &shading, schedule, &opts).unwrap();
            let ids = f.ids.as_ref().unwrap();
            let mut repeats = 0;
            for (i, &leaf) in ids.iter().enumerate() {
                if leaf == crate::MISS {
                    continue;
                }
                repeats += (i > 0 && ids[i - 1] == leaf) as u32;
                let own = shading.shade_leaf(
                    &tree,
                    leaf,
                    octree_core::NodeKind::BoundaryVoxel,
                    &octree_core::CellBox::ROOT,
                    [0.0; 3],
                    [0.0, 0.0, 1.0],
                );
                assert_eq!(
                    f.rgb[3 * i..3 * i + 3],
                    own,
                    "{} pixel {i} leaf {leaf}",
                    schedule.name()
                );
            }
            assert!(
                repeats > 1000,
                "{}: only {repeats} pixels share their predecessor's leaf",
                schedule.name()
            );
        }
    }

    #[test]
    fn count_effective_is_the_per_pixel_test() {
        let tree = sphere_tree();
        let shading = Shading::default();
        // Outside looking in, grazing past the box, looking away, inside.
        for (eye, target, fov) in [
            ([0.3, 0.4, 3.0], [0.0; 3], 50.0),
            ([2.5, 0.2, 1.0], [0.0, 0.1, 1.0], 70.0),
            ([0.0, 0.0, 3.0], [0.0, 0.0, 6.0], 30.0),
            ([0.1, 0.2, 0.3], [1.0, 0.0, 0.0], 90.0),
        ] {
            let cam = Camera::new(eye, target, [0.0, 1.0, 0.0], fov, 83, 47).unwrap();
            let ctx = FrameContext::new(&tree, &cam, &shading);
            let per_pixel = (0..47)
                .flat_map(|py| (0..83).map(move |px| (px, py)))
                .filter(|&(px, py)| ctx.is_effective(px, py))
                .count() as u64;
            assert_eq!(count_effective(&ctx), per_pixel, "{eye:?}");
        }
    }

    #[test]
    fn precomputed_needs_diffuse_and_matches_normals_mode() {
        let mut tree = sphere_tree();
        let cam = Camera::new([0.0, 0.0, 3.0], [0.0; 3], [0.0, 1.0, 0.0], 50.0, 40, 30).unwrap();
        let normals = Shading::default();
        let pre = Shading {
            lighting: crate::Lighting::Precomputed,
            ..Shading::default()
        };
        let opts = RenderOptions::default();
        assert!(render(&tree, &cam, &pre, &FullSchedule, &opts).is_err());
        crate::precompute_diffuse(&mut tree, &pre.lights).unwrap();
        let a = render(&tree, &cam, &normals, &FullSchedule, &opts).unwrap();
        let b = render(&tree, &cam, &pre, &FullSchedule, &opts).unwrap();
        let c = crate::compare(&a, &b).unwrap();
        // Quantising the intensity to 8 bits moves a channel by at most 1.
        assert!(c.max_channel_diff <= 1, "{c:?}");
    }
}
