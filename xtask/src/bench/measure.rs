//! Measuring one row: build (shell and volume), memory in both forms and on
//! disk, every schedule single-thread and all-thread, and each schedule's
//! error against full tracing; plus the sweeps over the molecule (depth
//! error against the exact spheres, normal encodings).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use octree_core::{ColourFilter, Form, NodeKind, ROOT_EDGE, Tree};
use octree_render::{
    Camera, FrameContext, LodSchedule, MISS, PixelResult, Provenance, RenderOptions, RenderedFrame, Schedule, Shading,
    Tile, TileOut, compare, render, render_direct, schedule_by_name,
};
use octree_scene::Scene;
use octree_trace::Stats;
use rayon::prelude::*;
use serde::Serialize;

use super::spheres::{Exact, ExactHit};

/// The float parametric traversal (Revelles et al. 2000) as a schedule:
/// every pixel traced from the root with `octree_trace::float::trace`.
pub struct FloatSchedule;

impl Schedule for FloatSchedule {
    fn name(&self) -> &str {
        "float"
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        for py in tile.y0..tile.y0 + tile.height {
            for px in tile.x0..tile.x0 + tile.width {
                let ray = ctx.pixel_ray(px, py);
                let mut stats = Stats::default();
                let hit = ray
                    .index
                    .as_ref()
                    .and_then(|r| octree_trace::float::trace(ctx.tree(), r, &mut stats));
                out.put(ctx, px, py, &PixelResult { ray, hit, stats }, Provenance::Traced);
            }
        }
    }
}

/// The columns, in table order: key, what it is.
pub const COLUMNS: [(&str, &str); 7] = [
    ("full", "full tracing from the root (integer traversal)"),
    ("linear", "paper 5.1, references 4 apart in each row"),
    ("area", "paper 5.2, 5x5 blocks"),
    ("area+colour", "area with colour coherence (paper 5.3)"),
    (
        "exact",
        "cones prove the space before each block empty; rays resume behind it (SIMD paths: packets); equals full",
    ),
    ("direct", "back-to-front direct renderer (serial)"),
    (
        "float",
        "full tracing with the float parametric traversal (Revelles 2000)",
    ),
];

/// A renderer for one column.
pub enum Renderer {
    Traced(Box<dyn Schedule>),
    Direct,
}

/// The renderer of column `key` (see [`COLUMNS`]); the schedules by
/// `octree_render::schedule_by_name`, as the CLI's `--schedule` makes them.
/// `spacing` and `tolerance` were checked when the configuration loaded.
pub fn renderer(key: &str, spacing: u32, tolerance: u8) -> Renderer {
    let named = |name: &str, spacing, tolerance| {
        Renderer::Traced(schedule_by_name(name, spacing, tolerance).expect("config::load checked the settings"))
    };
    match key {
        "direct" => Renderer::Direct,
        "float" => Renderer::Traced(Box::new(FloatSchedule)),
        "area+colour" => named("area", Some(spacing), tolerance),
        "linear" | "area" => named(key, Some(spacing), 0),
        // The exact schedule's blocks are its own parameter (not the paper's
        // reference spacing): its default.
        "full" | "exact" => named(key, None, 0),
        other => unreachable!("unknown column {other}"),
    }
}

/// CPU seconds of the calling thread: the scheduler's `se.sum_exec_runtime`
/// of `/proc/thread-self/sched` (milliseconds, to the nanosecond), else
/// user + system time of `/proc/thread-self/stat` (10 ms ticks); `None`
/// where neither file exists. On a loaded machine this is the time a frame
/// would take with a core of its own, which the wall clock is not.
pub fn thread_cpu() -> Option<f64> {
    if let Ok(s) = std::fs::read_to_string("/proc/thread-self/sched")
        && let Some(ms) = s.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == "se.sum_exec_runtime").then(|| v.trim().parse::<f64>().ok())?
        })
    {
        return Some(ms / 1e3);
    }
    let s = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the command name in parentheses start at field 3; utime
    // and stime are fields 14 and 15.
    let f: Vec<&str> = s.rsplit_once(')')?.1.split_whitespace().collect();
    let utime: u64 = f.get(11)?.parse().ok()?;
    let stime: u64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) as f64 / 100.0)
}

