//! `octree partition`, `octree render --distributed` (sort-last: a
//! partition folder rendered across ranks, composited exactly) and
//! `octree render --orbit N` (sort-first: frames spread over ranks), on the
//! transport of `octree-dist`: MPI in builds with the `mpi` feature, one
//! process otherwise (`docs/DISTRIBUTED.md`).
//!
//! Every rank runs this; only rank 0 writes the composite and prints, and a
//! failure on any rank is one message on rank 0 naming the rank: rank 0
//! prints it, then every rank passes one more collective (so that no rank
//! exits, and has the launcher abort the job, before rank 0 has printed)
//! and exits non-zero quietly (an empty `CliError`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use octree_core::Tree;
use octree_dist::{Comm, DistError, agree, orbit, partition, render_distributed, spread};
use octree_render::{RenderOptions, Schedule, render, schedule_by_name, write_depth, write_ids, write_png};
use serde::Serialize;

use crate::error::{CliError, stdout_error};
use crate::outputs::Outputs;
use crate::progress::bar;
use crate::{RenderArgs, ScheduleArg, input, resolve_threads};

/// Arguments of `octree partition`.
#[derive(clap::Args, Debug)]
pub struct PartitionArgs {
    /// A built .oct tree.
    pub tree: PathBuf,
    /// The partition folder to write (created when missing). Files of an earlier partition there are replaced
    /// one by one, the manifest partition.json last; parts it had beyond the new count are left, unnamed by the
    /// new manifest and never read.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of parts: the ranks that will render it (1..=4096). Fewer ranks take several parts each,
    /// more ranks than parts leave the rest idle.
    #[arg(long, default_value_t = 4)]
    pub parts: u32,
    /// Print the manifest as JSON.
    #[arg(long)]
    pub json: bool,
}

fn dist(e: DistError) -> CliError {
    CliError(e.to_string())
}

/// An error every rank agreed on: printed by rank 0, then a last
/// collective, then a quiet exit (module docs).
fn fail(comm: &dyn Comm, e: DistError) -> CliError {
    if comm.rank() == 0 {
        eprintln!("octree: error: {e}");
    }
    comm.all_gather(&[]);
    CliError(String::new())
}

/// `octree partition`.
pub fn partition(a: &PartitionArgs) -> Result<(), CliError> {
    if !input::is_oct(&a.tree) {
        return Err(CliError(format!(
            "{}: not a built tree: `octree partition` takes an .oct file (`octree build SCENE.ron -o TREE.oct`)",
            a.tree.display()
        )));
    }
    if let Ok(meta) = std::fs::symlink_metadata(&a.output)
        && !meta.is_dir()
    {
        return Err(CliError(format!(
            "-o {}: exists and is not a folder; the partition is a folder of files",
            a.output.display()
        )));
    }
    let tree = Tree::load(&a.tree)?;
    let start = Instant::now();
    let m = partition::write(&tree, &a.tree.display().to_string(), &a.output, a.parts).map_err(dist)?;
    let out = std::io::stdout();
    let mut out = out.lock();
    if a.json {
        let text = serde_json::to_string_pretty(&m).map_err(|e| CliError(format!("cannot encode JSON: {e}")))?;
        return writeln!(out, "{text}").map_err(stdout_error);
    }
    let leaves = m.parts.iter().map(|p| p.leaves);
    let (lo, hi) = (leaves.clone().min().unwrap_or(0), leaves.max().unwrap_or(0));
    let bytes: u64 = m.parts.iter().map(|p| p.tree_bytes).sum();
    writeln!(
        out,
        "{}: {} leaves in {} parts of {lo}..{hi} leaves, cut at depth {} ({:.2} MB of part trees, {:.3} s) -> {}",
        a.tree.display(),
        m.leaves,
        m.parts.len(),
        m.split_depth,
        bytes as f64 / 1e6,
        start.elapsed().as_secs_f64(),
        a.output.display()
    )
    .map_err(stdout_error)
}

/// The transport: MPI (initialised here, finalised when dropped).
#[cfg(feature = "mpi")]
fn comm() -> Result<Box<dyn Comm>, CliError> {
    Ok(Box::new(octree_dist::mpi::Mpi::init().map_err(dist)?))
}

/// Whether an MPI launcher started this process among several ranks (its
/// environment says so): `render --orbit` then spreads its frames over them.
pub fn launched_on_several_ranks() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .any(|v| std::env::var(v).is_ok_and(|n| n.trim() != "1"))
}

/// The transport: this process alone; refused under a launcher that started
/// several (each would write the same files).
#[cfg(not(feature = "mpi"))]
fn comm() -> Result<Box<dyn Comm>, CliError> {
    for var in ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"] {
        if let Ok(n) = std::env::var(var)
            && n.trim() != "1"
        {
            return Err(CliError(format!(
                "started on {n} MPI ranks ({var}), but this octree was built without MPI; build it with \
                 `cargo build --release -p octree-cli --features mpi`"
            )));
        }
    }
    Ok(Box::new(octree_dist::Solo))
}

