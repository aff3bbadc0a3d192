//! `cargo xtask bench-scenes`: the paper's Table 1 on this machine (design
//! section 5), with the error of every speed-up against full tracing, the
//! memory of both forms, the float traversal beside the integer one, the
//! molecule's depth error against its exact spheres at several depths, and
//! the normal encodings' memory against their error.
//!
//! The rows are listed in `benches/scenes/rows.json` (see `config`); a row
//! whose scene file does not exist yet is reported as skipped. Output goes
//! to `target/bench-scenes/` (`--quick`: `target/bench-scenes/quick/`):
//! `report.md`, `report.json`, `images/<row>/<column>.png`,
//! `speed-vs-error.svg`.
//!
//! Exit status: non-zero when a row fails (a scene that exists but does not
//! load, build or render) or when the exact schedule, which claims equality
//! with full tracing, differs from it in any pixel's hit leaf. Never on a
//! time.

mod config;
mod machine;
mod measure;
mod paper;
mod plot;
mod report;
mod spheres;
pub mod surface;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use octree_render::RenderedFrame;
use octree_scene::Scene;
use serde_json::{Map, Value};

use config::{RowDef, SweepDef};
use measure::RowSetup;
use report::{NormalsOutcome, RowOutcome, Run, Status, SweepOutcome};
use spheres::Exact;

pub const HELP: &str = "usage: cargo xtask bench-scenes [options]

Renders the scenes of benches/scenes/rows.json with every schedule (full,
linear, area, area + colour, exact, direct, float), one thread and all
threads, and writes target/bench-scenes/{report.md, report.json, images/,
speed-vs-error.svg}. Rows whose scene file does not exist are skipped.

options:
  --quick            small subset at low resolution (CI smoke test); writes
                     to target/bench-scenes/quick/
  --rows PATTERN     only rows whose name matches (comma-separated; `*` is a
                     wildcard, otherwise a substring); the sweeps are rows
                     named molecule-depths and molecule-normals
  --threads N        threads of the all-thread figures and of the builds
                     (default: every core)
  --width W          image width (default 1600, --quick 320)
  --height H         image height (default 1200, --quick 240)
  --reps N           timed runs per cell, the fastest counts (default 3,
                     --quick 1)
  --baseline FILE    compare with an earlier report.json: ratio per cell
  --out DIR          output folder instead of target/bench-scenes[/quick]
  --no-images        do not write the PNGs

Fails (exit 1) on a scene that exists but cannot be measured, or on any
leaf mismatch of the exact schedule; never on a time.";

/// Parsed command line.
#[derive(Debug, Default)]
struct Args {
    quick: bool,
    rows: Option<String>,
    threads: Option<usize>,
    width: Option<u32>,
    height: Option<u32>,
    reps: Option<usize>,
    baseline: Option<PathBuf>,
    out: Option<PathBuf>,
    no_images: bool,
}

fn parse(args: &[&str]) -> anyhow::Result<Args> {
    let mut a = Args::default();
    let mut it = args.iter();
    while let Some(&arg) = it.next() {
        let (flag, inline) = match arg.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f, Some(v.to_string())),
            _ => (arg, None),
        };
        let mut value = || -> anyhow::Result<String> {
            match &inline {
                Some(v) => Ok(v.clone()),
                None => it
                    .next()
                    .map(|s| s.to_string())
                    .with_context(|| format!("{flag} needs a value")),
            }
        };
        fn num<T: std::str::FromStr>(flag: &str, v: String) -> anyhow::Result<T> {
            v.parse()
                .ok()
                .with_context(|| format!("{flag}: `{v}` is not a valid number"))
        }
        match flag {
            "--quick" => a.quick = true,
            "--no-images" => a.no_images = true,
            "--rows" => a.rows = Some(value()?),
            "--threads" => a.threads = Some(num(flag, value()?)?),
            "--width" => a.width = Some(num(flag, value()?)?),
            "--height" => a.height = Some(num(flag, value()?)?),
            "--reps" => a.reps = Some(num(flag, value()?)?),
            "--baseline" => a.baseline = Some(PathBuf::from(value()?)),
            "--out" => a.out = Some(PathBuf::from(value()?)),
            "-h" | "--help" => bail!("{HELP}"),
            other => bail!("bench-scenes: unknown option `{other}`\n\n{HELP}"),
        }
    }
    if a.threads == Some(0) || a.reps == Some(0) || a.width == Some(0) || a.height == Some(0) {
        bail!("--threads, --reps, --width and --height must be at least 1");
    }
    Ok(a)
}