/// A schedule wrapper that measures the CPU time of a one-thread frame:
/// from the start of its first tile to the end of its last (all on the one
/// worker), so the pool's start and the effective-ray count after the
/// frame stay out, as they stay out of the frame's wall time.
struct CpuTimed<'a> {
    inner: &'a dyn Schedule,
    total: usize,
    started: AtomicUsize,
    done: AtomicUsize,
    span: Mutex<(Option<f64>, Option<f64>)>,
}

impl Schedule for CpuTimed<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn tile_size(&self) -> [u32; 2] {
        self.inner.tile_size()
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        if self.started.fetch_add(1, Ordering::SeqCst) == 0 {
            self.span.lock().expect("not poisoned").0 = thread_cpu();
        }
        self.inner.render_tile(ctx, tile, out);
        if self.done.fetch_add(1, Ordering::SeqCst) + 1 == self.total {
            self.span.lock().expect("not poisoned").1 = thread_cpu();
        }
    }
}

/// One frame with `threads` workers (the direct renderer is serial), and
/// its CPU seconds when `threads == 1`.
pub fn frame(
    r: &Renderer,
    tree: &Tree,
    cam: &Camera,
    sh: &Shading,
    threads: usize,
) -> anyhow::Result<(RenderedFrame, Option<f64>)> {
    // A tree with the surface channel is rendered on its planes (the sweep's
    // `+surface` points); without the channel this changes nothing.
    let opts = RenderOptions {
        threads,
        want_depth: true,
        want_ids: true,
        surface: true,
        simd: None,
    };
    Ok(match r {
        Renderer::Traced(s) if threads == 1 => {
            let w = CpuTimed {
                inner: s.as_ref(),
                total: Tile::grid(cam.width(), cam.height(), s.tile_size()).len(),
                started: AtomicUsize::new(0),
                done: AtomicUsize::new(0),
                span: Mutex::new((None, None)),
            };
            let f = render(tree, cam, sh, &w, &opts)?;
            let span = *w.span.lock().expect("not poisoned");
            (f, span.0.zip(span.1).map(|(a, b)| b - a))
        }
        Renderer::Traced(s) => (render(tree, cam, sh, s.as_ref(), &opts)?, None),
        Renderer::Direct => {
            let t0 = thread_cpu();
            let f = render_direct(tree, cam, sh, &opts)?;
            // The direct renderer counts effective rays on the global pool,
            // not on this thread.
            let cpu = t0.zip(thread_cpu()).map(|(a, b)| b - a);
            (f, cpu)
        }
    })
}

/// The first frame, and the fastest wall time and CPU time of `reps` runs.
pub fn timed(
    r: &Renderer,
    tree: &Tree,
    cam: &Camera,
    sh: &Shading,
    threads: usize,
    reps: usize,
    effective: Option<u64>,
) -> anyhow::Result<(RenderedFrame, Timing)> {
    let (f, mut cpu) = frame(r, tree, cam, sh, threads)?;
    let mut wall = f.stats.seconds;
    for _ in 1..reps {
        let (g, c) = frame(r, tree, cam, sh, threads)?;
        wall = wall.min(g.stats.seconds);
        cpu = cpu.zip(c).map(|(a, b)| a.min(b));
    }
    let threads = if matches!(r, Renderer::Direct) { 1 } else { threads };
    let t = Timing::new(threads, wall, cpu, effective.unwrap_or(f.stats.effective_rays));
    Ok((f, t))
}

/// Seconds per frame and microseconds per effective ray: wall clock, and
/// for one-thread frames CPU time too.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Timing {
    pub threads: usize,
    pub seconds: f64,
    pub us_per_ray: f64,
    pub cpu_seconds: Option<f64>,
    pub cpu_us_per_ray: Option<f64>,
}

