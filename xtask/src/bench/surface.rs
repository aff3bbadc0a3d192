//! `cargo xtask surface-error`: what the sub-voxel surface channel buys and
//! costs (issue 13), against each scene's exact surface.
//!
//! Per scene and depth the scene is built once with `channels.surface:
//! Some(Plane8)` and rendered with full tracing, and with the exact
//! schedule, one thread, the surface test on and off, interleaved, fastest
//! of `--reps`. The hits of every 4th pixel in x and y are compared with a
//! reference computed here in f64:
//! - **blobs** (iso512): the first crossing of the trilinear interpolant of
//!   the same `f32` samples along the ray: a walk over the sample cells
//!   that skips cells whose eight corners lie on one side (trilinear values
//!   stay between them), marching the others at 1/16 of a sample spacing
//!   and bisecting the first sign change (60 halvings);
//!   the same for the trilinear interpolant of a volume's own samples
//!   (`mri`: the NIfTI fixture; `ct`: the CT phantom), the isosurface
//!   solid's definition;
//! - **molecules and spheres**: the exact first hit of the balls.
//!
//! Errors are along the ray in voxels of the scene's depth (for iso512 at
//! depth 9 one voxel is one sample spacing, 1/512): mean, p50, p90, p99 over
//! the sampled pixels where both hit; silhouette mismatches are the share
//! of sampled pixels where exactly one of the two hits.
//!
//! Output: one markdown table on stdout and in
//! `target/surface-error/report.md`, the numbers in `report.json`.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, bail};
use octree_core::{Form, MAX_DEPTH, Tree};
use octree_render::{Camera, ExactSchedule, FullSchedule, RenderOptions, RenderedFrame, Schedule, Shading, render};
use octree_scene::{Scene, Source};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::{Map, json};

use super::config;
use super::measure::{Spread, voxel_world};
use super::spheres;

const HELP: &str = "usage: cargo xtask surface-error [--quick] [--scenes LIST] [--depths LIST] [--reps N]

The sub-voxel surface channel's depth error and silhouette mismatches
against each scene's exact surface, with and without it, beside frame time
(1 thread, full and exact schedules) and memory per boundary voxel.

  --scenes LIST   comma-separated: iso512, molecule, mri, ct (default iso512,molecule)
  --depths LIST   comma-separated depths (default 8,9,10)
  --reps N        timed repetitions per frame, fastest kept (default 3)
  --quick         iso512 at 128 samples, depths 6,7, 400x300, one repetition";

struct Args {
    scenes: Vec<String>,
    depths: Vec<u8>,
    reps: usize,
    quick: bool,
}

fn parse(args: &[&str]) -> anyhow::Result<Args> {
    let mut a = Args {
        scenes: vec!["iso512".into(), "molecule".into()],
        depths: vec![8, 9, 10],
        reps: 3,
        quick: false,
    };
    let mut it = args.iter();
    while let Some(&arg) = it.next() {
        let mut value = || it.next().copied().with_context(|| format!("{arg} needs a value"));
        match arg {
            "--scenes" => a.scenes = value()?.split(',').map(|s| s.trim().to_string()).collect(),
            "--depths" => {
                a.depths = value()?
                    .split(',')
                    .map(|s| {
                        s.trim()
                            .parse::<u8>()
                            .with_context(|| format!("--depths: `{s}` is not a depth"))
                    })
                    .collect::<Result<_, _>>()?;
                if let Some(d) = a.depths.iter().find(|d| !(1..=MAX_DEPTH).contains(*d)) {
                    bail!("--depths: {d} is outside 1..={MAX_DEPTH}");
                }
            }
            "--reps" => {
                a.reps = value()?.parse().context("--reps: not a count")?;
                if a.reps == 0 {
                    bail!("--reps must be at least 1");
                }
            }
            "--quick" => a.quick = true,
            other => bail!("unknown option `{other}`\n\n{HELP}"),
        }
    }
    if a.quick {
        a.depths = vec![6, 7];
        a.reps = 1;
        a.scenes.retain(|s| s == "iso512");
    }
    Ok(a)
}

