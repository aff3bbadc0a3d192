//! `octree render --orbit N`: a turntable. N frames with the eye turned
//! about the camera's up axis through the target by 360/N degrees each
//! (frame 0 is the camera itself), written as numbered PNGs beside `-o`
//! (`turn.png` gives `turn-000.png`, `turn-001.png`, ...), with a progress
//! bar and the total and per-frame times.
//!
//! Every frame goes to a temporary file; all are renamed into place only
//! when all are written (the output rules of `outputs`).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use octree_render::{RenderOptions, Schedule, render, render_direct, write_png};
use serde::Serialize;

use crate::RenderArgs;
use crate::error::{CliError, stdout_error};
use crate::input::Loaded;
use crate::outputs::Outputs;
use crate::progress::bar;

/// The numbered file names of an `n`-frame turntable written as `out`:
/// `STEM-000.png` .. (at least three digits, more for 1000 frames or more).
pub fn frame_paths(out: &Path, n: u32) -> Vec<PathBuf> {
    let digits = (n.saturating_sub(1).max(1).ilog10() + 1).max(3) as usize;
    let stem = out
        .file_stem()
        .map_or_else(|| "frame".into(), |s| s.to_string_lossy().into_owned());
    let ext = out
        .extension()
        .map_or_else(|| "png".into(), |s| s.to_string_lossy().into_owned());
    (0..n)
        .map(|i| out.with_file_name(format!("{stem}-{i:0digits$}.{ext}")))
        .collect()
}

/// With `--orbit`: check the flags that go with it and plan its outputs;
/// `None` without `--orbit`.
pub fn plan(a: &RenderArgs, inputs: &[&Path]) -> Result<Option<(Outputs, Vec<PathBuf>)>, CliError> {
    let Some(n) = a.orbit else { return Ok(None) };
    for (set, flag) in [
        (a.depth_out.is_some(), "--depth-out"),
        (a.id_out.is_some(), "--id-out"),
        (a.verify, "--verify"),
        (a.stats, "--stats"),
    ] {
        if set {
            return Err(CliError(format!(
                "--orbit {n} and {flag}: a turntable writes only its PNG frames; render one view for {flag}"
            )));
        }
    }
    let paths = frame_paths(&a.output, n);
    let targets: Vec<(&'static str, &Path)> = paths.iter().map(|p| ("-o (--orbit)", p.as_path())).collect();
    Ok(Some((Outputs::plan(&targets, inputs)?, paths)))
}

/// What `--orbit --json` prints.
#[derive(Serialize)]
struct Report<'a> {
    input: &'a str,
    frames: u32,
    width: u32,
    height: u32,
    schedule: String,
    outputs: Vec<String>,
    build_seconds: f64,
    seconds: f64,
    seconds_per_frame: f64,
    /// Seconds each frame took to render (without writing).
    render_seconds: Vec<f64>,
}

/// Render and write the turntable planned by [`plan`].
pub fn run(
    a: &RenderArgs,
    loaded: &Loaded,
    schedule: &dyn Schedule,
    opts: &RenderOptions,
    outputs: Outputs,
    paths: &[PathBuf],
) -> Result<(), CliError> {
    let n = paths.len() as u32;
    let pb = bar("orbit", n as u64);
    let start = Instant::now();
    let mut render_seconds = Vec::with_capacity(paths.len());
    let mut name = String::new();
    for i in 0..n {
        let cam = octree_render::turntable(&loaded.camera, i, n)?;
        let t = Instant::now();
        let frame = if a.direct {
            render_direct(&loaded.tree, &cam, &loaded.shading, opts)?
        } else {
            render(&loaded.tree, &cam, &loaded.shading, schedule, opts)?
        };
        render_seconds.push(t.elapsed().as_secs_f64());
        if name.is_empty() {
            name = frame.stats.schedule.to_string();
        }
        write_png(outputs.temp(i as usize), frame.width, frame.height, &frame.rgb)?;
        pb.inc(1);
    }
    pb.finish_and_clear();
    outputs.commit()?;
    let seconds = start.elapsed().as_secs_f64();
    let per_frame = seconds / n as f64;
    let out = std::io::stdout();
    let mut out = out.lock();
    let (w, h) = (loaded.camera.width(), loaded.camera.height());
    if a.json {
        let report = Report {
            input: &loaded.name,
            frames: n,
            width: w,
            height: h,
            schedule: name,
            outputs: paths.iter().map(|p| p.display().to_string()).collect(),
            build_seconds: loaded.build_seconds,
            seconds,
            seconds_per_frame: per_frame,
            render_seconds,
        };
        let text = serde_json::to_string_pretty(&report).map_err(|e| CliError(format!("cannot encode JSON: {e}")))?;
        writeln!(out, "{text}").map_err(stdout_error)?;
        return Ok(());
    }
    let render_total: f64 = render_seconds.iter().sum();
    let slowest = render_seconds.iter().copied().fold(0.0, f64::max);
    writeln!(
        out,
        "{}: {n} frames {w}x{h} {name} in {seconds:.3} s, {:.1} ms per frame (render {:.1} ms mean, {:.1} ms slowest; \
         the rest writing PNGs) -> {} .. {}",
        loaded.name,
        per_frame * 1e3,
        render_total / n as f64 * 1e3,
        slowest * 1e3,
        paths[0].display(),
        paths[paths.len() - 1].display()
    )
    .map_err(stdout_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_are_numbered_beside_the_output() {
        let p = frame_paths(Path::new("out/turn.png"), 3);
        assert_eq!(p[0], Path::new("out/turn-000.png"));
        assert_eq!(p[2], Path::new("out/turn-002.png"));
        assert_eq!(frame_paths(Path::new("t.png"), 1000)[999], Path::new("t-999.png"));
        assert_eq!(frame_paths(Path::new("t.png"), 1001)[1000], Path::new("t-1000.png"));
        assert_eq!(frame_paths(Path::new("t"), 1)[0], Path::new("t-000.png"));
    }
}
