//! `octree build`, `octree info` and `octree export-leaves`.

use std::io::{BufWriter, Write};

use octree_core::{Form, Tree};
use serde::Serialize;

use crate::error::{CliError, stdout_error};
use crate::outputs::Outputs;
use crate::{BuildArgs, ExportArgs, FormArg, InfoArgs, input, resolve_threads};

pub fn build(a: &BuildArgs) -> Result<(), CliError> {
    if !input::is_ron(&a.scene) {
        return Err(CliError(format!(
            "{}: expected a .ron scene file to build",
            a.scene.display()
        )));
    }
    let outputs = Outputs::plan(&[("-o", a.output.as_path())], &[a.scene.as_path()])?;
    let scene = octree_scene::Scene::load(&a.scene)?;
    let form = a.form.map(|f| match f {
        FormArg::Shell => Form::Shell,
        FormArg::Volume => Form::Volume,
    });
    let (tree, seconds) = input::build_scene(&scene, resolve_threads(a.threads), form)?;
    let bytes = if a.progressive {
        tree.save_progressive(outputs.temp(0), octree_core::ColourFilter::Mean)?
    } else {
        tree.save(outputs.temp(0))?
    };
    outputs.commit()?;
    let mut out = std::io::stdout().lock();
    if a.json {
        let v = serde_json::json!({
            "scene": a.scene.display().to_string(),
            "output": a.output.display().to_string(),
            "depth": tree.depth(),
            "form": tree.form().name(),
            "leaves": tree.n_leaves(),
            "bytes_on_disk": bytes,
            "progressive": a.progressive,
            "seconds": seconds,
        });
        writeln!(out, "{v:#}").map_err(stdout_error)?;
    } else {
        writeln!(
            out,
            "{} -> {}: depth {}, {} form, {} leaves, {} bytes, built in {:.3} s",
            a.scene.display(),
            a.output.display(),
            tree.depth(),
            tree.form().name(),
            tree.n_leaves(),
            bytes,
            seconds
        )
        .map_err(stdout_error)?;
    }
    Ok(())
}

#[derive(Serialize)]
struct Counts {
    intermediate: u64,
    interior_voxel: u64,
    interior_term: u64,
    boundary_voxel: u64,
    boundary_term: u64,
    leaves: u64,
}

#[derive(Serialize)]
struct MemoryJson {
    nodes: usize,
    normal: usize,
    colour: usize,
    diffuse: usize,
    surface: usize,
    total: usize,
}

impl From<octree_core::Memory> for MemoryJson {
    fn from(m: octree_core::Memory) -> MemoryJson {
        MemoryJson {
            nodes: m.nodes,
            normal: m.normal,
            colour: m.colour,
            diffuse: m.diffuse,
            surface: m.surface,
            total: m.total(),
        }
    }
}

#[derive(Serialize)]
struct ChannelsJson {
    normal: Option<String>,
    colour: Option<String>,
    diffuse: bool,
    surface: Option<String>,
    /// The surface planes' fit to the source's surface, in edges of each
    /// leaf's cell (absent without the surface channel).
    #[serde(skip_serializing_if = "Option::is_none")]
    surface_fit: Option<SurfaceFitJson>,
}

#[derive(Serialize)]
struct SurfaceFitJson {
    /// Leaves with a plane.
    planes: u64,
    /// Mean over those leaves of the largest distance of a sampled surface
    /// point from the stored plane.
    mean_error: f32,
    /// The largest such distance.
    max_error: f32,
}

#[derive(Serialize)]
struct FrameJson {
    /// Integer units per world unit.
    scale: f64,
    /// World position of the integer origin.
    offset: [f64; 3],
}

#[derive(Serialize)]
struct Info {
    file: String,
    depth: u8,
    form: &'static str,
    nodes: Counts,
    boundary_voxels: u64,
    channels: ChannelsJson,
    memory: MemoryJson,
    /// For a volume tree, the memory of its shell form.
    shell_memory: Option<MemoryJson>,
    bytes_on_disk: u64,
    bytes_per_boundary_voxel: f64,
    frame: FrameJson,
    /// A progressive file's levels: depth and bytes of each (absent for a
    /// plain file).
    #[serde(skip_serializing_if = "Option::is_none")]
    levels: Option<Vec<LevelJson>>,
}

#[derive(Serialize)]
struct LevelJson {
    depth: u8,
    bytes: u64,
}

fn load_tree(path: &std::path::Path) -> Result<Tree, CliError> {
    Ok(Tree::load(path)?)
}