/// Flags `--distributed` and `--orbit` cannot honour are errors.
fn check_flags(a: &RenderArgs) -> Result<(), CliError> {
    let mode = if a.distributed { "--distributed" } else { "--orbit" };
    if a.distributed && a.orbit.is_some() {
        return Err(CliError(
            "--distributed and --orbit: a partition renders one view; --orbit needs the whole tree on every rank"
                .into(),
        ));
    }
    let other = if a.direct {
        Some("--direct")
    } else if a.gpu {
        Some("--gpu")
    } else if a.lod > 0.0 {
        Some("--lod")
    } else if a.verify {
        Some("--verify")
    } else if a.surfel.is_some() {
        Some("--surfel")
    } else if a.distributed && a.max_depth.is_some() {
        Some("--max-depth")
    } else if a.orbit.is_some() && (a.depth_out.is_some() || a.id_out.is_some()) {
        Some("--depth-out/--id-out")
    } else {
        None
    };
    if let Some(o) = other {
        return Err(CliError(format!("{mode} and {o}: not supported together")));
    }
    if a.distributed
        && let Some(s) = a.schedule
        && matches!(s, ScheduleArg::Linear | ScheduleArg::Area)
    {
        return Err(CliError(format!(
            "--distributed and --schedule {}: that schedule guesses pixels from their neighbours' hits, which \
             another part may hold; use full or exact (both equal full tracing)",
            s.name()
        )));
    }
    Ok(())
}

/// What `render --distributed --json` prints.
#[derive(Serialize)]
struct Report<'a> {
    input: String,
    output: String,
    width: u32,
    height: u32,
    schedule: &'a str,
    ranks: usize,
    parts: usize,
    split_depth: u8,
    leaves: u64,
    frame_seconds: f64,
    per_rank: &'a [octree_dist::RankReport],
}