impl Timing {
    pub fn new(threads: usize, seconds: f64, cpu: Option<f64>, effective: u64) -> Timing {
        let per = |s: f64| {
            if effective == 0 {
                0.0
            } else {
                s * 1e6 / effective as f64
            }
        };
        Timing {
            threads,
            seconds,
            us_per_ray: per(seconds),
            cpu_seconds: cpu,
            cpu_us_per_ray: cpu.map(per),
        }
    }

    /// CPU seconds where measured (one thread), else wall seconds.
    pub fn best(&self) -> f64 {
        self.cpu_seconds.unwrap_or(self.seconds)
    }

    /// Microseconds per effective ray of [`Timing::best`].
    pub fn best_us(&self) -> f64 {
        self.cpu_us_per_ray.unwrap_or(self.us_per_ray)
    }
}

/// Summary of a list of non-negative errors.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Spread {
    /// Values summarised.
    pub n: u64,
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(mut v: Vec<f64>) -> Spread {
        if v.is_empty() {
            return Spread::default();
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let mut pct = |q: f64| {
            let k = ((n as f64 * q).ceil() as usize).clamp(1, n) - 1;
            *v.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let p99 = pct(0.99);
        let p90 = pct(0.9);
        let p50 = pct(0.5);
        let max = v.iter().cloned().fold(0.0, f64::max);
        Spread {
            n: n as u64,
            mean,
            p50,
            p90,
            p99,
            max,
        }
    }
}

/// One frame against the full-tracing frame of the same row.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Error {
    /// Pixels whose hit leaf differs (a hit against a miss counts).
    pub leaf_mismatches: u64,
    pub leaf_mismatch_pct: f64,
    /// Pixels whose colour differs.
    pub differing_pct: f64,
    /// `None`: identical images.
    pub psnr_db: Option<f64>,
    pub max_channel_diff: u8,
    /// Depth difference in voxels (edge at the tree's depth), over pixels
    /// where both frames hit.
    pub depth_voxels: Spread,
}

/// Voxel edge in world units at the tree's depth limit.
pub fn voxel_world(tree: &Tree) -> f64 {
    (ROOT_EDGE >> tree.depth()) as f64 / tree.frame().scale()
}

pub fn error(full: &RenderedFrame, f: &RenderedFrame, voxel: f64) -> anyhow::Result<Error> {
    let c = compare(full, f)?;
    let mism = c.leaf_mismatches.unwrap_or(0);
    let (fi, fd) = (full.ids.as_deref().unwrap_or(&[]), full.depth.as_deref().unwrap_or(&[]));
    let (gi, gd) = (f.ids.as_deref().unwrap_or(&[]), f.depth.as_deref().unwrap_or(&[]));
    let d: Vec<f64> = (0..fi.len().min(gi.len()))
        .filter(|&i| fi[i] != MISS && gi[i] != MISS)
        .map(|i| (fd[i] as f64 - gd[i] as f64).abs() / voxel)
        .collect();
    Ok(Error {
        leaf_mismatches: mism,
        leaf_mismatch_pct: 100.0 * mism as f64 / c.pixels.max(1) as f64,
        differing_pct: c.differing_pct,
        psnr_db: c.psnr_db,
        max_channel_diff: c.max_channel_diff,
        depth_voxels: Spread::of(d),
    })
}

/// One column of one row.
#[derive(Clone, Debug, Serialize)]
pub struct Column {
    pub key: String,
    pub one: Timing,
    /// All-thread figure (`None` for the serial direct renderer).
    pub all: Option<Timing>,
    pub speedup_one: f64,
    pub speedup_all: Option<f64>,
    pub rays: u64,
    pub fork_restarts: u64,
    pub fallbacks: u64,
    pub interpolated: u64,
    pub nodes_per_ray: f64,
    pub error: Error,
    /// Depth error against the exact spheres, when the scene has them.
    pub exact_surface: Option<SurfaceError>,
}

/// Memory of one form.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Mem {
    pub bytes: u64,
    pub disk_bytes: u64,
    pub leaves: u64,
    pub nodes: u64,
    pub build_seconds: f64,
}