/// Entry point of the subcommand.
pub fn run(args: &[&str]) -> anyhow::Result<()> {
    if args.iter().any(|a| *a == "-h" || *a == "--help") {
        println!("{HELP}");
        return Ok(());
    }
    let a = parse(args)?;
    // Timings of an unoptimised build mean nothing: run the release build.
    if cfg!(debug_assertions) && std::env::var_os("XTASK_BENCH_IN_RELEASE").is_none() {
        return reexec_release("bench-scenes", args);
    }
    bench(&a, args)
}

/// Run `cargo xtask COMMAND ARGS` again from the release build (timings of
/// an unoptimised build mean nothing), exiting with its status on failure.
fn reexec_release(command: &str, args: &[&str]) -> anyhow::Result<()> {
    eprintln!("{command}: building and running the release build of xtask");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = std::process::Command::new(cargo)
        .args(["run", "--release", "--quiet", "-p", "xtask", "--", command])
        .args(args)
        .env("XTASK_BENCH_IN_RELEASE", "1")
        .current_dir(crate::workspace_root())
        .status()
        .context("cannot start cargo")?;
    if status.success() {
        Ok(())
    } else {
        // The child printed its own error.
        std::process::exit(status.code().unwrap_or(1));
    }
}

fn target_dir(root: &Path) -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) => {
            let d = PathBuf::from(d);
            if d.is_absolute() { d } else { root.join(d) }
        }
        None => root.join("target"),
    }
}

/// Progress across the rows (stderr; drawn only on a terminal).
struct Progress {
    bar: ProgressBar,
}

impl Progress {
    fn new(len: u64) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        let style =
            ProgressStyle::with_template("{prefix:>18} [{bar:30.cyan/blue}] {pos}/{len} {elapsed_precise} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
        bar.set_style(style);
        Progress { bar }
    }

    fn start(&self, name: &str) {
        self.bar.set_prefix(name.to_string());
        self.bar.set_message("");
    }

    fn phase(&self, p: &str) {
        self.bar.set_message(p.to_string());
    }

    /// One finished item, with a line that stays (stdout when not a TTY).
    fn done(&self, line: &str) {
        if self.bar.is_hidden() {
            println!("{line}");
        } else {
            self.bar.println(line);
        }
        self.bar.inc(1);
    }
}