pub fn info(a: &InfoArgs) -> Result<(), CliError> {
    if a.cpu {
        return cpu_info(a.json);
    }
    let path = a.tree.as_ref().expect("clap requires a tree without --cpu");
    let tree = load_tree(path)?;
    let on_disk = std::fs::metadata(path)
        .map_err(|e| CliError(format!("{}: {e}", path.display())))?
        .len();
    let k = tree.kind_counts();
    let spec = tree.channel_spec();
    let info = Info {
        file: path.display().to_string(),
        depth: tree.depth(),
        form: tree.form().name(),
        nodes: Counts {
            intermediate: k.intermediate,
            interior_voxel: k.interior_voxel,
            interior_term: k.interior_term,
            boundary_voxel: k.boundary_voxel,
            boundary_term: k.boundary_term,
            leaves: k.leaves(),
        },
        boundary_voxels: k.boundary_voxel,
        channels: ChannelsJson {
            normal: spec.normal.map(|n| format!("{n:?}")),
            colour: spec.colour.map(|c| format!("{c:?}")),
            diffuse: spec.diffuse,
            surface: spec.surface.map(|s| format!("{s:?}")),
            surface_fit: tree.channels().surface.as_ref().map(|s| SurfaceFitJson {
                planes: s.fit.planes,
                mean_error: s.fit.mean,
                max_error: s.fit.max,
            }),
        },
        memory: tree.memory().into(),
        shell_memory: (tree.form() == Form::Volume).then(|| tree.to_shell().memory().into()),
        bytes_on_disk: on_disk,
        bytes_per_boundary_voxel: if k.boundary_voxel == 0 {
            0.0
        } else {
            on_disk as f64 / k.boundary_voxel as f64
        },
        frame: FrameJson {
            scale: tree.frame().scale(),
            offset: tree.frame().offset(),
        },
        levels: Tree::progressive_levels(path)?.map(|ls| {
            ls.iter()
                .map(|l| LevelJson {
                    depth: l.depth,
                    bytes: l.len,
                })
                .collect()
        }),
    };
    let mut out = std::io::stdout().lock();
    if a.json {
        let text = serde_json::to_string_pretty(&info).map_err(|e| CliError(format!("cannot encode JSON: {e}")))?;
        writeln!(out, "{text}").map_err(stdout_error)?;
        return Ok(());
    }
    print_info(&mut out, &info).map_err(stdout_error)
}

fn print_info(out: &mut impl Write, i: &Info) -> std::io::Result<()> {
    let mem = |out: &mut dyn Write, label: &str, m: &MemoryJson| {
        writeln!(
            out,
            "{label:<17}{} total: nodes {}, normal {}, colour {}, diffuse {}, surface {}",
            m.total, m.nodes, m.normal, m.colour, m.diffuse, m.surface
        )
    };
    writeln!(out, "file             {}", i.file)?;
    writeln!(out, "depth            {}", i.depth)?;
    writeln!(out, "form             {}", i.form)?;
    writeln!(out, "intermediate     {}", i.nodes.intermediate)?;
    writeln!(out, "interior voxels  {}", i.nodes.interior_voxel)?;
    writeln!(out, "interior terms   {}", i.nodes.interior_term)?;
    writeln!(out, "boundary voxels  {}", i.nodes.boundary_voxel)?;
    writeln!(out, "boundary terms   {}", i.nodes.boundary_term)?;
    writeln!(out, "leaves           {}", i.nodes.leaves)?;
    writeln!(
        out,
        "channels         normal {}, colour {}, diffuse {}",
        i.channels.normal.as_deref().unwrap_or("none"),
        i.channels.colour.as_deref().unwrap_or("none"),
        if i.channels.diffuse { "yes" } else { "no" }
    )?;
    if let (Some(enc), Some(f)) = (&i.channels.surface, &i.channels.surface_fit) {
        writeln!(
            out,
            "surface          {enc}: {} planes, fit error mean {:.4} max {:.4} cell edges",
            f.planes, f.mean_error, f.max_error
        )?;
    }
    mem(out, "memory (bytes)", &i.memory)?;
    if let Some(s) = &i.shell_memory {
        mem(out, "as shell (bytes)", s)?;
    }
    writeln!(
        out,
        "on disk          {} bytes ({:.2} per boundary voxel)",
        i.bytes_on_disk, i.bytes_per_boundary_voxel
    )?;
    writeln!(
        out,
        "transform        integer = (world - offset) * scale; scale {}, offset ({}, {}, {})",
        i.frame.scale, i.frame.offset[0], i.frame.offset[1], i.frame.offset[2]
    )?;
    if let Some(ls) = &i.levels {
        let list: Vec<String> = ls.iter().map(|l| format!("{}: {}", l.depth, l.bytes)).collect();
        writeln!(
            out,
            "progressive      {} levels (depth: bytes) {}",
            ls.len(),
            list.join(", ")
        )?;
    }
    Ok(())
}

pub fn export_leaves(a: &ExportArgs) -> Result<(), CliError> {
    let tree = load_tree(&a.tree)?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    let mut res = Ok(());
    tree.for_each_leaf(|cell, kind, _leaf| {
        if res.is_ok() {
            let [x, y, z] = cell.cell();
            res = writeln!(out, "{} {x} {y} {z} {}", cell.depth(), kind.name());
        }
    });
    res.and_then(|()| out.flush()).map_err(stdout_error)
}

/// `octree info --cpu`: the packet kernel's paths on this CPU.
fn cpu_info(json: bool) -> Result<(), CliError> {
    use octree_trace::Simd;
    let var = std::env::var("OCTANT_SIMD").ok();
    let (chosen, why) = Simd::choice(var.as_deref());
    let paths: Vec<serde_json::Value> = Simd::ALL
        .iter()
        .map(|p| serde_json::json!({"path": p.name(), "available": p.available(), "lanes": p.lanes()}))
        .collect();
    if json {
        let v = serde_json::json!({
            "paths": paths,
            "detected": Simd::detected().name(),
            "render_uses": chosen.name(),
            "octant_simd": var,
            "note": why,
        });
        println!("{v}");
        return Ok(());
    }
    for p in Simd::ALL {
        let state = if p.available() { "available" } else { "not on this CPU" };
        println!("{:<8} {:>2} lanes  {state}", p.name(), p.lanes());
    }
    println!(
        "render uses {} ({})",
        chosen.name(),
        match &var {
            Some(v) => format!("OCTANT_SIMD={v}"),
            None => "the widest this CPU has; OCTANT_SIMD=scalar|avx2|avx512 forces one".to_string(),
        }
    );
    if let Some(w) = why {
        println!("note: {w}");
    }
    Ok(())
}