/// A measured row.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub depth: u8,
    pub boundary_voxels: u64,
    pub boundary_terms: u64,
    pub pixels: u64,
    pub effective_rays: u64,
    pub shell: Mem,
    pub volume: Mem,
    pub columns: Vec<Column>,
    /// Whether the scene's exact spheres matched the tree (`None`: it has
    /// none).
    pub exact_matches: Option<bool>,
}

/// Boundary voxels checked against the exact spheres before comparing.
pub const EXACT_SAMPLES: usize = 4000;

fn check_exact(exact: &Exact, tree: &Tree) -> anyhow::Result<()> {
    if !exact.matches_tree(tree, EXACT_SAMPLES) {
        anyhow::bail!("skipped: the exact spheres do not match the tree (the scene moves or scales them)");
    }
    Ok(())
}

/// The depth error of a frame's hits against the exact sphere surface.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SurfaceError {
    /// Distance along the ray from the voxel entry to the first exact
    /// intersection of the same ray, in voxels, where both hit. Rays that
    /// graze a ball hit its voxels but pass it exactly, so the tail holds
    /// the distance to whatever the exact ray meets behind.
    pub depth_voxels: Spread,
    /// Distance from the voxel entry point to the nearest exact surface
    /// (|signed distance|), in voxels, every hit pixel: the geometric error
    /// of the voxel model, at most a voxel diagonal (1.73) where the hit
    /// voxel holds the surface.
    pub surface_voxels: Spread,
    /// Pixels where exactly one of the two hits (silhouette), percent.
    pub silhouette_pct: f64,
}

/// First exact hits for every pixel of `cam` (row-major).
pub fn exact_hits(exact: &Exact, cam: &Camera) -> Vec<Option<ExactHit>> {
    (0..cam.height())
        .into_par_iter()
        .flat_map_iter(|py| {
            (0..cam.width()).map(move |px| {
                let r = cam.ray(px, py);
                exact.first_hit(r.origin(), r.dir())
            })
        })
        .collect()
}

/// The exact-surface errors of frame `f` (rendered with `cam`).
pub fn surface_error(
    f: &RenderedFrame,
    hits: &[Option<ExactHit>],
    exact: &Exact,
    cam: &Camera,
    voxel: f64,
) -> SurfaceError {
    let ids = f.ids.as_deref().unwrap_or(&[]);
    let depth = f.depth.as_deref().unwrap_or(&[]);
    let w = f.width as usize;
    let n = hits.len().min(ids.len());
    let per: Vec<(Option<f64>, Option<f64>, bool)> = (0..n)
        .into_par_iter()
        .map(|i| match (ids[i] != MISS, &hits[i]) {
            (true, h) => {
                let r = cam.ray((i % w) as u32, (i / w) as u32);
                let (o, d, t) = (r.origin(), r.dir(), depth[i] as f64);
                let p = [0, 1, 2].map(|a| o[a] + t * d[a]);
                let surf = exact.nearest(p).0.abs() / voxel;
                (h.map(|h| (h.t - t).abs() / voxel), Some(surf), h.is_none())
            }
            (false, h) => (None, None, h.is_some()),
        })
        .collect();
    let one_sided = per.iter().filter(|p| p.2).count();
    SurfaceError {
        depth_voxels: Spread::of(per.iter().filter_map(|p| p.0).collect()),
        surface_voxels: Spread::of(per.iter().filter_map(|p| p.1).collect()),
        silhouette_pct: 100.0 * one_sided as f64 / hits.len().max(1) as f64,
    }
}

/// Build a scene in one form, timed.
pub fn build(scene: &Scene, threads: usize, form: Form) -> anyhow::Result<(Tree, f64)> {
    let t = Instant::now();
    let tree = scene
        .build(threads, Some(form), &|_| {})
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((tree, t.elapsed().as_secs_f64()))
}

fn mem(tree: &Tree, build_seconds: f64) -> Mem {
    let k = tree.kind_counts();
    Mem {
        bytes: tree.memory().total() as u64,
        disk_bytes: tree.to_bytes().len() as u64,
        leaves: k.leaves(),
        nodes: k.intermediate,
        build_seconds,
    }
}

