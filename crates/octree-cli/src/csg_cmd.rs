//! `octree csg`: two volume trees combined by `octree_core::combine`, the
//! result written atomically by `Tree::save`.
//!
//! Every check that can name a file is made here first (shell given,
//! different frames), so the message says which operand is at fault; the
//! rest (channels) is the library's, prefixed with the operation and files.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use octree_core::{ErrorKind, Form, Op, Tree};

use crate::error::{CliError, stdout_error};
use crate::outputs::Outputs;
use crate::progress::spinner;
use crate::{CsgArgs, FormArg, OpArg};

fn load_volume(p: &Path, op: Op) -> Result<Tree, CliError> {
    let t = Tree::load(p)?;
    if t.form() != Form::Volume {
        return Err(CliError(format!(
            "{}: a {} tree; csg {} needs volume trees (build it with `octree build SCENE.ron --form volume`)",
            p.display(),
            t.form().name(),
            op.name()
        )));
    }
    Ok(t)
}

pub fn run(a: &CsgArgs) -> Result<(), CliError> {
    let op = match a.op {
        OpArg::Union => Op::Union,
        OpArg::Intersection => Op::Intersection,
        OpArg::Difference => Op::Difference,
        OpArg::Xor => Op::Xor,
    };
    let outputs = Outputs::plan(&[("-o", a.output.as_path())], &[a.a.as_path(), a.b.as_path()])?;
    let start = Instant::now();
    let pb = spinner("loading");
    let loaded = load_volume(&a.a, op).and_then(|ta| Ok((ta, load_volume(&a.b, op)?)));
    let (ta, tb) = match loaded {
        Ok(t) => t,
        Err(e) => {
            pb.finish_and_clear();
            return Err(e);
        }
    };
    let (fa, fb) = (ta.frame(), tb.frame());
    if fa != fb {
        pb.finish_and_clear();
        return Err(CliError(format!(
            "{} and {}: different frames (scale {}, offset {:?} against scale {}, offset {:?}); \
             csg needs trees built in one scene box (give their scenes the same `scene_box`)",
            a.a.display(),
            a.b.display(),
            fa.scale(),
            fa.offset(),
            fb.scale(),
            fb.offset()
        )));
    }
    pb.set_message("combining");
    let res = octree_core::combine(&ta, &tb, op);
    pb.finish_and_clear();
    let tree = res.map_err(|e| {
        let m = match e.kind() {
            ErrorKind::Invalid(m) => m.clone(),
            _ => e.to_string(),
        };
        CliError(format!("csg {} {} {}: {m}", op.name(), a.a.display(), a.b.display()))
    })?;
    let tree = match a.form {
        FormArg::Volume => tree,
        FormArg::Shell => tree.to_shell(),
    };
    let bytes = tree.save(outputs.temp(0))?;
    outputs.commit()?;
    let seconds = start.elapsed().as_secs_f64();
    let k = tree.kind_counts();
    let mut out = std::io::stdout().lock();
    if a.json {
        let v = serde_json::json!({
            "op": op.name(),
            "a": a.a.display().to_string(),
            "b": a.b.display().to_string(),
            "output": a.output.display().to_string(),
            "depth": tree.depth(),
            "form": tree.form().name(),
            "leaves": tree.n_leaves(),
            "boundary_voxels": k.boundary_voxel,
            "bytes_on_disk": bytes,
            "seconds": seconds,
        });
        writeln!(out, "{v:#}").map_err(stdout_error)?;
    } else {
        writeln!(
            out,
            "{} {} {} -> {}: depth {}, {} form, {} leaves ({} boundary voxels), {} bytes, in {:.3} s",
            a.a.display(),
            op.name(),
            a.b.display(),
            a.output.display(),
            tree.depth(),
            tree.form().name(),
            tree.n_leaves(),
            k.boundary_voxel,
            bytes,
            seconds
        )
        .map_err(stdout_error)?;
    }
    Ok(())
}
