//! `octree render`: load, render (scheduled ray casting or the direct
//! renderer), optionally verify against full tracing, write the outputs and
//! report.

use std::io::Write;

use octree_render::{
    Comparison, FrameStats, FullSchedule, RenderOptions, RenderProgress, RenderedFrame, Schedule, compare,
    render_direct, render_with_progress, schedule_by_name, write_depth, write_ids, write_png,
};
use serde::Serialize;

use crate::error::{CliError, stdout_error};
use crate::outputs::Outputs;
use crate::progress::bar;
use crate::{RenderArgs, ScheduleArg, input, resolve_threads};

/// What `--json` prints.
#[derive(Serialize)]
struct Report<'a> {
    input: &'a str,
    output: String,
    build_seconds: f64,
    leaves: u32,
    /// Bytes of the .oct file read (with --max-depth on an .oct input).
    #[serde(skip_serializing_if = "Option::is_none")]
    bytes_read: Option<u64>,
    frame: &'a FrameStats,
    /// Full tracing, when `--verify` rendered it.
    full: Option<&'a FrameStats>,
    /// This frame against full tracing, with `--verify`.
    verify: Option<Comparison>,
}

fn ray_cast(
    loaded: &input::Loaded,
    schedule: &dyn Schedule,
    opts: &RenderOptions,
    label: &str,
) -> Result<RenderedFrame, CliError> {
    let pb = bar(label, 1);
    let frame = render_with_progress(
        &loaded.tree,
        &loaded.camera,
        &loaded.shading,
        schedule,
        opts,
        &|p: RenderProgress| {
            pb.set_length(p.total);
            pb.set_position(p.done);
        },
    );
    pb.finish_and_clear();
    Ok(frame?)
}

/// Flags that another flag makes meaningless are errors, not ignored.
fn check_flags(a: &RenderArgs) -> Result<(), CliError> {
    let bad = |m: String| Err(CliError(m));
    let lod = a.lod > 0.0;
    let name = ScheduleArg::name;
    if a.direct
        && let Some(s) = a.schedule
    {
        return bad(format!(
            "--direct and --schedule {}: the direct renderer has no pixel schedule; give one of them",
            name(s)
        ));
    }
    if a.gpu {
        let other = if a.direct {
            Some("--direct".to_string())
        } else if lod {
            Some(format!("--lod {}", a.lod))
        } else if let Some(n) = a.orbit {
            Some(format!("--orbit {n}"))
        } else {
            a.schedule.map(|s| format!("--schedule {}", name(s)))
        };
        if let Some(other) = other {
            return bad(format!(
                "--gpu and {other}: the GPU draws surfels instead of ray casting; give one of them"
            ));
        }
    } else if let Some(s) = a.surfel {
        let s = match s {
            crate::SurfelArg::Cube => "cube",
            crate::SurfelArg::Square => "square",
            crate::SurfelArg::Disc => "disc",
        };
        return bad(format!("--surfel {s}: only --gpu draws surfels"));
    }
    if a.direct && lod {
        return bad(format!(
            "--direct and --lod {}: the direct renderer has no level of detail",
            a.lod
        ));
    }
    if lod && let Some(s) = a.schedule {
        return bad(format!(
            "--lod {} and --schedule {}: --lod replaces the schedule; give one of them",
            a.lod,
            name(s)
        ));
    }
    let schedule = a.schedule.unwrap_or(ScheduleArg::Full);
    if a.colour_tolerance > 0 {
        let why = if a.direct {
            Some("--direct".to_string())
        } else if lod {
            Some(format!("--lod {}", a.lod))
        } else if schedule == ScheduleArg::Full {
            Some("--schedule full (the default), which traces every pixel".to_string())
        } else if schedule == ScheduleArg::Exact {
            Some("--schedule exact: colour coherence guesses pixels".to_string())
        } else {
            None
        };
        if let Some(why) = why {
            return bad(format!(
                "--colour-tolerance {}: only the linear and area schedules use it, not {why}",
                a.colour_tolerance
            ));
        }
    }
    if let Some(sp) = a.spacing
        && (a.direct || lod || schedule == ScheduleArg::Full)
    {
        return bad(format!(
            "--spacing {sp}: only the linear, area and exact schedules use it{}",
            if a.direct {
                ", not --direct"
            } else if lod {
                ", not --lod"
            } else {
                ", not --schedule full (the default)"
            }
        ));
    }
    Ok(())
}