/// `octree render --distributed` or `--orbit N`.
pub fn render_dist(a: &RenderArgs) -> Result<(), CliError> {
    check_flags(a)?;
    if a.orbit.is_some() {
        return frames(a);
    }
    let Some(input) = a.scene.as_deref() else {
        return Err(CliError(
            "--distributed: give the partition folder (`octree partition TREE.oct -o DIR --parts N`)".into(),
        ));
    };
    let schedule = schedule_by_name(a.schedule.unwrap_or(ScheduleArg::Full).name(), a.spacing, 0)?;
    let comm = comm()?;
    let root = comm.rank() == 0;
    let mut outputs = None;
    let pre = if root {
        let mut targets: Vec<(&'static str, &Path)> = vec![("-o", a.output.as_path())];
        if let Some(p) = &a.depth_out {
            targets.push(("--depth-out", p));
        }
        if let Some(p) = &a.id_out {
            targets.push(("--id-out", p));
        }
        let manifest = partition::manifest_path(input);
        let inputs: Vec<&Path> = std::iter::once(manifest.as_path())
            .chain(a.camera.camera.as_deref())
            .collect();
        Outputs::plan(&targets, &inputs)
            .map(|o| outputs = Some(o))
            .map_err(|e| DistError::new(e.0))
    } else {
        Ok(())
    };
    let opts = RenderOptions {
        threads: resolve_threads(a.threads),
        want_depth: false,
        want_ids: false,
        surface: !a.no_surface,
        simd: None,
    };
    // The single-process view of the whole tree: framed at the final size,
    // then the camera flags, as `octree render TREE.oct` does.
    let view = |t: &Tree| {
        let (w, h) = (a.width.unwrap_or(800), a.height.unwrap_or(600));
        let (camera, shading) = input::oct_view(t, w, h).map_err(|e| DistError::new(e.0))?;
        let camera = crate::camera_args::apply(&a.camera, &camera).map_err(|e| DistError::new(e.0))?;
        Ok((camera, shading))
    };
    let d = render_distributed(comm.as_ref(), input, &view, schedule.as_ref(), &opts, pre)
        .map_err(|e| fail(comm.as_ref(), e))?;
    let (Some(frame), Some(outputs)) = (d.frame, outputs) else {
        return Ok(());
    };
    write_png(outputs.temp(0), frame.width, frame.height, &frame.rgb)?;
    let mut next = 1;
    if a.depth_out.is_some() {
        write_depth(outputs.temp(next), &frame.depth)?;
        next += 1;
    }
    if a.id_out.is_some() {
        write_ids(outputs.temp(next), &frame.ids)?;
    }
    outputs.commit()?;

    let out = std::io::stdout();
    let mut out = out.lock();
    if a.json {
        let report = Report {
            input: input.display().to_string(),
            output: a.output.display().to_string(),
            width: frame.width,
            height: frame.height,
            schedule: schedule.name(),
            ranks: comm.size(),
            parts: d.manifest.parts.len(),
            split_depth: d.manifest.split_depth,
            leaves: d.manifest.leaves,
            frame_seconds: d.frame_seconds,
            per_rank: &d.ranks,
        };
        let text = serde_json::to_string_pretty(&report).map_err(|e| CliError(format!("cannot encode JSON: {e}")))?;
        return writeln!(out, "{text}").map_err(stdout_error);
    }
    writeln!(
        out,
        "{}: {}x{} {} on {} rank(s), {} part(s), in {:.3} s -> {}",
        input.display(),
        frame.width,
        frame.height,
        schedule.name(),
        comm.size(),
        d.manifest.parts.len(),
        d.frame_seconds,
        a.output.display()
    )
    .map_err(stdout_error)?;
    if a.stats {
        writeln!(
            out,
            "rank  parts  leaves     read MB  load s   render s  composite s  sent MB  peak RSS MB"
        )
        .map_err(stdout_error)?;
        for r in &d.ranks {
            let parts = match (r.parts.first(), r.parts.last()) {
                (Some(f), Some(l)) if f == l => format!("{f}"),
                (Some(f), Some(l)) => format!("{f}-{l}"),
                _ => "-".into(),
            };
            writeln!(
                out,
                "{:<5} {:<6} {:<10} {:<8.2} {:<8.3} {:<9.3} {:<12.3} {:<8.2} {}",
                r.rank,
                parts,
                r.leaves,
                r.bytes_read as f64 / 1e6,
                r.load_seconds,
                r.render_seconds,
                r.composite_seconds,
                r.bytes_sent as f64 / 1e6,
                r.peak_rss_bytes
                    .map_or("-".into(), |b| format!("{:.1}", b as f64 / 1e6))
            )
            .map_err(stdout_error)?;
        }
    }
    Ok(())
}

/// `octree render --orbit N`: frames spread over the ranks (sort-first).
fn frames(a: &RenderArgs) -> Result<(), CliError> {
    let n = a.orbit.unwrap_or(0) as usize;
    if n == 0 {
        return Err(CliError("--orbit 0: give at least one frame".into()));
    }
    let comm = comm()?;
    let (rank, size) = (comm.rank(), comm.size());
    let quiet = |e: DistError| fail(comm.as_ref(), e);
    let mine: Vec<usize> = (rank..n).step_by(size).collect();
    // The turntable's own names and cameras (`orbit`): the files one process writes.
    let all = crate::orbit::frame_paths(&a.output, n as u32);
    let paths: Vec<PathBuf> = mine.iter().map(|&i| all[i].clone()).collect();
    let threads = resolve_threads(a.threads);
    let prepared = (|| -> Result<_, CliError> {
        let targets: Vec<(&'static str, &Path)> = paths.iter().map(|p| ("-o", p.as_path())).collect();
        let inputs: Vec<&Path> = a.scene.as_deref().into_iter().collect();
        let outputs = Outputs::plan(&targets, &inputs)?;
        let mut loaded = input::load_to_depth(a.scene.as_deref(), a.width, a.height, threads, a.max_depth)?;
        loaded.camera = crate::camera_args::apply(&a.camera, &loaded.camera)?;
        let loaded = match a.max_depth {
            Some(d) if d < loaded.tree.depth() => input::Loaded {
                tree: loaded.tree.truncated(d),
                ..loaded
            },
            _ => loaded,
        };
        let schedule: Box<dyn Schedule> = schedule_by_name(
            a.schedule.unwrap_or(ScheduleArg::Full).name(),
            a.spacing,
            a.colour_tolerance,
        )?;
        Ok((outputs, loaded, schedule))
    })()
    .map_err(|e| DistError::new(e.0));
    let (outputs, loaded, schedule) = agree(comm.as_ref(), prepared).map_err(quiet)?;
    let opts = RenderOptions {
        threads,
        want_depth: false,
        want_ids: false,
        surface: !a.no_surface,
        simd: None,
    };
    let start = Instant::now();
    let pb = (rank == 0).then(|| bar("frames", n as u64));
    let mut k = 0;
    let mut work = |i: usize| -> Result<(), DistError> {
        let camera = orbit(&loaded.camera, i, n)?;
        let f = render(&loaded.tree, &camera, &loaded.shading, schedule.as_ref(), &opts)?;
        write_png(outputs.temp(k), f.width, f.height, &f.rgb)?;
        k += 1;
        Ok(())
    };
    let progress = |done: usize, _: usize| {
        if let Some(pb) = &pb {
            pb.set_position(done as u64);
        }
    };
    spread(comm.as_ref(), n, &mut work, &progress).map_err(quiet)?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    let committed = outputs.commit().map_err(|e| DistError::new(e.0));
    agree(comm.as_ref(), committed).map_err(quiet)?;
    if rank == 0 {
        writeln!(
            std::io::stdout(),
            "{}: {n} orbit frames of {}x{} on {size} rank(s) in {:.3} s -> {} .. {}",
            loaded.name,
            loaded.camera.width(),
            loaded.camera.height(),
            start.elapsed().as_secs_f64(),
            all[0].display(),
            all[n - 1].display()
        )
        .map_err(stdout_error)?;
    }
    Ok(())
}
