//! The run's results and their three renderings: `report.json` (one record
//! per row and column, every value with its unit), `report.md` (the tables)
//! and the comparison with an earlier `report.json` (`--baseline`).

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;
use serde_json::{Value, json};

use super::machine::Machine;
use super::measure::{COLUMNS, Column, Encoding, Row, Spread, SweepPoint};
use super::paper::{self, PAPER_COLUMNS};

/// How a row ended.
#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ok,
    /// Its scene file does not exist (yet).
    Skipped,
    /// Loading, building or rendering failed.
    Failed,
}

#[derive(Clone, Debug, Serialize)]
pub struct RowOutcome {
    pub name: String,
    pub label: String,
    pub depth_label: String,
    /// The scene file used (or the candidates looked for).
    pub scene: String,
    pub status: Status,
    pub reason: Option<String>,
    pub note: Option<String>,
    /// Where the exact sphere surface came from, if the scene has one.
    pub exact: Option<String>,
    pub row: Option<Row>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SweepOutcome {
    pub name: String,
    pub scene: Option<String>,
    pub exact: Option<String>,
    pub skipped: Option<String>,
    pub points: Vec<SweepPoint>,
}

#[derive(Clone, Debug, Serialize)]
pub struct NormalsOutcome {
    pub name: String,
    pub scene: Option<String>,
    pub exact: Option<String>,
    pub skipped: Option<String>,
    pub encodings: Vec<Encoding>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Settings {
    pub quick: bool,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    pub reps: usize,
    pub spacing: u32,
    pub colour_tolerance: u8,
    pub rows_pattern: Option<String>,
    pub command: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Run {
    pub machine: Machine,
    pub settings: Settings,
    pub rows: Vec<RowOutcome>,
    pub sweep: Option<SweepOutcome>,
    pub normals: Option<NormalsOutcome>,
    pub failures: Vec<String>,
    pub wall_seconds: f64,
}

// ---------------------------------------------------------------- JSON

fn q(m: &mut serde_json::Map<String, Value>, name: &str, value: impl Into<Value>, unit: &str) {
    m.insert(name.to_string(), json!({"value": value.into(), "unit": unit}));
}

fn opt_f(v: Option<f64>) -> Value {
    v.map_or(Value::Null, Value::from)
}

fn spread(m: &mut serde_json::Map<String, Value>, prefix: &str, s: &Spread, unit: &str) {
    q(m, &format!("{prefix}_mean"), s.mean, unit);
    q(m, &format!("{prefix}_p50"), s.p50, unit);
    q(m, &format!("{prefix}_p99"), s.p99, unit);
    q(m, &format!("{prefix}_max"), s.max, unit);
    q(m, &format!("{prefix}_n"), s.n, "pixels");
}

fn column_record(row: &str, c: &Column, paper_row: Option<&paper::PaperRow>) -> Value {
    let mut m = serde_json::Map::new();
    q(&mut m, "seconds_1t", c.one.seconds, "s (wall)");
    q(&mut m, "us_per_ray_1t", c.one.us_per_ray, "us/effective ray (wall)");
    if let (Some(cs), Some(cu)) = (c.one.cpu_seconds, c.one.cpu_us_per_ray) {
        q(&mut m, "cpu_seconds_1t", cs, "s (CPU)");
        q(&mut m, "cpu_us_per_ray_1t", cu, "us/effective ray (CPU)");
    }
    q(&mut m, "speedup_1t", c.speedup_one, "x over full (CPU time)");
    if let Some(a) = c.all {
        q(&mut m, "seconds_all", a.seconds, "s (wall)");
        q(&mut m, "us_per_ray_all", a.us_per_ray, "us/effective ray (wall)");
        q(&mut m, "threads_all", a.threads, "threads");
    }
    if let Some(s) = c.speedup_all {
        q(&mut m, "speedup_all", s, "x over full (wall)");
    }
    q(&mut m, "rays", c.rays, "traversals");
    q(&mut m, "fork_restarts", c.fork_restarts, "traversals");
    q(&mut m, "fallbacks", c.fallbacks, "pixels");
    q(&mut m, "interpolated", c.interpolated, "pixels");
    q(&mut m, "nodes_per_ray", c.nodes_per_ray, "nodes/traversal");
    let e = &c.error;
    q(&mut m, "leaf_mismatches", e.leaf_mismatches, "pixels");
    q(&mut m, "leaf_mismatch_pct", e.leaf_mismatch_pct, "% of pixels");
    q(&mut m, "differing_pct", e.differing_pct, "% of pixels");
    q(&mut m, "psnr", opt_f(e.psnr_db), "dB (null: identical)");
    q(&mut m, "max_channel_diff", e.max_channel_diff, "levels of 255");
    spread(&mut m, "depth_err", &e.depth_voxels, "voxels");
    if let Some(s) = &c.exact_surface {
        spread(&mut m, "exact_surface_err", &s.depth_voxels, "voxels");
        spread(&mut m, "exact_surface_dist", &s.surface_voxels, "voxels");
        q(&mut m, "exact_surface_silhouette_pct", s.silhouette_pct, "% of pixels");
    }
    if let Some(p) = paper_row
        && let (Some(ps), Some(pu)) = (p.seconds_of(&c.key), p.us_per_ray(&c.key))
    {
        q(&mut m, "paper_seconds", ps, "s");
        q(&mut m, "paper_us_per_ray", pu, "us/effective ray");
        q(
            &mut m,
            "per_ray_ratio_to_paper",
            c.one.best_us() / pu,
            "ours (CPU) / paper",
        );
    }
    json!({"row": row, "column": c.key, "values": Value::Object(m)})
}

fn scene_record(o: &RowOutcome, r: &Row) -> Value {
    let mut m = serde_json::Map::new();
    q(&mut m, "depth", r.depth, "levels");
    q(&mut m, "boundary_voxels", r.boundary_voxels, "leaves");
    q(&mut m, "boundary_terms", r.boundary_terms, "leaves");
    q(&mut m, "pixels", r.pixels, "pixels");
    q(&mut m, "effective_rays", r.effective_rays, "rays");
    for (form, mem) in [("shell", &r.shell), ("volume", &r.volume)] {
        q(&mut m, &format!("{form}_memory"), mem.bytes, "bytes");
        q(&mut m, &format!("{form}_disk"), mem.disk_bytes, "bytes");
        q(&mut m, &format!("{form}_leaves"), mem.leaves, "leaves");
        q(&mut m, &format!("{form}_nodes"), mem.nodes, "nodes");
        q(&mut m, &format!("{form}_build"), mem.build_seconds, "s");
        let bv = r.boundary_voxels.max(1) as f64;
        q(
            &mut m,
            &format!("{form}_memory_per_bv"),
            mem.bytes as f64 / bv,
            "bytes/boundary voxel",
        );
        q(
            &mut m,
            &format!("{form}_disk_per_bv"),
            mem.disk_bytes as f64 / bv,
            "bytes/boundary voxel",
        );
    }
    if let Some(p) = paper::lookup(&o.name, &o.depth_label) {
        q(&mut m, "paper_boundary_voxels", p.boundary_voxels, "leaves");
        q(&mut m, "paper_effective_rays", p.effective_rays, "rays");
    }
    json!({"row": o.name, "column": "scene", "values": Value::Object(m)})
}

pub fn to_json(run: &Run) -> Value {
    let mut records = Vec::new();
    for o in &run.rows {
        match &o.row {
            Some(r) => {
                records.push(scene_record(o, r));
                for c in &r.columns {
                    records.push(column_record(&o.name, c, paper::lookup(&o.name, &o.depth_label)));
                }
            }
            None => records.push(json!({
                "row": o.name, "column": "status",
                "values": {"status": {"value": format!("{:?}", o.status).to_lowercase(), "unit": ""},
                           "reason": {"value": o.reason, "unit": ""}}
            })),
        }
    }
    if let Some(s) = &run.sweep {
        for p in &s.points {
            let mut m = serde_json::Map::new();
            q(&mut m, "boundary_voxels", p.boundary_voxels, "leaves");
            q(&mut m, "build", p.build_seconds, "s");
            q(&mut m, "seconds_1t", p.one.seconds, "s (wall)");
            q(&mut m, "cpu_seconds_1t", p.one.best(), "s (CPU)");
            q(&mut m, "cpu_us_per_ray_1t", p.one.best_us(), "us/effective ray (CPU)");
            spread(&mut m, "exact_surface_err", &p.surface.depth_voxels, "voxels");
            spread(&mut m, "exact_surface_dist", &p.surface.surface_voxels, "voxels");
            q(
                &mut m,
                "exact_surface_err_p99_world",
                p.surface.depth_voxels.p99 * p.voxel_world,
                "world units",
            );
            q(&mut m, "voxel_edge_world", p.voxel_world, "world units");
            q(
                &mut m,
                "exact_surface_silhouette_pct",
                p.surface.silhouette_pct,
                "% of pixels",
            );
            q(&mut m, "leaf_mismatch_pct", p.leaf_mismatch_pct, "% of pixels vs full");
            q(&mut m, "psnr_vs_full", opt_f(p.psnr_db), "dB (null: identical)");
            records
                .push(json!({"row": format!("{}-d{}", s.name, p.depth), "column": p.key, "values": Value::Object(m)}));
        }
    }
    if let Some(n) = &run.normals {
        for e in &n.encodings {
            let mut m = serde_json::Map::new();
            q(&mut m, "depth", e.depth, "levels");
            q(&mut m, "boundary_voxels", e.boundary_voxels, "leaves");
            q(
                &mut m,
                "normal_bytes_per_bv",
                e.normal_bytes_per_voxel,
                "bytes/boundary voxel",
            );
            q(&mut m, "memory_per_bv", e.bytes_per_voxel, "bytes/boundary voxel");
            q(&mut m, "disk_per_bv", e.disk_bytes_per_voxel, "bytes/boundary voxel");
            for (k, s) in [("stored_normal_err", &e.stored_deg), ("hit_normal_err", &e.at_hits_deg)] {
                q(&mut m, &format!("{k}_mean"), s.mean, "degrees");
                q(&mut m, &format!("{k}_p99"), s.p99, "degrees");
                q(&mut m, &format!("{k}_max"), s.max, "degrees");
            }
            q(&mut m, "seconds_1t", e.one.seconds, "s (wall)");
            q(&mut m, "cpu_seconds_1t", e.one.best(), "s (CPU)");
            q(&mut m, "psnr_vs_f32", opt_f(e.psnr_db), "dB (null: identical)");
            q(&mut m, "max_channel_diff_vs_f32", e.max_channel_diff, "levels of 255");
            q(&mut m, "differing_pct_vs_f32", e.differing_pct, "% of pixels");
            records.push(json!({"row": n.name, "column": e.encoding, "values": Value::Object(m)}));
        }
    }
    json!({
        "format": "octant bench-scenes report 1",
        "machine": run.machine,
        "settings": run.settings,
        "wall_seconds": run.wall_seconds,
        "failures": run.failures,
        "records": records,
        "rows": run.rows.iter().map(|o| json!({
            "name": o.name, "label": o.label, "depth": o.depth_label, "scene": o.scene,
            "status": o.status, "reason": o.reason, "exact_surface": o.exact,
        })).collect::<Vec<_>>(),
    })
}

// ------------------------------------------------------------ baseline

/// `(row, column, quantity) -> (value, unit)` of a report's numeric values.
fn flatten(v: &Value) -> BTreeMap<(String, String, String), (f64, String)> {
    let mut out = BTreeMap::new();
    for r in v["records"].as_array().into_iter().flatten() {
        let (Some(row), Some(col)) = (r["row"].as_str(), r["column"].as_str()) else {
            continue;
        };
        for (k, x) in r["values"].as_object().into_iter().flatten() {
            if let Some(f) = x["value"].as_f64() {
                let unit = x["unit"].as_str().unwrap_or("").to_string();
                out.insert((row.to_string(), col.to_string(), k.clone()), (f, unit));
            }
        }
    }
    out
}

/// The ratio now / before of every numeric cell both reports have, as a
/// text table (and the count of cells only one of them has).
pub fn baseline(now: &Value, before: &Value) -> String {
    let (a, b) = (flatten(now), flatten(before));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "baseline: commit {} ({}) -> now {} ({})",
        before["machine"]["commit"].as_str().unwrap_or("?"),
        before["machine"]["date"].as_str().unwrap_or("?"),
        now["machine"]["commit"].as_str().unwrap_or("?"),
        now["machine"]["date"].as_str().unwrap_or("?"),
    );
    let _ = writeln!(
        s,
        "{:<22} {:<12} {:<30} {:>14} {:>14} {:>8}  unit",
        "row", "column", "quantity", "before", "now", "ratio"
    );
    let mut only = 0;
    for (k, (v, unit)) in &a {
        let Some((w, _)) = b.get(k) else {
            only += 1;
            continue;
        };
        let ratio = if *w == 0.0 {
            if *v == 0.0 { "=".to_string() } else { "new".to_string() }
        } else {
            format!("{:.3}", v / w)
        };
        let _ = writeln!(
            s,
            "{:<22} {:<12} {:<30} {:>14} {:>14} {:>8}  {unit}",
            k.0,
            k.1,
            k.2,
            num(*w),
            num(*v),
            ratio
        );
    }
    let gone = b.keys().filter(|k| !a.contains_key(*k)).count();
    let _ = writeln!(s, "{only} cell(s) only in this run, {gone} only in the baseline");
    s
}

/// The frame-time ratios now / before, one line per row and a column per
/// schedule (one thread CPU, and all threads wall): the Markdown summary of
/// a baseline comparison (every cell is in `baseline.txt`).
pub fn baseline_summary(now: &Value, before: &Value) -> String {
    let (a, b) = (flatten(now), flatten(before));
    let cols: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
    let mut rows: Vec<String> = a.keys().map(|k| k.0.clone()).collect();
    rows.dedup();
    let ratio = |row: &str, col: &str, q: &str| -> String {
        let k = (row.to_string(), col.to_string(), q.to_string());
        match (a.get(&k), b.get(&k)) {
            (Some((x, _)), Some((y, _))) if *y > 0.0 => format!("{:.2}", x / y),
            _ => "-".into(),
        }
    };
    let mut s = format!(
        "Frame time now / in the baseline (commit {}, {}); below 1 is faster. Every cell: `baseline.txt`.\n\n",
        before["machine"]["commit"].as_str().unwrap_or("?"),
        before["machine"]["date"].as_str().unwrap_or("?")
    );
    let _ = writeln!(
        s,
        "| row | {} |",
        cols.iter().map(|c| short(c)).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(s, "|---|{}", "---:|".repeat(cols.len()));
    for row in rows
        .iter()
        .filter(|r| a.contains_key(&((*r).clone(), "full".into(), "seconds_1t".into())))
    {
        let cells: Vec<String> = cols
            .iter()
            .map(|c| {
                let one = match ratio(row, c, "cpu_seconds_1t").as_str() {
                    "-" => ratio(row, c, "seconds_1t"),
                    r => r.to_string(),
                };
                format!("{one} / {}", ratio(row, c, "seconds_all"))
            })
            .collect();
        let _ = writeln!(s, "| {row} | {} |", cells.join(" | "));
    }
    s.push_str("\nEach cell: one thread (CPU time where both runs have it) / all threads (wall).\n");
    s
}

fn num(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-3) {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

// ------------------------------------------------------------ Markdown

fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

fn mib(b: u64) -> String {
    format!("{:.2} MiB", b as f64 / (1024.0 * 1024.0))
}

fn psnr(p: Option<f64>) -> String {
    p.map_or("inf".into(), |p| format!("{p:.1}"))
}

fn short(key: &str) -> &str {
    match key {
        "area+colour" => "area + colour",
        k => k,
    }
}

pub fn to_markdown(run: &Run, baseline_text: Option<&str>) -> String {
    let m = &run.machine;
    let st = &run.settings;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Octant bench-scenes report{}\n",
        if st.quick { " (--quick)" } else { "" }
    );
    let _ = writeln!(
        s,
        "- Machine: {} ({} logical CPUs, {}); all-thread figures use {} threads; load average {} at the start, {} at the end",
        m.cpu,
        m.cores,
        m.os,
        m.threads,
        m.load_start.map_or("?".into(), |l| format!("{l:.2}")),
        m.load_end.map_or("?".into(), |l| format!("{l:.2}")),
    );
    let _ = writeln!(
        s,
        "- Commit: `{}`{}; {}",
        m.commit,
        if m.dirty_files > 0 {
            format!(" with {} uncommitted tracked file(s) in the tree", m.dirty_files)
        } else {
            String::new()
        },
        m.rustc
    );
    let _ = writeln!(s, "- Date: {}; wall time {:.0} s", m.date, run.wall_seconds);
    let _ = writeln!(
        s,
        "- Frames: {}x{}, fastest of {} run(s) per cell; coherence spacing {} (exact: blocks of {}), colour tolerance {}",
        st.width,
        st.height,
        st.reps,
        st.spacing,
        octree_render::EXACT_BLOCK,
        st.colour_tolerance
    );
    let _ = writeln!(s, "- Command: `{}`\n", st.command);
    if !run.failures.is_empty() {
        let _ = writeln!(s, "**FAILURES**\n");
        for f in &run.failures {
            let _ = writeln!(s, "- {f}");
        }
        s.push('\n');
    }
    let ok: Vec<(&RowOutcome, &Row)> = run.rows.iter().filter_map(|o| o.row.as_ref().map(|r| (o, r))).collect();

    // Table 1, single thread.
    let _ = writeln!(
        s,
        "## CPU seconds per frame (microseconds per effective ray), one thread\n\n\
         The paper's Table 1 layout; `exact` and `float` are ours. CPU time of the one worker thread from \
         its first tile to its last (tracing and shading; the direct renderer: the whole call), fastest \
         of the runs: what the frame takes with a core to itself. Wall-clock figures follow.\n"
    );
    let head: Vec<&str> = COLUMNS.iter().map(|c| short(c.0)).collect();
    let _ = writeln!(
        s,
        "| scene | depth | boundary voxels | effective rays | {} |",
        head.join(" | ")
    );
    let _ = writeln!(s, "|---|---|---:|---:|{}", "---:|".repeat(head.len()));
    for (o, r) in &ok {
        let cells: Vec<String> = r
            .columns
            .iter()
            .map(|c| format!("{:.3} ({:.2})", c.one.best(), c.one.best_us()))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            o.label,
            o.depth_label,
            thousands(r.boundary_voxels),
            thousands(r.effective_rays),
            cells.join(" | ")
        );
    }

    // Wall clock, one thread.
    let _ = writeln!(
        s,
        "\n## Wall seconds per frame (microseconds per effective ray), one thread\n\n\
         Includes image assembly; inflated by any other load on the machine.\n"
    );
    let _ = writeln!(s, "| scene | depth | {} |", head.join(" | "));
    let _ = writeln!(s, "|---|---|{}", "---:|".repeat(head.len()));
    for (o, r) in &ok {
        let cells: Vec<String> = r
            .columns
            .iter()
            .map(|c| format!("{:.3} ({:.2})", c.one.seconds, c.one.us_per_ray))
            .collect();
        let _ = writeln!(s, "| {} | {} | {} |", o.label, o.depth_label, cells.join(" | "));
    }

    // All threads.
    let _ = writeln!(
        s,
        "\n## Wall seconds per frame (microseconds per effective ray), {} threads\n\nThe direct renderer is serial (its one-thread wall figure is repeated).\n",
        m.threads
    );
    let _ = writeln!(s, "| scene | depth | {} |", head.join(" | "));
    let _ = writeln!(s, "|---|---|{}", "---:|".repeat(head.len()));
    for (o, r) in &ok {
        let cells: Vec<String> = r
            .columns
            .iter()
            .map(|c| {
                let t = c.all.unwrap_or(c.one);
                format!("{:.3} ({:.2})", t.seconds, t.us_per_ray)
            })
            .collect();
        let _ = writeln!(s, "| {} | {} | {} |", o.label, o.depth_label, cells.join(" | "));
    }

    // Speed-ups.
    let _ = writeln!(
        s,
        "\n## Speed-up over full tracing (one thread, CPU time / {} threads, wall)\n",
        m.threads
    );
    let _ = writeln!(s, "| scene | depth | {} |", head[1..].join(" | "));
    let _ = writeln!(s, "|---|---|{}", "---:|".repeat(head.len() - 1));
    for (o, r) in &ok {
        let cells: Vec<String> = r.columns[1..]
            .iter()
            .map(|c| match c.speedup_all {
                Some(a) => format!("{:.2} / {:.2}", c.speedup_one, a),
                None => format!("{:.2} / -", c.speedup_one),
            })
            .collect();
        let _ = writeln!(s, "| {} | {} | {} |", o.label, o.depth_label, cells.join(" | "));
    }

    // Errors.
    let _ = writeln!(
        s,
        "\n## Error against full tracing, and the work done\n\n\
         Leaf mismatch: pixels whose hit leaf differs from full tracing's (a hit against a miss counts). \
         Depth error: |depth - full's depth| in voxels of the tree's depth limit, over pixels where both hit. \
         PSNR over all pixels and channels (inf: identical). Rays: traversals started (root or fork); \
         fallbacks: restarts that found nothing and were traced again; interpolated: pixels filled by colour coherence.\n"
    );
    let _ = writeln!(
        s,
        "| scene | depth | schedule | leaf mismatch % | differing px % | PSNR dB | max channel diff | depth err max (vox) | depth err p99 (vox) | rays | fallbacks | interpolated | nodes/ray |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (o, r) in &ok {
        for c in &r.columns[1..] {
            let e = &c.error;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} | {:.3} | {} | {} | {:.2} | {:.2} | {} | {} | {} | {:.1} |",
                o.label,
                o.depth_label,
                short(&c.key),
                e.leaf_mismatch_pct,
                e.differing_pct,
                psnr(e.psnr_db),
                e.max_channel_diff,
                e.depth_voxels.max,
                e.depth_voxels.p99,
                thousands(c.rays),
                thousands(c.fallbacks),
                thousands(c.interpolated),
                c.nodes_per_ray
            );
        }
    }