fn bench(a: &Args, raw: &[&str]) -> anyhow::Result<()> {
    let started = Instant::now();
    let root = crate::workspace_root();
    let cfg = config::load(&root)?;
    let base = if a.quick { &cfg.quick } else { &cfg.full };
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let width = a.width.unwrap_or(base.width);
    let height = a.height.unwrap_or(base.height);
    let reps = a.reps.unwrap_or(base.reps);
    let out = a.out.clone().unwrap_or_else(|| {
        let t = target_dir(&root).join("bench-scenes");
        if a.quick { t.join("quick") } else { t }
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let baseline = a
        .baseline
        .as_ref()
        .map(|p| -> anyhow::Result<Value> {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{}: not a report.json", p.display()))
        })
        .transpose()?;

    let selected = |name: &str| a.rows.as_deref().is_none_or(|p| config::matches(p, name));
    let rows: Vec<&RowDef> = cfg
        .rows
        .iter()
        .filter(|r| {
            if a.quick {
                r.quick || r.quick_only
            } else {
                !r.quick_only
            }
        })
        .filter(|r| selected(&r.name))
        .collect();
    let sweep_name = "molecule-depths";
    let normals_name = "molecule-normals";
    let depths = if a.quick {
        &cfg.speed_vs_error.quick_depths
    } else {
        &cfg.speed_vs_error.depths
    };
    let run_sweep = selected(sweep_name);
    let run_normals = selected(normals_name);
    let total = rows.len() as u64 + if run_sweep { depths.len() as u64 } else { 0 } + if run_normals { 3 } else { 0 };
    let progress = Progress::new(total.max(1));

    let mut run = Run {
        machine: machine::probe(&root, threads),
        settings: report::Settings {
            quick: a.quick,
            width,
            height,
            threads,
            reps,
            spacing: base.spacing,
            colour_tolerance: base.colour_tolerance,
            rows_pattern: a.rows.clone(),
            command: std::iter::once("cargo xtask bench-scenes")
                .chain(raw.iter().copied())
                .collect::<Vec<_>>()
                .join(" "),
        },
        rows: Vec::new(),
        sweep: None,
        normals: None,
        failures: Vec::new(),
        wall_seconds: 0.0,
    };

    for def in rows {
        progress.start(&def.name);
        let o = measure_row(&root, def, a, &out, width, height, threads, reps, base, &progress);
        let line = match (&o.status, &o.row) {
            (Status::Ok, Some(r)) => {
                let full = &r.columns[0];
                let pick = |k: &str| r.columns.iter().find(|c| c.key == k);
                let exact = pick("exact").map_or(0, |c| c.error.leaf_mismatches);
                if exact > 0 {
                    run.failures.push(format!(
                        "{}: the exact schedule differs from full tracing in {exact} pixel(s)",
                        def.name
                    ));
                }
                format!(
                    "{:<12} {:>9} bv  full {:.3} CPU s ({:.2} us/ray)  area+colour x{:.2}  exact x{:.2} ({} mismatches)  direct x{:.2}  float x{:.2}",
                    def.name,
                    r.boundary_voxels,
                    full.one.best(),
                    full.one.best_us(),
                    pick("area+colour").map_or(0.0, |c| c.speedup_one),
                    pick("exact").map_or(0.0, |c| c.speedup_one),
                    exact,
                    pick("direct").map_or(0.0, |c| c.speedup_one),
                    pick("float").map_or(0.0, |c| c.speedup_one),
                )
            }
            (Status::Skipped, _) => format!("{:<12} skipped: {}", def.name, o.reason.as_deref().unwrap_or("")),
            _ => {
                run.failures
                    .push(format!("{}: {}", def.name, o.reason.as_deref().unwrap_or("failed")));
                format!("{:<12} FAILED: {}", def.name, o.reason.as_deref().unwrap_or(""))
            }
        };
        run.rows.push(o);
        progress.done(&line);
    }

    let mut sweep_frames: Option<Vec<Option<spheres::ExactHit>>> = None;
    if run_sweep {
        progress.start(sweep_name);
        let (o, hits) = sweep(
            &root,
            &cfg.speed_vs_error,
            a.quick,
            depths,
            width,
            height,
            threads,
            reps,
            base,
            &progress,
        );
        if let Some(why) = &o.skipped {
            if why.starts_with("failed") {
                run.failures.push(format!("{sweep_name}: {why}"));
            }
            progress.done(&format!("{sweep_name:<12} skipped: {why}"));
            for _ in 1..depths.len() {
                progress.bar.inc(1);
            }
        }
        sweep_frames = hits;
        if !o.points.is_empty() {
            write_plot(&out, &o)?;
        }
        run.sweep = Some(o);
    }
    if run_normals {
        progress.start(normals_name);
        let o = normals(
            &root,
            &cfg.normals,
            a.quick,
            width,
            height,
            threads,
            reps,
            base,
            &progress,
            sweep_frames,
        );
        if let Some(why) = &o.skipped {
            if why.starts_with("failed") {
                run.failures.push(format!("{normals_name}: {why}"));
            }
            progress.done(&format!("{normals_name:<12} skipped: {why}"));
            progress.bar.inc(2);
        }
        run.normals = Some(o);
    }
    progress.bar.finish_and_clear();

    run.machine.load_end = machine::load_average();
    run.wall_seconds = started.elapsed().as_secs_f64();
    let json = report::to_json(&run);
    let baseline_text = baseline.as_ref().map(|b| report::baseline(&json, b));
    let baseline_summary = baseline.as_ref().map(|b| report::baseline_summary(&json, b));
    std::fs::write(out.join("report.json"), serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("cannot write {}", out.join("report.json").display()))?;
    std::fs::write(
        out.join("report.md"),
        report::to_markdown(&run, baseline_summary.as_deref()),
    )
    .with_context(|| format!("cannot write {}", out.join("report.md").display()))?;
    if let Some(t) = &baseline_text {
        std::fs::write(out.join("baseline.txt"), t)
            .with_context(|| format!("cannot write {}", out.join("baseline.txt").display()))?;
        print!("{t}");
    }
    let skipped = run.rows.iter().filter(|o| matches!(o.status, Status::Skipped)).count();
    println!(
        "bench-scenes: {} row(s) measured, {skipped} skipped, {} failure(s), {:.0} s; report in {}",
        run.rows.iter().filter(|o| o.row.is_some()).count(),
        run.failures.len(),
        run.wall_seconds,
        out.join("report.md").display()
    );
    if !run.failures.is_empty() {
        bail!("bench-scenes failed:\n  {}", run.failures.join("\n  "));
    }
    Ok(())
}

/// Measure one configured row (never fails: the outcome says what went wrong).
#[allow(clippy::too_many_arguments)]
fn measure_row(
    root: &Path,
    def: &RowDef,
    a: &Args,
    out: &Path,
    width: u32,
    height: u32,
    threads: usize,
    reps: usize,
    base: &config::Settings,
    progress: &Progress,
) -> RowOutcome {
    let mut o = RowOutcome {
        name: def.name.clone(),
        label: def.label.clone(),
        depth_label: def.depth_label.clone().unwrap_or_default(),
        scene: def.scene.join(" | "),
        status: Status::Skipped,
        reason: None,
        note: def.note.clone(),
        exact: None,
        row: None,
    };
    let Some((rel, path)) = config::find_scene(root, &def.scene) else {
        o.reason = Some(format!(
            "scene not available yet (none of {} exists)",
            def.scene.join(", ")
        ));
        return o;
    };
    o.scene = rel;
    let result = (|| -> anyhow::Result<()> {
        let empty = Map::new();
        let quick_set = if a.quick { &def.quick_set } else { &empty };
        let scene = config::load_scene(&path, &[&def.set, quick_set])?;
        o.depth_label = depth_label(&scene);
        let exact = exact_of(root, &path, &scene)?;
        o.exact = exact.as_ref().map(|e| e.origin.clone());
        let images = (!a.no_images).then(|| out.join("images").join(&def.name));
        if let Some(d) = &images {
            std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
        }
        let phase = |p: &str| progress.phase(p);
        let s = RowSetup {
            width,
            height,
            threads,
            reps,
            spacing: base.spacing,
            tolerance: base.colour_tolerance,
            exact: exact.as_ref(),
            images,
            progress: &phase,
        };
        let row = measure::row(&scene, &s)?;
        if row.exact_matches == Some(false) {
            o.exact = o
                .exact
                .take()
                .map(|e| format!("{e}, which do not match the tree: not compared"));
        }
        o.row = Some(row);
        Ok(())
    })();
    match result {
        Ok(()) => o.status = Status::Ok,
        Err(e) => {
            o.status = Status::Failed;
            o.reason = Some(format!("{e:#}"));
        }
    }
    o
}

/// The depth column: the scene's depth, or the city's terrain and building
/// depths (the paper's two numbers).
fn depth_label(scene: &Scene) -> String {
    let d = scene.def().depth as u64;
    let v = serde_json::to_value(&scene.def().source).unwrap_or(Value::Null);
    match v.get("City") {
        Some(c) => {
            let part = |k: &str| c.get(k).and_then(Value::as_u64).unwrap_or(d);
            format!("{},{}", part("terrain_depth"), part("building_depth"))
        }
        None => d.to_string(),
    }
}

/// The exact spheres of a scene, if it is made of spheres (they are
/// checked against the built tree before any comparison).
/// The scene's own camera at `width x height`: the exact-sphere comparisons
/// need one (a framed view would depend on the tree built at each depth).
fn exact_camera(scene: &Scene, path: &Path, width: u32, height: u32) -> anyhow::Result<octree_render::Camera> {
    let cam = scene.camera().ok_or_else(|| {
        anyhow::anyhow!(
            "{}: the exact-sphere comparison needs the scene's camera",
            path.display()
        )
    })?;
    Ok(cam.with_size(width, height)?)
}

fn exact_of(root: &Path, path: &Path, scene: &Scene) -> anyhow::Result<Option<Exact>> {
    let v = serde_json::to_value(&scene.def().source)?;
    let dir = path.parent().unwrap_or(root);
    spheres::from_scene(&v, dir, root).map_err(anyhow::Error::msg)
}

fn sweep_scene(root: &Path, def: &SweepDef, quick: bool) -> Option<(String, PathBuf)> {
    config::find_scene(root, if quick { &def.quick_scene } else { &def.scene })
}

/// Speed against error: the molecule at several depths.
#[allow(clippy::too_many_arguments)]
fn sweep(
    root: &Path,
    def: &SweepDef,
    quick: bool,
    depths: &[u8],
    width: u32,
    height: u32,
    threads: usize,
    reps: usize,
    base: &config::Settings,
    progress: &Progress,
) -> (SweepOutcome, Option<Vec<Option<spheres::ExactHit>>>) {
    let mut o = SweepOutcome {
        name: "molecule-depths".into(),
        scene: None,
        exact: None,
        skipped: None,
        points: Vec::new(),
    };
    let Some((rel, path)) = sweep_scene(root, def, quick) else {
        o.skipped = Some(format!(
            "scene not available yet (none of {} exists)",
            def.scene.join(", ")
        ));
        return (o, None);
    };
    o.scene = Some(rel);
    let mut hits_out = None;
    let result = (|| -> anyhow::Result<()> {
        let scene0 = config::load_scene(&path, &[&def.set])?;
        let Some(exact) = exact_of(root, &path, &scene0)? else {
            bail!("skipped: the scene has no exact sphere surface (or places it by a transform)");
        };
        o.exact = Some(exact.origin.clone());
        progress.phase("exact spheres");
        let cam = exact_camera(&scene0, &path, width, height)?;
        let hits = measure::exact_hits(&exact, &cam);
        for &d in depths {
            progress.start(&format!("{}-d{d}", o.name));
            let mut m = def.set.clone();
            m.insert("depth".into(), d.into());
            let scene = config::load_scene(&path, &[&m])?;
            let phase = |p: &str| progress.phase(p);
            let s = RowSetup {
                width,
                height,
                threads,
                reps,
                spacing: base.spacing,
                tolerance: base.colour_tolerance,
                exact: Some(&exact),
                images: None,
                progress: &phase,
            };
            let (lod, max_depths): (&[f64], &[u8]) = if Some(&d) == depths.last() {
                (&def.lod_thresholds, &def.max_depths)
            } else {
                (&[], &[])
            };
            let pts = measure::sweep_depth(&scene, &s, &hits, lod, max_depths)?;
            let full = &pts[0];
            let voxel = full.voxel_world;
            progress.done(&format!(
                "{:<12} depth {d}: {} bv, full {:.3} CPU s, depth error vs exact spheres p99 {:.3} voxels ({:.4} world)",
                o.name, full.boundary_voxels, full.one.best(), full.surface.depth_voxels.p99,
                full.surface.depth_voxels.p99 * voxel
            ));
            o.points.extend(pts);
        }
        hits_out = Some(hits);
        Ok(())
    })();
    if let Err(e) = result {
        let msg = format!("{e:#}");
        o.skipped = Some(if msg.starts_with("skipped: ") {
            msg.trim_start_matches("skipped: ").to_string()
        } else {
            format!("failed: {msg}")
        });
    }
    (o, hits_out)
}

/// Memory against error: the three normal encodings of the molecule.
#[allow(clippy::too_many_arguments)]
fn normals(
    root: &Path,
    def: &SweepDef,
    quick: bool,
    width: u32,
    height: u32,
    threads: usize,
    reps: usize,
    base: &config::Settings,
    progress: &Progress,
    hits: Option<Vec<Option<spheres::ExactHit>>>,
) -> NormalsOutcome {
    let mut o = NormalsOutcome {
        name: "molecule-normals".into(),
        scene: None,
        exact: None,
        skipped: None,
        encodings: Vec::new(),
    };
    let Some((rel, path)) = sweep_scene(root, def, quick) else {
        o.skipped = Some(format!(
            "scene not available yet (none of {} exists)",
            def.scene.join(", ")
        ));
        return o;
    };
    o.scene = Some(rel);
    let depth = *(if quick { &def.quick_depths } else { &def.depths })
        .first()
        .unwrap_or(&9);
    let result = (|| -> anyhow::Result<()> {
        let mut m = def.set.clone();
        m.insert("depth".into(), depth.into());
        let scene0 = config::load_scene(&path, &[&m])?;
        let Some(exact) = exact_of(root, &path, &scene0)? else {
            bail!("skipped: the scene has no exact sphere surface (or places it by a transform)");
        };
        o.exact = Some(exact.origin.clone());
        let cam = exact_camera(&scene0, &path, width, height)?;
        let hits = match hits {
            Some(h) if h.len() == (width * height) as usize => h,
            _ => {
                progress.phase("exact spheres");
                measure::exact_hits(&exact, &cam)
            }
        };
        let mut reference: Option<RenderedFrame> = None;
        for enc in ["F32x3", "Oct32", "Oct16"] {
            progress.start(&format!("normals {enc}"));
            let mut m2 = m.clone();
            m2.insert("channels.normal".into(), enc.into());
            let scene = config::load_scene(&path, &[&m2])?;
            let phase = |p: &str| progress.phase(p);
            let s = RowSetup {
                width,
                height,
                threads,
                reps,
                spacing: base.spacing,
                tolerance: base.colour_tolerance,
                exact: Some(&exact),
                images: None,
                progress: &phase,
            };
            let (e, f) = measure::encoding(enc, &scene, &s, &exact, &hits, reference.as_ref())?;
            progress.done(&format!(
                "{:<12} {enc}: {:.2} B/bv, stored normals mean {:.4} max {:.4} deg, PSNR vs F32x3 {}",
                o.name,
                e.bytes_per_voxel,
                e.stored_deg.mean,
                e.stored_deg.max,
                e.psnr_db.map_or("inf".into(), |p| format!("{p:.1} dB"))
            ));
            o.encodings.push(e);
            if reference.is_none() {
                reference = Some(f);
            }
        }
        Ok(())
    })();
    if let Err(e) = result {
        let msg = format!("{e:#}");
        o.skipped = Some(if msg.starts_with("skipped: ") {
            msg.trim_start_matches("skipped: ").to_string()
        } else {
            format!("failed: {msg}")
        });
    }
    o
}

fn write_plot(out: &Path, o: &SweepOutcome) -> anyhow::Result<()> {
    let colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
    let series_of = |k: &str, colour, dashed, q: fn(&measure::Spread) -> f64, name: String| plot::Series {
        name,
        colour,
        dashed,
        points: o
            .points
            .iter()
            .filter(|p| p.key == k)
            .map(|p| {
                (
                    p.one.best(),
                    q(&p.surface.depth_voxels) * p.voxel_world,
                    format!("d{}", p.depth),
                )
            })
            .collect(),
    };
    let mut series: Vec<plot::Series> = measure::SWEEP_KEYS
        .iter()
        .zip(colours)
        .map(|(k, c)| series_of(k, c, false, |s| s.p50, format!("{k}, median")))
        .collect();
    // The points whose key starts with `prefix`, labelled by the rest of it.
    let labelled = |name: &str, colour: &'static str, prefix: &str, label: &dyn Fn(&str) -> String| plot::Series {
        name: name.into(),
        colour,
        dashed: false,
        points: o
            .points
            .iter()
            .filter_map(|p| {
                let rest = p.key.strip_prefix(prefix)?;
                Some((p.one.best(), p.surface.depth_voxels.p50 * p.voxel_world, label(rest)))
            })
            .collect(),
    };
    for extra in [
        series_of(
            "full+surface",
            "#17becf",
            false,
            |s| s.p50,
            "full, surface channel, median".into(),
        ),
        series_of(
            "full+surface",
            "#17becf",
            true,
            |s| s.p99,
            "full, surface channel, p99".into(),
        ),
        series_of(
            "exact+surface",
            "#bcbd22",
            false,
            |s| s.p50,
            "exact, surface channel, median".into(),
        ),
        labelled("LOD at the last depth, median", "#ff7f0e", "lod ", &|r| r.to_string()),
        labelled(
            "max depth (truncated last depth), median",
            "#8c564b",
            "max-depth ",
            &|r| format!("D{r}"),
        ),
    ] {
        if !extra.points.is_empty() {
            series.push(extra);
        }
    }
    series.push(series_of("full", colours[0], true, |s| s.p99, "full, p99".into()));
    series.push(series_of(
        "area+colour",
        colours[2],
        true,
        |s| s.p99,
        "area+colour, p99".into(),
    ));
    let p = plot::Plot {
        title: format!(
            "{}: frame time against depth error",
            o.scene.as_deref().unwrap_or("molecule")
        ),
        x_label: "CPU seconds per frame, one thread (label: depth)".into(),
        y_label: "depth error along the ray against the exact spheres (world units)".into(),
        log_y: true,
        series,
    };
    let path = out.join("speed-vs-error.svg");
    std::fs::write(&path, p.svg()).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_options() {
        let a = parse(&[
            "--quick",
            "--rows",
            "iso,city",
            "--threads=4",
            "--width",
            "64",
            "--height",
            "48",
        ])
        .unwrap();
        assert!(a.quick);
        assert_eq!(a.rows.as_deref(), Some("iso,city"));
        assert_eq!((a.threads, a.width, a.height), (Some(4), Some(64), Some(48)));
        assert!(parse(&["--threads", "0"]).is_err());
        assert!(parse(&["--bogus"]).is_err());
        assert!(parse(&["--width"]).is_err());
    }
}