pub fn run(a: &RenderArgs) -> Result<(), CliError> {
    if a.distributed || (a.orbit.is_some() && crate::dist_cmd::launched_on_several_ranks()) {
        return crate::dist_cmd::render_dist(a);
    }
    check_flags(a)?;
    if a.lod < 0.0 || !a.lod.is_finite() {
        return Err(CliError(format!("--lod {}: must be finite and >= 0", a.lod)));
    }
    let mut targets: Vec<(&'static str, &std::path::Path)> = vec![("-o", a.output.as_path())];
    if let Some(p) = &a.depth_out {
        targets.push(("--depth-out", p));
    }
    if let Some(p) = &a.id_out {
        targets.push(("--id-out", p));
    }
    let inputs: Vec<&std::path::Path> = a
        .scene
        .as_deref()
        .into_iter()
        .chain(a.camera.camera.as_deref())
        .collect();
    let (outputs, turntable) = match crate::orbit::plan(a, &inputs)? {
        Some((o, paths)) => (o, Some(paths)),
        None => (Outputs::plan(&targets, &inputs)?, None),
    };
    let threads = resolve_threads(a.threads);
    let mut loaded = input::load_to_depth(a.scene.as_deref(), a.width, a.height, threads, a.max_depth)?;
    loaded.camera = crate::camera_args::apply(&a.camera, &loaded.camera)?;
    if a.lod > 0.0 && loaded.tree.aggregates().is_none() {
        // One copy for the pass; aggregates add at most 16 bytes per node.
        loaded.tree = loaded.tree.clone().with_aggregates(octree_core::ColourFilter::Mean);
    }
    if let Some(d) = a.max_depth
        && d < loaded.tree.depth()
    {
        // A built scene (an .oct file came truncated from the loader).
        loaded.tree = loaded.tree.truncated(d);
    }
    let schedule: Box<dyn Schedule> = if a.lod > 0.0 {
        Box::new(octree_render::LodSchedule { threshold: a.lod })
    } else {
        let name = a.schedule.unwrap_or(ScheduleArg::Full).name();
        schedule_by_name(name, a.spacing, a.colour_tolerance)?
    };
    let opts = RenderOptions {
        threads,
        want_depth: a.depth_out.is_some() || a.verify,
        want_ids: a.id_out.is_some() || a.verify,
        surface: !a.no_surface,
        simd: None,
    };
    if let Some(paths) = &turntable {
        return crate::orbit::run(a, &loaded, schedule.as_ref(), &opts, outputs, paths);
    }
    let frame = if a.gpu {
        crate::gpu_cmd::render(&loaded, a, &opts)?
    } else if a.direct {
        render_direct(&loaded.tree, &loaded.camera, &loaded.shading, &opts)?
    } else {
        ray_cast(&loaded, schedule.as_ref(), &opts, "rendering")?
    };
    let full = if a.verify {
        let o = RenderOptions {
            want_depth: true,
            want_ids: true,
            ..opts
        };
        Some(ray_cast(&loaded, &FullSchedule, &o, "verifying")?)
    } else {
        None
    };
    let verify = match &full {
        Some(f) => {
            // Depth errors in voxels of the tree's depth limit, world units.
            let voxel =
                (1u32 << (octree_core::ROOT_LOG2 - loaded.tree.depth() as u32)) as f64 / loaded.tree.frame().scale();
            Some(compare(&frame, f)?.with_depth_error(&frame, f, voxel))
        }
        None => None,
    };

    // Every output to its temporary; all renamed only when all are written.
    write_png(outputs.temp(0), frame.width, frame.height, &frame.rgb)?;
    let mut next = 1;
    if let (Some(_), Some(d)) = (&a.depth_out, &frame.depth) {
        write_depth(outputs.temp(next), d)?;
        next += 1;
    }
    if let (Some(_), Some(ids)) = (&a.id_out, &frame.ids) {
        write_ids(outputs.temp(next), ids)?;
    }
    outputs.commit()?;

    let out = std::io::stdout();
    let mut out = out.lock();
    let s = &frame.stats;
    if a.json {
        let report = Report {
            input: &loaded.name,
            output: a.output.display().to_string(),
            build_seconds: loaded.build_seconds,
            leaves: loaded.tree.n_leaves(),
            bytes_read: loaded.bytes_read,
            frame: s,
            full: full.as_ref().map(|f| &f.stats),
            verify,
        };
        let text = serde_json::to_string_pretty(&report).map_err(|e| CliError(format!("cannot encode JSON: {e}")))?;
        writeln!(out, "{text}").map_err(stdout_error)?;
        return Ok(());
    }
    if a.stats {
        print_stats(&mut out, &loaded, a, s).map_err(stdout_error)?;
    } else {
        writeln!(
            out,
            "{}: {}x{} {} in {:.3} s ({:.3} us per effective ray) -> {}",
            loaded.name,
            s.width,
            s.height,
            s.schedule,
            s.seconds,
            s.us_per_effective_ray,
            a.output.display()
        )
        .map_err(stdout_error)?;
    }
    if let (Some(v), Some(f)) = (&verify, &full) {
        writeln!(
            out,
            "verify: {} of {} pixels differ ({:.4}%), hit leaf differs in {} ({:.4}%), hit/miss differs in {}, PSNR {}, max channel difference {}, depth error max {} p99 {} voxels; full tracing took {:.3} s",
            v.differing,
            v.pixels,
            v.differing_pct,
            v.leaf_mismatches.unwrap_or(0),
            v.leaf_mismatch_pct.unwrap_or(0.0),
            v.hit_miss_mismatches.unwrap_or(0),
            v.psnr_db.map_or("inf dB".to_string(), |p| format!("{p:.2} dB")),
            v.max_channel_diff,
            v.depth_error_max_voxels.map_or("-".to_string(), |e| format!("{e:.2}")),
            v.depth_error_p99_voxels.map_or("-".to_string(), |e| format!("{e:.2}")),
            f.stats.seconds
        )
        .map_err(stdout_error)?;
    }
    Ok(())
}

fn print_stats(out: &mut impl Write, loaded: &input::Loaded, a: &RenderArgs, s: &FrameStats) -> std::io::Result<()> {
    let t = &loaded.tree;
    writeln!(out, "input            {}", loaded.name)?;
    if loaded.build_seconds > 0.0 {
        writeln!(out, "build            {:.3} s", loaded.build_seconds)?;
    }
    writeln!(
        out,
        "tree             depth {}, {} form, {} leaves",
        t.depth(),
        t.form().name(),
        t.n_leaves()
    )?;
    writeln!(out, "renderer         {}, {} thread(s)", s.schedule, s.threads)?;
    if !s.simd.is_empty() {
        writeln!(
            out,
            "packet kernel    {} (detected: {}; OCTANT_SIMD=scalar|avx2|avx512 forces one)",
            s.simd,
            octree_trace::Simd::detected().name()
        )?;
    }
    writeln!(
        out,
        "image            {} x {} -> {}",
        s.width,
        s.height,
        a.output.display()
    )?;
    writeln!(out, "pixels           {}", s.pixels)?;
    writeln!(out, "rays traced      {}", s.rays)?;
    writeln!(out, "  from the root  {}", s.root_traces)?;
    writeln!(out, "  from a fork    {}", s.fork_restarts)?;
    writeln!(out, "  fallbacks      {}", s.fallbacks)?;
    writeln!(out, "interpolated     {}", s.interpolated)?;
    writeln!(out, "culled           {}", s.culled)?;
    writeln!(out, "effective rays   {}", s.effective_rays)?;
    writeln!(out, "hits             {}", s.hits)?;
    if s.leaves_drawn > 0 {
        writeln!(out, "leaves drawn     {}", s.leaves_drawn)?;
    }
    writeln!(
        out,
        "nodes visited    {} ({:.2} per ray)",
        s.nodes_visited, s.nodes_per_ray
    )?;
    writeln!(out, "seconds          {:.4}", s.seconds)?;
    writeln!(out, "us per ray       {:.4}", s.us_per_ray)?;
    writeln!(out, "us per eff. ray  {:.4}", s.us_per_effective_ray)?;
    Ok(())
}