pub fn run(args: &[&str]) -> anyhow::Result<()> {
    if args.iter().any(|a| *a == "-h" || *a == "--help") {
        println!("{HELP}");
        return Ok(());
    }
    let a = parse(args)?;
    if cfg!(debug_assertions) && std::env::var_os("XTASK_BENCH_IN_RELEASE").is_none() {
        return super::reexec_release("surface-error", args);
    }
    let root = crate::workspace_root();
    let mut rows = Vec::new();
    for name in &a.scenes {
        let file = match name.as_str() {
            "iso512" => "fixtures/scenes/iso512.ron",
            "molecule" => "fixtures/scenes/molecule.ron",
            "mri" => "fixtures/scenes/mri.ron",
            "ct" => "fixtures/scenes/ct.ron",
            other => bail!("--scenes: unknown scene `{other}` (iso512, molecule, mri, ct)"),
        };
        for &d in &a.depths {
            eprintln!("surface-error: {name} depth {d}");
            rows.push(measure(&root, name, &root.join(file), d, &a)?);
        }
    }
    let md = table(&rows);
    println!("{md}");
    let out = super::target_dir(&root).join("surface-error");
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::write(out.join("report.md"), &md)?;
    std::fs::write(out.join("report.json"), serde_json::to_string_pretty(&rows)?)?;
    eprintln!("surface-error: wrote {}", out.join("report.md").display());
    Ok(())
}

/// The error of one set of hits against the reference.
#[derive(Clone, Copy, Debug, Serialize)]
struct HitError {
    depth_voxels: Spread,
    mean_voxels: f64,
    silhouette_pct: f64,
}

#[derive(Debug, Serialize)]
struct Row {
    scene: String,
    depth: u8,
    boundary_voxels: u64,
    /// Bytes per boundary voxel in memory, without and with the channel.
    bytes_per_voxel: (f64, f64),
    build_seconds: f64,
    /// Fastest frame seconds: full off, full on, exact off, exact on.
    seconds: [f64; 4],
    voxel_hits: HitError,
    surface_hits: HitError,
    /// Leaf mismatches of exact against full, surface test on.
    exact_mismatches: usize,
    sampled_rays: usize,
}

fn measure(root: &Path, name: &str, path: &Path, depth: u8, a: &Args) -> anyhow::Result<Row> {
    let mut o = Map::new();
    o.insert("depth".into(), json!(depth));
    o.insert("channels.surface".into(), json!("Plane8"));
    if a.quick {
        o.insert("image.width".into(), json!(400));
        o.insert("image.height".into(), json!(300));
        if name == "iso512" {
            o.insert("source.Blobs.samples".into(), json!(128));
        }
    }
    let scene = config::load_scene(path, &[&o])?;
    let t0 = Instant::now();
    let tree = scene
        .build(2, Some(Form::Shell), &|_| {})
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let build_seconds = t0.elapsed().as_secs_f64();
    let cam = scene.view(&tree);
    let sh = scene.shading();
    let reference = Reference::of(root, path, &scene, &tree)?;

    let full = FullSchedule;
    let exact = ExactSchedule::new(octree_render::EXACT_BLOCK);
    let runs: [(&dyn Schedule, bool); 4] = [(&full, false), (&full, true), (&exact, false), (&exact, true)];
    let mut best = [f64::INFINITY; 4];
    let mut frames: Vec<Option<RenderedFrame>> = vec![None, None, None, None];
    for _ in 0..a.reps {
        for (k, (s, surface)) in runs.iter().enumerate() {
            let f = frame(&tree, &cam, &sh, *s, *surface)?;
            best[k] = best[k].min(f.stats.seconds);
            frames[k] = Some(f);
        }
    }
    let mut frames = frames.into_iter().map(|f| f.expect("every frame ran"));
    let (off, on, _, exact_on) = (
        frames.next().expect("4"),
        frames.next().expect("4"),
        frames.next(),
        frames.next().expect("4"),
    );
    let exact_mismatches = on
        .ids
        .as_ref()
        .zip(exact_on.ids.as_ref())
        .map_or(0, |(x, y)| x.iter().zip(y).filter(|(p, q)| p != q).count());

    let voxel = voxel_world(&tree);
    let pixels: Vec<(u32, u32)> = (0..cam.height())
        .step_by(4)
        .flat_map(|y| (0..cam.width()).step_by(4).map(move |x| (x, y)))
        .collect();
    let want: Vec<Option<f64>> = pixels
        .par_iter()
        .map(|&(x, y)| {
            let r = cam.ray(x, y);
            reference.first_hit(r.origin(), r.dir())
        })
        .collect();
    let err = |f: &RenderedFrame| -> HitError {
        let depth = f.depth.as_deref().expect("depth kept");
        let w = cam.width() as usize;
        let mut d = Vec::new();
        let mut one_sided = 0usize;
        for (k, &(x, y)) in pixels.iter().enumerate() {
            let t = depth[y as usize * w + x as usize] as f64;
            match (t.is_finite(), want[k]) {
                (true, Some(r)) => d.push((t - r).abs() / voxel),
                (false, None) => {}
                _ => one_sided += 1,
            }
        }
        let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
        HitError {
            depth_voxels: Spread::of(d),
            mean_voxels: mean,
            silhouette_pct: 100.0 * one_sided as f64 / pixels.len().max(1) as f64,
        }
    };
    let k = tree.kind_counts();
    let m = tree.memory();
    let bv = k.boundary_voxel.max(1) as f64;
    Ok(Row {
        scene: name.to_string(),
        depth,
        boundary_voxels: k.boundary_voxel,
        bytes_per_voxel: ((m.total() - m.surface) as f64 / bv, m.total() as f64 / bv),
        build_seconds,
        seconds: best,
        voxel_hits: err(&off),
        surface_hits: err(&on),
        exact_mismatches,
        sampled_rays: pixels.len(),
    })
}