    // Memory.
    let _ = writeln!(
        s,
        "\n## Memory and build\n\n\
         In memory: node array plus attribute channels. On disk: the `.oct` bytes (zstd). \
         Per boundary voxel: bytes / boundary voxels. Build: {} threads, from the source to the tree.\n",
        m.threads
    );
    let _ = writeln!(
        s,
        "| scene | depth | boundary voxels | boundary terms | volume in memory | volume on disk | shell in memory | shell on disk | volume B/bv | shell B/bv | shell disk B/bv | build shell s | build volume s |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (o, r) in &ok {
        let bv = r.boundary_voxels.max(1) as f64;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} |",
            o.label,
            o.depth_label,
            thousands(r.boundary_voxels),
            thousands(r.boundary_terms),
            mib(r.volume.bytes),
            mib(r.volume.disk_bytes),
            mib(r.shell.bytes),
            mib(r.shell.disk_bytes),
            r.volume.bytes as f64 / bv,
            r.shell.bytes as f64 / bv,
            r.shell.disk_bytes as f64 / bv,
            r.shell.build_seconds,
            r.volume.build_seconds
        );
    }

    // The paper beside ours.
    let _ = writeln!(
        s,
        "\n## The paper's Table 1 beside ours (one thread)\n\n\
         Each cell: our microseconds per effective ray (CPU time, one thread) / the paper's (Athlon-1800, \
         2004, wall time on a dedicated machine) = ratio. \
         Below 1 we are faster per ray. The paper's effective rays differ from ours (other cameras), \
         so compare per ray, not per frame.\n"
    );
    let _ = writeln!(
        s,
        "| scene | depth | boundary voxels ours / paper | effective rays ours / paper | {} |",
        PAPER_COLUMNS.iter().map(|c| short(c)).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(s, "|---|---|---:|---:|{}", "---:|".repeat(PAPER_COLUMNS.len()));
    for (o, r) in &ok {
        let Some(p) = paper::lookup(&o.name, &o.depth_label) else {
            continue;
        };
        let cells: Vec<String> = PAPER_COLUMNS
            .iter()
            .map(|k| {
                let ours = r.columns.iter().find(|c| c.key == *k).map(|c| c.one.best_us());
                match (ours, p.us_per_ray(k)) {
                    (Some(a), Some(b)) => format!("{a:.2} / {b:.2} = {:.2}", a / b),
                    (Some(a), None) => format!("{a:.2} / -"),
                    _ => "-".into(),
                }
            })
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} / {} | {} / {} | {} |",
            o.label,
            o.depth_label,
            thousands(r.boundary_voxels),
            thousands(p.boundary_voxels),
            thousands(r.effective_rays),
            thousands(p.effective_rays),
            cells.join(" | ")
        );
    }

    // Exact-surface error of the rows that have one.
    let exact_rows: Vec<&(&RowOutcome, &Row)> = ok
        .iter()
        .filter(|(_, r)| r.columns.iter().any(|c| c.exact_surface.is_some()))
        .collect();
    if !exact_rows.is_empty() {
        let _ = writeln!(
            s,
            "\n## Depth error against the exact sphere surface\n\n\
             For scenes made of spheres (the molecule), in voxels of the tree's depth limit. Along the ray: \
             per pixel where both hit, the distance along the ray from the hit voxel's entry point to the first \
             exact intersection of the same ray with the balls. A ray that grazes a ball hits its voxels but \
             passes the ball itself, so the tail of this measure is the distance to whatever the exact ray \
             meets behind. To the surface: the distance from the voxel entry point to the nearest exact \
             surface (at most a voxel diagonal, 1.73, where the hit voxel holds the surface). Silhouette: \
             pixels where only one of the two hits.\n"
        );
        let _ = writeln!(
            s,
            "| scene | depth | schedule | along ray median | mean | p99 | max | to surface mean | p99 | max | silhouette % |"
        );
        let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
        for (o, r) in exact_rows {
            for c in &r.columns {
                if let Some(e) = &c.exact_surface {
                    let (d, t) = (&e.depth_voxels, &e.surface_voxels);
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {:.3} | {:.3} | {:.2} | {:.1} | {:.3} | {:.3} | {:.2} | {:.3} |",
                        o.label,
                        o.depth_label,
                        short(&c.key),
                        d.p50,
                        d.mean,
                        d.p99,
                        d.max,
                        t.mean,
                        t.p99,
                        t.max,
                        e.silhouette_pct
                    );
                }
            }
        }
    }

    // Speed against error.
    if let Some(sw) = &run.sweep {
        let _ = writeln!(s, "\n## Speed against error: {}\n", sw.name);
        match &sw.skipped {
            Some(why) => {
                let _ = writeln!(s, "Skipped: {why}");
            }
            None => {
                let _ = writeln!(
                    s,
                    "Scene `{}`, exact surface: {}. One thread. Error: hit depth against the exact sphere \
                     surface (voxels of that depth). `lod N px`: view-dependent rendering (`LodSchedule`, \
                     nodes under N pixels shaded from their aggregates) at the last depth; its build time \
                     includes the aggregates. `max-depth D`: the last depth's tree truncated to D \
                     (`--max-depth`), full tracing; its leaf-mismatch column counts hit against miss only \
                     (a truncated tree numbers its leaves anew), its depth column is D. \
                     `full+surface`, `exact+surface`: the same depth built with the sub-voxel surface \
                     channel (`channels.surface: Some(Plane8)`), hits on its planes; their leaf-mismatch \
                     column is against voxel-hit full tracing (a ray that passes a clipped voxel counts). \
                     Plot: `speed-vs-error.svg`.\n",
                    sw.scene.as_deref().unwrap_or("?"),
                    sw.exact.as_deref().unwrap_or("?")
                );
                let _ = writeln!(
                    s,
                    "| depth | voxel (world) | boundary voxels | build s | schedule | CPU s/frame | us/ray | nodes/ray | along ray median (vox) | mean (vox) | p99 (vox) | max (vox) | to surface mean (vox) | max (vox) | to surface mean (world) | silhouette % | leaf mismatch vs full % | PSNR vs full dB |"
                );
                let _ = writeln!(
                    s,
                    "|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
                );
                for p in &sw.points {
                    let v = p.voxel_world;
                    let (e, t) = (&p.surface.depth_voxels, &p.surface.surface_voxels);
                    let _ = writeln!(
                        s,
                        "| {} | {:.4} | {} | {:.2} | {} | {:.3} | {:.2} | {:.1} | {:.3} | {:.3} | {:.2} | {:.1} | {:.3} | {:.2} | {:.4} | {:.3} | {:.3} | {} |",
                        p.depth,
                        v,
                        thousands(p.boundary_voxels),
                        p.build_seconds,
                        short(&p.key),
                        p.one.best(),
                        p.one.best_us(),
                        p.nodes_per_ray,
                        e.p50,
                        e.mean,
                        e.p99,
                        e.max,
                        t.mean,
                        t.max,
                        t.mean * v,
                        p.surface.silhouette_pct,
                        p.leaf_mismatch_pct,
                        if p.key == "full" { "-".into() } else { psnr(p.psnr_db) }
                    );
                }
            }
        }
    }

    // Normal encodings.
    if let Some(n) = &run.normals {
        let _ = writeln!(s, "\n## Memory against error: normal encodings ({})\n", n.name);
        match &n.skipped {
            Some(why) => {
                let _ = writeln!(s, "Skipped: {why}");
            }
            None => {
                let _ = writeln!(
                    s,
                    "Scene `{}`, exact surface: {}. Stored: the decoded normal of every boundary voxel against \
                     the exact normal of the ball nearest its centre (what the builder encodes). At hits: the \
                     hit voxel's normal against the exact normal at the exact hit of the same ray, over the \
                     pixels where the two hits lie within 1.75 voxels of each other along the ray (the same \
                     surface; the share is given), which adds the voxelisation's own error. PSNR and max diff: the full-tracing image against the F32x3 one.\n",
                    n.scene.as_deref().unwrap_or("?"),
                    n.exact.as_deref().unwrap_or("?")
                );
                let _ = writeln!(
                    s,
                    "| encoding | depth | normal B/bv | tree B/bv | disk B/bv | stored mean ° | stored max ° | at hits (share) | at hits mean ° | at hits p99 ° | at hits max ° | full CPU s | PSNR vs F32x3 dB | max diff | differing % |"
                );
                let _ = writeln!(
                    s,
                    "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
                );
                for e in &n.encodings {
                    let is_ref = e.encoding == "F32x3";
                    let _ = writeln!(
                        s,
                        "| {} | {} | {:.2} | {:.2} | {:.2} | {:.4} | {:.4} | {:.1}% | {:.3} | {:.3} | {:.2} | {:.3} | {} | {} | {:.3} |",
                        e.encoding,
                        e.depth,
                        e.normal_bytes_per_voxel,
                        e.bytes_per_voxel,
                        e.disk_bytes_per_voxel,
                        e.stored_deg.mean,
                        e.stored_deg.max,
                        100.0 * e.at_hits_deg.n as f64 / e.both_hit.max(1) as f64,
                        e.at_hits_deg.mean,
                        e.at_hits_deg.p99,
                        e.at_hits_deg.max,
                        e.one.best(),
                        if is_ref { "(reference)".into() } else { psnr(e.psnr_db) },
                        e.max_channel_diff,
                        e.differing_pct
                    );
                }
            }
        }
    }

    // Rows not measured.
    let missing: Vec<&RowOutcome> = run.rows.iter().filter(|o| o.row.is_none()).collect();
    if !missing.is_empty() {
        let _ = writeln!(s, "\n## Rows not measured\n");
        let _ = writeln!(s, "| row | scene | status | why |");
        let _ = writeln!(s, "|---|---|---|---|");
        for o in missing {
            let _ = writeln!(
                s,
                "| {} ({} {}) | {} | {} | {} |",
                o.name,
                o.label,
                o.depth_label,
                o.scene,
                match o.status {
                    Status::Skipped => "**skipped**",
                    Status::Failed => "**failed**",
                    Status::Ok => "ok",
                },
                o.reason.as_deref().unwrap_or("").replace('|', "\\|").replace('\n', " ")
            );
        }
    }
    let notes: Vec<&RowOutcome> = run
        .rows
        .iter()
        .filter(|o| o.note.is_some() || o.row.is_some())
        .collect();
    if !notes.is_empty() {
        let _ = writeln!(s, "\n## Scenes used\n");
        for o in notes {
            let _ = writeln!(
                s,
                "- `{}`: {}{}",
                o.name,
                o.scene,
                o.note.as_ref().map(|n| format!(" ({n})")).unwrap_or_default()
            );
        }
    }
    if let Some(b) = baseline_text {
        let _ = writeln!(s, "\n## Against the baseline\n\n{b}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousands_separators() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(1_639_389), "1,639,389");
    }

    #[test]
    fn baseline_ratios() {
        let a = json!({"machine": {}, "records": [
            {"row": "r", "column": "full", "values": {"seconds_1t": {"value": 2.0, "unit": "s"}, "x": {"value": 1.0, "unit": ""}}}
        ]});
        let b = json!({"machine": {}, "records": [
            {"row": "r", "column": "full", "values": {"seconds_1t": {"value": 4.0, "unit": "s"}}}
        ]});
        let t = baseline(&a, &b);
        assert!(t.contains("0.500"), "{t}");
        assert!(t.contains("1 cell(s) only in this run"), "{t}");
    }
}