/// What a row measurement needs besides the scene.
pub struct RowSetup<'a> {
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    pub reps: usize,
    pub spacing: u32,
    pub tolerance: u8,
    pub exact: Option<&'a Exact>,
    /// Where to write the images (`<prefix>-<column>.png`), if anywhere.
    pub images: Option<std::path::PathBuf>,
    pub progress: &'a dyn Fn(&str),
}

/// Measure one row.
pub fn row(scene: &Scene, s: &RowSetup<'_>) -> anyhow::Result<Row> {
    (s.progress)("build shell");
    let (shell, shell_s) = build(scene, s.threads, Form::Shell)?;
    (s.progress)("build volume");
    let (volume, volume_s) = build(scene, s.threads, Form::Volume)?;
    (s.progress)("memory");
    let shell_mem = mem(&shell, shell_s);
    let volume_mem = mem(&volume, volume_s);
    let tree = if scene.form() == Form::Volume {
        drop(shell);
        volume
    } else {
        drop(volume);
        shell
    };
    let cam = scene.view(&tree).with_size(s.width, s.height)?;
    let sh = scene.shading();
    let k = tree.kind_counts();
    let voxel = voxel_world(&tree);
    let exact = s.exact.filter(|e| e.matches_tree(&tree, EXACT_SAMPLES));
    let hits = exact.map(|e| {
        (s.progress)("exact spheres");
        exact_hits(e, &cam)
    });
    let mut columns: Vec<Column> = Vec::new();
    let mut full: Option<RenderedFrame> = None;
    let mut effective = 0;
    for (key, _) in COLUMNS {
        (s.progress)(key);
        let r = renderer(key, s.spacing, s.tolerance);
        let (f, one) = timed(&r, &tree, &cam, &sh, 1, s.reps, None)?;
        if key == "full" {
            effective = f.stats.effective_rays;
        }
        let all = match r {
            Renderer::Direct => None,
            _ => Some(timed(&r, &tree, &cam, &sh, s.threads, s.reps, Some(effective))?.1),
        };
        let reference = full.as_ref().unwrap_or(&f);
        let err = error(reference, &f, voxel)?;
        let (full_one, full_all) = columns.first().map_or((one.best(), all.map(|t| t.seconds)), |c| {
            (c.one.best(), c.all.map(|t| t.seconds))
        });
        let st = &f.stats;
        if let Some(dir) = &s.images {
            octree_render::write_png(&dir.join(format!("{key}.png")), f.width, f.height, &f.rgb)?;
        }
        columns.push(Column {
            key: key.to_string(),
            one,
            all,
            speedup_one: full_one / one.best(),
            speedup_all: all.zip(full_all).map(|(a, fa)| fa / a.seconds),
            rays: st.rays,
            fork_restarts: st.fork_restarts,
            fallbacks: st.fallbacks,
            interpolated: st.interpolated,
            nodes_per_ray: st.nodes_per_ray,
            error: err,
            exact_surface: hits
                .as_ref()
                .zip(exact)
                .map(|(h, e)| surface_error(&f, h, e, &cam, voxel)),
        });
        if key == "full" {
            full = Some(f);
        }
    }
    Ok(Row {
        depth: tree.depth(),
        boundary_voxels: k.boundary_voxel,
        boundary_terms: k.boundary_term,
        pixels: s.width as u64 * s.height as u64,
        effective_rays: effective,
        shell: shell_mem,
        volume: volume_mem,
        columns,
        exact_matches: s.exact.map(|_| exact.is_some()),
    })
}

/// One point of the speed-against-error sweep: one depth, one schedule.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    pub depth: u8,
    pub boundary_voxels: u64,
    pub build_seconds: f64,
    pub key: String,
    /// World edge of a voxel at this depth.
    pub voxel_world: f64,
    pub one: Timing,
    /// Nodes visited per traversal (frame statistics).
    pub nodes_per_ray: f64,
    pub surface: SurfaceError,
    /// Against full tracing at the same depth (a LOD node hit counts).
    pub leaf_mismatch_pct: f64,
    /// The image against full tracing's at the same depth.
    pub psnr_db: Option<f64>,
}