fn frame(tree: &Tree, cam: &Camera, sh: &Shading, s: &dyn Schedule, surface: bool) -> anyhow::Result<RenderedFrame> {
    let o = RenderOptions {
        threads: 1,
        want_depth: true,
        want_ids: true,
        surface,
        simd: None,
    };
    Ok(render(tree, cam, sh, s, &o)?)
}

fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| scene | depth | hits | mean | p50 | p90 | p99 | silhouette | full s | exact s | bytes/voxel | exact mismatches |\n\
         |---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        for (label, e, full, exact, bytes) in [
            ("voxel", &r.voxel_hits, r.seconds[0], r.seconds[2], r.bytes_per_voxel.0),
            (
                "surface",
                &r.surface_hits,
                r.seconds[1],
                r.seconds[3],
                r.bytes_per_voxel.1,
            ),
        ] {
            let p = &e.depth_voxels;
            s.push_str(&format!(
                "| {} | {} | {label} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} % | {:.3} | {:.3} | {:.2} | {} |\n",
                r.scene,
                r.depth,
                e.mean_voxels,
                p.p50,
                p.p90,
                p.p99,
                e.silhouette_pct,
                full,
                exact,
                bytes,
                if label == "surface" {
                    r.exact_mismatches.to_string()
                } else {
                    String::new()
                }
            ));
        }
    }
    s.push_str(&format!(
        "\nErrors along the ray in voxels of each depth, every 4th pixel in x and y ({} rays per row); \
         frame seconds fastest of the repetitions, 1 thread; full s with the surface test is at most {:.2}x \
         the same render without it here.\n",
        rows.first().map_or(0, |r| r.sampled_rays),
        rows.iter().map(|r| r.seconds[1] / r.seconds[0]).fold(0.0, f64::max)
    ));
    s
}

/// A scene's exact surface, for first hits along world rays.
enum Reference {
    /// The trilinear interpolant of a grid of samples (the isosurface
    /// solid's own definition, `octree_sources::field`).
    Trilinear(Samples),
    /// The exact balls.
    Balls(spheres::Exact),
}

/// A grid of samples and its solid side: `sign * (value - iso) > 0`.
struct Samples {
    dims: [usize; 3],
    origin: [f64; 3],
    spacing: [f64; 3],
    v: Vec<f32>,
    iso: f64,
    sign: f64,
}

impl Samples {
    fn of(g: &octree_sources::field::Grid, iso: f64, side: octree_scene::SideDef) -> Samples {
        Samples {
            dims: g.dims(),
            origin: g.origin(),
            spacing: g.spacing(),
            v: g.values().to_vec(),
            iso,
            sign: if side == octree_scene::SideDef::Below {
                -1.0
            } else {
                1.0
            },
        }
    }
}

impl Reference {
    fn of(root: &Path, path: &Path, scene: &Scene, tree: &Tree) -> anyhow::Result<Reference> {
        let dir = path.parent().unwrap_or(root);
        match &scene.def().source {
            Source::Blobs(b) => {
                let g = octree_sources::blobs::blobs(b.samples);
                return Ok(Reference::Trilinear(Samples::of(
                    &g,
                    b.iso,
                    octree_scene::SideDef::Above,
                )));
            }
            Source::CtPhantom(c) if c.clip.is_none() => {
                let g = octree_sources::phantom::ct_phantom(c.samples);
                return Ok(Reference::Trilinear(Samples::of(&g, c.iso, c.side)));
            }
            Source::Volume(v) if v.clip.is_none() => {
                if let octree_scene::VolumeFile::Nifti(p) = &v.file {
                    let vol = octree_sources::nifti::read_nifti(dir.join(p)).map_err(|e| anyhow::anyhow!("{e}"))?;
                    if vol.grid.mask().is_none() {
                        return Ok(Reference::Trilinear(Samples::of(&vol.grid, v.iso, v.side)));
                    }
                }
            }
            _ => {}
        }
        let v = serde_json::to_value(&scene.def().source)?;
        match spheres::from_scene(&v, dir, root).map_err(anyhow::Error::msg)? {
            Some(e) if e.matches_tree(tree, 64) => Ok(Reference::Balls(e)),
            _ => bail!("{}: no exact surface known for this scene", path.display()),
        }
    }

    fn first_hit(&self, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
        match self {
            Reference::Balls(e) => e.first_hit(o, d).map(|h| h.t),
            Reference::Trilinear(g) => trilinear_hit(g, o, d),
        }
    }
}

/// The first `t >= 0` where the trilinear interpolant of the samples is on
/// the solid side along `o + t d` (world units).
fn trilinear_hit(g: &Samples, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    let dims = g.dims;
    // Grid coordinates: sample i at u = i; the same `t`.
    let go = [0, 1, 2].map(|a| (o[a] - g.origin[a]) / g.spacing[a]);
    let gd = [0, 1, 2].map(|a| d[a] / g.spacing[a]);
    let hi = dims.map(|n| (n - 1) as f64);
    // The ray's span inside the sample box.
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if gd[a] == 0.0 {
            if go[a] < 0.0 || go[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (x, y) = ((0.0 - go[a]) / gd[a], (hi[a] - go[a]) / gd[a]);
        t0 = t0.max(x.min(y));
        t1 = t1.min(x.max(y));
    }
    if t0 > t1 {
        return None;
    }
    let at = |i: usize, j: usize, k: usize| g.sign * (g.v[i + dims[0] * (j + dims[1] * k)] as f64 - g.iso);
    let f = |t: f64| -> f64 {
        let u = [0, 1, 2].map(|a| (go[a] + t * gd[a]).clamp(0.0, hi[a]));
        let c = [0, 1, 2].map(|a| (u[a].floor() as usize).min(dims[a] - 2));
        let w = [0, 1, 2].map(|a| u[a] - c[a] as f64);
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let (x, y, z) = (c[0], c[1], c[2]);
        let x00 = lerp(at(x, y, z), at(x + 1, y, z), w[0]);
        let x10 = lerp(at(x, y + 1, z), at(x + 1, y + 1, z), w[0]);
        let x01 = lerp(at(x, y, z + 1), at(x + 1, y, z + 1), w[0]);
        let x11 = lerp(at(x, y + 1, z + 1), at(x + 1, y + 1, z + 1), w[0]);
        lerp(lerp(x00, x10, w[1]), lerp(x01, x11, w[1]), w[2])
    };
    // Walk the sample cells (Amanatides-Woo) from t0; a step of 1/16 of the
    // smallest spacing in grid units.
    let len = (gd[0] * gd[0] + gd[1] * gd[1] + gd[2] * gd[2]).sqrt();
    let step_t = 1.0 / 16.0 / len;
    let p = [0, 1, 2].map(|a| (go[a] + t0 * gd[a]).clamp(0.0, hi[a]));
    let mut cell = [0, 1, 2].map(|a| (p[a].floor() as i64).min(dims[a] as i64 - 2));
    let dir_step = gd.map(|c| if c > 0.0 { 1i64 } else { -1 });
    let delta = gd.map(|c| if c == 0.0 { f64::INFINITY } else { 1.0 / c.abs() });
    let mut next = [0.0f64; 3];
    for a in 0..3 {
        next[a] = if gd[a] == 0.0 {
            f64::INFINITY
        } else {
            let b = if gd[a] > 0.0 { cell[a] + 1 } else { cell[a] } as f64;
            (b - go[a]) / gd[a]
        };
    }
    let mut tc = t0;
    loop {
        let t_exit = next[0].min(next[1]).min(next[2]).min(t1);
        let (x, y, z) = (cell[0] as usize, cell[1] as usize, cell[2] as usize);
        let corners = [
            at(x, y, z),
            at(x + 1, y, z),
            at(x, y + 1, z),
            at(x + 1, y + 1, z),
            at(x, y, z + 1),
            at(x + 1, y, z + 1),
            at(x, y + 1, z + 1),
            at(x + 1, y + 1, z + 1),
        ];
        // Trilinear values stay between the corners': a cell with no
        // corner on the solid side holds no crossing.
        if corners.iter().any(|&c| c > 0.0) {
            let mut ta = tc;
            if f(ta) > 0.0 {
                return Some(ta);
            }
            while ta < t_exit {
                let tb = (ta + step_t).min(t_exit);
                if f(tb) > 0.0 {
                    let (mut lo, mut hi_t) = (ta, tb);
                    for _ in 0..60 {
                        let m = 0.5 * (lo + hi_t);
                        if f(m) > 0.0 { hi_t = m } else { lo = m }
                    }
                    return Some(hi_t);
                }
                ta = tb;
            }
        }
        if t_exit >= t1 {
            return None;
        }
        let a = (0..3).min_by(|&i, &j| next[i].total_cmp(&next[j])).expect("three axes");
        cell[a] += dir_step[a];
        if cell[a] < 0 || cell[a] > dims[a] as i64 - 2 {
            return None;
        }
        tc = next[a];
        next[a] += delta[a];
    }
}