/// The schedules of the sweep.
pub const SWEEP_KEYS: [&str; 4] = ["full", "area", "area+colour", "exact"];
/// The schedules of the sweep run again on the tree with the surface
/// channel (hits on its planes).
pub const SURFACE_KEYS: [&str; 2] = ["full+surface", "exact+surface"];

/// One depth of the sweep: the [`SWEEP_KEYS`] schedules, then view-dependent
/// rendering (`LodSchedule`) at each of `lod` thresholds (pixels) on the
/// tree with its node aggregates, then full tracing of the tree truncated to
/// each of `max_depths` (`Tree::truncated`, what `--max-depth` renders).
/// Errors are against this depth's full tracing and the exact spheres; the
/// `depth` of a truncated point is the truncation's, `voxel_world` this
/// depth's voxel.
pub fn sweep_depth(
    scene: &Scene,
    s: &RowSetup<'_>,
    hits: &[Option<ExactHit>],
    lod: &[f64],
    max_depths: &[u8],
) -> anyhow::Result<Vec<SweepPoint>> {
    (s.progress)("build");
    let (tree, build_s) = build(scene, s.threads, scene.form())?;
    if let Some(e) = s.exact {
        check_exact(e, &tree)?;
    }
    let cam = scene.view(&tree).with_size(s.width, s.height)?;
    let sh = scene.shading();
    let voxel = voxel_world(&tree);
    let bv = tree.kind_counts().boundary_voxel;
    let mut out = Vec::new();
    let mut full: Option<RenderedFrame> = None;
    for key in SWEEP_KEYS {
        (s.progress)(key);
        let r = renderer(key, s.spacing, s.tolerance);
        let (f, one) = timed(&r, &tree, &cam, &sh, 1, s.reps, None)?;
        let e = full.as_ref().map(|g| error(g, &f, voxel)).transpose()?;
        out.push(SweepPoint {
            depth: tree.depth(),
            boundary_voxels: bv,
            build_seconds: build_s,
            key: key.to_string(),
            voxel_world: voxel,
            one,
            nodes_per_ray: f.stats.nodes_per_ray,
            surface: surface_error(&f, hits, s.exact.expect("the sweep has exact spheres"), &cam, voxel),
            leaf_mismatch_pct: e.map_or(0.0, |e| e.leaf_mismatch_pct),
            psnr_db: e.and_then(|e| e.psnr_db),
        });
        if key == "full" {
            full = Some(f);
        }
    }
    // The same depth with the sub-voxel surface channel: full tracing and
    // the exact schedule on the planes, errors against the same spheres.
    (s.progress)("surface channel");
    let mut def = serde_json::to_value(scene.def())?;
    super::config::set_path(&mut def, "channels.surface", serde_json::json!("Plane8"))?;
    let surfaced = Scene::from_def(serde_json::from_value(def)?, scene.file()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let (stree, sbuild) = build(&surfaced, s.threads, surfaced.form())?;
    let full_frame = full.as_ref().expect("full tracing ran first");
    for key in SURFACE_KEYS {
        (s.progress)(key);
        let r = renderer(key.trim_end_matches("+surface"), s.spacing, s.tolerance);
        let (f, one) = timed(&r, &stree, &cam, &sh, 1, s.reps, None)?;
        let e = error(full_frame, &f, voxel)?;
        out.push(SweepPoint {
            depth: stree.depth(),
            boundary_voxels: bv,
            build_seconds: sbuild,
            key: key.to_string(),
            voxel_world: voxel,
            one,
            nodes_per_ray: f.stats.nodes_per_ray,
            surface: surface_error(&f, hits, s.exact.expect("the sweep has exact spheres"), &cam, voxel),
            leaf_mismatch_pct: e.leaf_mismatch_pct,
            psnr_db: e.psnr_db,
        });
    }
    drop(stree);
    if lod.is_empty() && max_depths.is_empty() {
        return Ok(out);
    }
    (s.progress)("aggregates");
    let t = Instant::now();
    let depth = tree.depth();
    let tree = tree.with_aggregates(ColourFilter::Mean);
    let aggregates_s = t.elapsed().as_secs_f64();
    let full = full.expect("full tracing ran first");
    for &threshold in lod {
        let key = format!("lod {threshold} px");
        (s.progress)(&key);
        let r = Renderer::Traced(Box::new(LodSchedule { threshold }));
        let (f, one) = timed(&r, &tree, &cam, &sh, 1, s.reps, None)?;
        let e = error(&full, &f, voxel)?;
        out.push(SweepPoint {
            depth,
            boundary_voxels: bv,
            build_seconds: build_s + aggregates_s,
            key,
            voxel_world: voxel,
            one,
            nodes_per_ray: f.stats.nodes_per_ray,
            surface: surface_error(&f, hits, s.exact.expect("the sweep has exact spheres"), &cam, voxel),
            leaf_mismatch_pct: e.leaf_mismatch_pct,
            psnr_db: e.psnr_db,
        });
    }
    for &d in max_depths.iter().filter(|&&d| d < depth) {
        let key = format!("max-depth {d}");
        (s.progress)(&key);
        let t = Instant::now();
        let small = tree.truncated(d);
        let truncate_s = t.elapsed().as_secs_f64();
        let r = renderer("full", s.spacing, s.tolerance);
        let (f, one) = timed(&r, &small, &cam, &sh, 1, s.reps, None)?;
        // Leaf ids of a truncated tree number other leaves: only hit
        // against miss means anything, so the mismatch column counts those
        // (silhouette changes).
        let e = error(&full, &f, voxel)?;
        let c = compare(&full, &f)?;
        let silhouette_pct = 100.0 * c.hit_miss_mismatches.unwrap_or(0) as f64 / c.pixels.max(1) as f64;
        out.push(SweepPoint {
            depth: d,
            boundary_voxels: small.kind_counts().boundary_voxel,
            build_seconds: build_s + aggregates_s + truncate_s,
            key,
            voxel_world: voxel,
            one,
            nodes_per_ray: f.stats.nodes_per_ray,
            surface: surface_error(&f, hits, s.exact.expect("the sweep has exact spheres"), &cam, voxel),
            leaf_mismatch_pct: silhouette_pct,
            psnr_db: e.psnr_db,
        });
    }
    Ok(out)
}

/// One normal encoding of the memory-against-error comparison.
#[derive(Clone, Debug, Serialize)]
pub struct Encoding {
    pub encoding: String,
    pub depth: u8,
    pub boundary_voxels: u64,
    /// Bytes of the normal channel per boundary voxel.
    pub normal_bytes_per_voxel: f64,
    /// Bytes of the whole tree in memory per boundary voxel.
    pub bytes_per_voxel: f64,
    pub disk_bytes_per_voxel: f64,
    /// Stored normal against the exact normal of the ball nearest the
    /// voxel centre (what the builder encodes), degrees, every boundary
    /// voxel.
    pub stored_deg: Spread,
    /// Stored normal of the hit voxel against the exact normal at the
    /// exact hit of the same ray, degrees, every pixel where both hit within
    /// [`SAME_SURFACE`] voxels of each other along the ray.
    pub at_hits_deg: Spread,
    /// Pixels where both hit, and how many of them are within
    /// [`SAME_SURFACE`] voxels (`at_hits_deg.n`).
    pub both_hit: u64,
    /// Full-tracing frame time with this encoding, single thread.
    pub one: Timing,
    /// The shaded image against the F32x3 image.
    pub psnr_db: Option<f64>,
    pub max_channel_diff: u8,
    pub differing_pct: f64,
}

/// Voxel hit and exact hit count as the same surface within this many
/// voxels along the ray (a voxel diagonal).
pub const SAME_SURFACE: f64 = 1.75;

fn angle_deg(a: [f32; 3], b: [f64; 3]) -> f64 {
    let a = a.map(f64::from);
    let la = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if la == 0.0 {
        return 180.0;
    }
    let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / la;
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

pub fn encoding(
    name: &str,
    scene: &Scene,
    s: &RowSetup<'_>,
    exact: &Exact,
    hits: &[Option<ExactHit>],
    reference: Option<&RenderedFrame>,
) -> anyhow::Result<(Encoding, RenderedFrame)> {
    (s.progress)("build");
    let (tree, _) = build(scene, s.threads, scene.form())?;
    check_exact(exact, &tree)?;
    let bv = tree.kind_counts().boundary_voxel.max(1);
    let Some(normals) = tree.channels().normal.as_ref() else {
        anyhow::bail!("the tree has no normal channel");
    };
    (s.progress)("stored normals");
    let mut cells = Vec::new();
    tree.for_each_leaf(|cell, kind, leaf| {
        if kind == NodeKind::BoundaryVoxel {
            cells.push((cell, leaf));
        }
    });
    let frame = *tree.frame();
    let stored: Vec<f64> = cells
        .par_iter()
        .map(|(cell, leaf)| {
            let b = frame.cell_to_world(cell);
            let p = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
            angle_deg(normals.get(*leaf as usize), exact.nearest_normal(p))
        })
        .collect();
    (s.progress)("render");
    let cam = scene.view(&tree).with_size(s.width, s.height)?;
    let sh = scene.shading();
    let (f, one) = timed(&renderer("full", s.spacing, 0), &tree, &cam, &sh, 1, s.reps, None)?;
    let ids = f.ids.as_deref().unwrap_or(&[]);
    let depth = f.depth.as_deref().unwrap_or(&[]);
    let voxel = voxel_world(&tree);
    // Only where the voxel hit and the exact hit are the same surface (within
    // a voxel diagonal along the ray): a grazing ray's exact hit lies on
    // whatever is behind, and its normal says nothing about the encoding.
    let at_hits: Vec<f64> = hits
        .iter()
        .zip(ids)
        .zip(depth)
        .filter_map(|((h, &id), &t)| match (h, id != MISS) {
            (Some(h), true) if (h.t - t as f64).abs() <= SAME_SURFACE * voxel => {
                Some(angle_deg(normals.get(id as usize), h.normal))
            }
            _ => None,
        })
        .collect();
    let cmp = reference.map(|r| compare(r, &f)).transpose()?;
    let m = tree.memory();
    Ok((
        Encoding {
            encoding: name.to_string(),
            depth: tree.depth(),
            boundary_voxels: bv,
            normal_bytes_per_voxel: m.normal as f64 / bv as f64,
            bytes_per_voxel: m.total() as f64 / bv as f64,
            disk_bytes_per_voxel: tree.to_bytes().len() as f64 / bv as f64,
            stored_deg: Spread::of(stored),
            at_hits_deg: Spread::of(at_hits),
            both_hit: hits
                .iter()
                .zip(ids)
                .filter(|(h, id)| h.is_some() && **id != MISS)
                .count() as u64,
            one,
            psnr_db: cmp.and_then(|c| c.psnr_db),
            max_channel_diff: cmp.map_or(0, |c| c.max_channel_diff),
            differing_pct: cmp.map_or(0.0, |c| c.differing_pct),
        },
        f,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_cpu_moves_with_work() {
        let Some(a) = thread_cpu() else { return };
        let mut x = 0u64;
        let t = Instant::now();
        while t.elapsed().as_secs_f64() < 0.05 {
            x = x.wrapping_add(std::hint::black_box(1));
        }
        let b = thread_cpu().unwrap();
        assert!(b > a && x > 0, "{a} {b}");
    }

    #[test]
    fn spread_percentile() {
        let s = Spread::of((1..=100).map(f64::from).collect());
        assert_eq!((s.n, s.p50, s.p99, s.max), (100, 50.0, 99.0, 100.0));
        assert!((s.mean - 50.5).abs() < 1e-12);
        assert_eq!(Spread::of(vec![]).n, 0);
    }
}
