//! Checking a parsed scene: every value in range, every data file
//! readable, analytic sources fitted, each fault named by the scene file and
//! the field. A [`Scene`](crate::Scene) exists only once this passed.
//!
//! Not here: parsing (`parse`), reading data files (`data`, at build time).

use std::path::Path;

use octree_core::MAX_DEPTH;
use octree_light::{Light, MAX_LIGHTS};
use octree_render::{Camera, MAX_IMAGE_SIDE};

use crate::build::{expr_of, fit};
use crate::data::{self, Ctx};
use crate::error::SceneError;
use crate::schema::{ClipDef, LightingDef, SceneDef, Source, SphereDef, TreeDef, VolumeFile};

fn finite(v: &[f64]) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// Check a box given as `min`/`max` under `field`.
fn check_box(min: &[f64; 3], max: &[f64; 3], field: &str, file: &str) -> Result<(), SceneError> {
    let bad = |f: String, m: String| Err(SceneError::invalid(file, f, m));
    if !finite(min) {
        return bad(format!("{field}.min"), format!("{min:?} is not finite"));
    }
    if !finite(max) {
        return bad(format!("{field}.max"), format!("{max:?} is not finite"));
    }
    if (0..3).any(|a| min[a] >= max[a]) {
        return bad(
            format!("{field}.max"),
            format!("{max:?} must exceed min {min:?} on every axis"),
        );
    }
    Ok(())
}

/// What checking a source needs: the file for messages, the folder paths
/// resolve against, the scene's depth, and whether `Csg` is allowed here.
struct CheckCtx<'a> {
    ctx: Ctx<'a>,
    csg_allowed: bool,
}

fn check_source(s: &Source, field: &str, cc: &CheckCtx<'_>) -> Result<(), SceneError> {
    let file = cc.ctx.file;
    let bad = |f: String, m: String| Err(SceneError::invalid(file, f, m));
    let readable = |p: &Path, f: String| match data::check_readable(&cc.ctx, p) {
        Ok(()) => Ok(()),
        Err(m) => bad(f, m),
    };
    let iso = |v: f64, f: String| {
        if v.is_finite() {
            Ok(())
        } else {
            bad(f, format!("{v} is not finite"))
        }
    };
    let positive = |v: f64, f: String| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            bad(f, format!("{v} must be finite and > 0"))
        }
    };
    let clip = |c: &Option<ClipDef>, f: String| match c {
        Some(c) => check_box(&c.min, &c.max, &f, file),
        None => Ok(()),
    };
    let sphere = |d: &SphereDef, f: String| {
        if !finite(&d.centre) {
            return bad(format!("{f}.centre"), format!("{:?} is not finite", d.centre));
        }
        positive(d.radius, format!("{f}.radius"))
    };
    let nested = CheckCtx {
        ctx: Ctx { ..cc.ctx },
        csg_allowed: false,
    };
    match s {
        Source::Sphere(d) => sphere(d, format!("{field}.Sphere")),
        Source::Spheres(v) => {
            if v.is_empty() {
                return bad(format!("{field}.Spheres"), "needs at least one sphere".into());
            }
            for (i, d) in v.iter().enumerate() {
                sphere(d, format!("{field}.Spheres[{i}]"))?;
            }
            Ok(())
        }
        Source::Box(b) => check_box(&b.min, &b.max, &format!("{field}.Box"), file),
        Source::Union(v) => {
            if v.is_empty() {
                return bad(format!("{field}.Union"), "needs at least one member".into());
            }
            for (i, m) in v.iter().enumerate() {
                check_source(m, &format!("{field}.Union[{i}]"), &nested)?;
            }
            Ok(())
        }
        Source::Molecule(d) => readable(&d.path, format!("{field}.Molecule.path")),
        Source::Ocean(d) => {
            let f = format!("{field}.Ocean");
            iso(d.iso, format!("{f}.iso"))?;
            positive(d.level_height, format!("{f}.level_height"))?;
            if let Some(r) = d.refine
                && !(1..=16).contains(&r)
            {
                return bad(format!("{f}.refine"), format!("{r} is outside 1..=16"));
            }
            if let Some(r) = &d.region
                && !(r.lon.0.is_finite() && r.lat.0.is_finite() && r.lon.0 < r.lon.1 && r.lat.0 < r.lat.1)
            {
                return bad(
                    format!("{f}.region"),
                    format!(
                        "lon {:?}, lat {:?}: each must be an increasing pair of finite degrees",
                        r.lon, r.lat
                    ),
                );
            }
            clip(&d.clip, format!("{f}.clip"))?;
            readable(&d.path, format!("{f}.path"))
        }
        Source::Volume(d) => {
            let f = format!("{field}.Volume");
            iso(d.iso, format!("{f}.iso"))?;
            if d.series.is_some() && !matches!(d.file, VolumeFile::Dicom(_)) {
                return bad(
                    format!("{f}.series"),
                    "picks a DICOM series: only for file: Dicom(..)".into(),
                );
            }
            clip(&d.clip, format!("{f}.clip"))?;
            match &d.file {
                VolumeFile::Nifti(p) => readable(p, format!("{f}.file.Nifti")),
                VolumeFile::Dicom(p) => match data::check_exists(&cc.ctx, p) {
                    Ok(()) => Ok(()),
                    Err(m) => bad(format!("{f}.file.Dicom"), m),
                },
                VolumeFile::Raw(r) => {
                    let rf = format!("{f}.file.Raw");
                    let n = r.dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
                    if r.dims.iter().any(|&d| d < 2) || n.is_none_or(|n| n > 1 << 32) {
                        return bad(
                            format!("{rf}.dims"),
                            format!("{:?}: each must be at least 2, at most 2^32 samples in all", r.dims),
                        );
                    }
                    if !r.spacing.iter().all(|s| s.is_finite() && *s > 0.0) {
                        return bad(
                            format!("{rf}.spacing"),
                            format!("{:?} must be finite and > 0", r.spacing),
                        );
                    }
                    readable(&r.path, format!("{rf}.path"))
                }
            }
        }
        Source::CtPhantom(d) => {
            let f = format!("{field}.CtPhantom");
            if !(2..=512).contains(&d.samples) {
                return bad(format!("{f}.samples"), format!("{} is outside 2..=512", d.samples));
            }
            iso(d.iso, format!("{f}.iso"))?;
            clip(&d.clip, format!("{f}.clip"))
        }
        Source::Blobs(d) => {
            let f = format!("{field}.Blobs");
            if !(3..=1024).contains(&d.samples) {
                return bad(format!("{f}.samples"), format!("{} is outside 3..=1024", d.samples));
            }
            iso(d.iso, format!("{f}.iso"))
        }
        Source::City(d) => {
            let f = format!("{field}.City");
            for (name, v) in [("terrain_depth", d.terrain_depth), ("building_depth", d.building_depth)] {
                if let Some(v) = v
                    && (v == 0 || v > cc.ctx.depth)
                {
                    return bad(
                        format!("{f}.{name}"),
                        format!("{v} is outside 1..={} (the scene's depth)", cc.ctx.depth),
                    );
                }
            }
            readable(&d.terrain, format!("{f}.terrain"))?;
            readable(&d.heightmap, format!("{f}.heightmap"))?;
            if let Some(t) = &d.texture {
                readable(t, format!("{f}.texture"))?;
            }
            if let Some(b) = &d.buildings {
                readable(b, format!("{f}.buildings"))?;
            }
            Ok(())
        }
        Source::Vox(d) => {
            let f = format!("{field}.Vox");
            positive(d.voxel_size, format!("{f}.voxel_size"))?;
            readable(&d.path, format!("{f}.path"))
        }
        Source::PointCloud(d) => {
            let f = format!("{field}.PointCloud");
            if let Some(b) = &d.world_box {
                check_box(&b.min, &b.max, &format!("{f}.box"), file)?;
            }
            if d.classes.as_ref().is_some_and(Vec::is_empty) {
                return bad(
                    format!("{f}.classes"),
                    "is empty: no point would be kept (None keeps all)".into(),
                );
            }
            readable(&d.path, format!("{f}.path"))
        }
        Source::Csg(c) => {
            if !cc.csg_allowed {
                return bad(
                    format!("{field}.Csg"),
                    "a Csg source may stand only at the top of `source` or inside another Csg \
                     (write Csg((op: Union, ..)) instead of a Union around it)"
                        .into(),
                );
            }
            check_source(&c.a, &format!("{field}.Csg.a"), cc)?;
            check_source(&c.b, &format!("{field}.Csg.b"), cc)
        }
        Source::Tree(_) => bad(
            format!("{field}.Tree"),
            "a Tree source may stand only alone at the top of `source` (a built tree is not combined here: \
             use `octree csg` on volume trees)"
                .into(),
        ),
    }
}

/// Check a `Tree` source at the top of `source`: its file can be opened,
/// its depth is in range, and no field asks to change its geometry.
fn check_tree(d: &TreeDef, def: &SceneDef, ctx: &Ctx<'_>) -> Result<(), SceneError> {
    let bad = |f: &str, m: String| Err(SceneError::invalid(ctx.file, f, m));
    if let Some(m) = d.max_depth
        && m > MAX_DEPTH
    {
        return bad("source.Tree.max_depth", format!("{m} is outside 0..={MAX_DEPTH}"));
    }
    for (f, set) in [("clip", def.clip.is_some()), ("scene_box", def.scene_box.is_some())] {
        if set {
            return bad(
                f,
                "a Tree source is rendered as built: it cannot be clipped or refitted (give the clip or \
                 scene box to the scene that built it)"
                    .into(),
            );
        }
    }
    match data::check_readable(ctx, &d.path) {
        Ok(()) => Ok(()),
        Err(m) => bad("source.Tree.path", m),
    }
}

/// Whether a source reads data files (or makes the CT phantom): such
/// sources are loaded only when built.
fn has_data(s: &Source) -> bool {
    match s {
        Source::Sphere(_) | Source::Spheres(_) | Source::Box(_) => false,
        Source::Union(v) => v.iter().any(has_data),
        Source::Csg(c) => has_data(&c.a) || has_data(&c.b),
        _ => true,
    }
}

pub(crate) fn check(def: &SceneDef, file: &str, base: &Path) -> Result<(), SceneError> {
    let bad = |f: &str, m: String| Err(SceneError::invalid(file, f, m));
    if def.depth == 0 || def.depth > MAX_DEPTH {
        return bad("depth", format!("{} is outside 1..={MAX_DEPTH}", def.depth));
    }
    let cc = CheckCtx {
        ctx: Ctx {
            file,
            base,
            depth: def.depth,
        },
        csg_allowed: true,
    };
    match &def.source {
        Source::Tree(d) => check_tree(d, def, &cc.ctx)?,
        s => check_source(s, "source", &cc)?,
    }
    if let Some(c) = &def.clip {
        check_box(&c.min, &c.max, "clip", file)?;
    }
    if let Some(c) = &def.scene_box {
        check_box(&c.min, &c.max, "scene_box", file)?;
    }
    if !(def.margin.is_finite() && (0.0..=10.0).contains(&def.margin)) {
        return bad("margin", format!("{} is outside 0..=10", def.margin));
    }
    if def.lights.is_empty() || def.lights.len() > MAX_LIGHTS {
        return bad(
            "lights",
            format!("{} lights given; 1 to {MAX_LIGHTS} are supported", def.lights.len()),
        );
    }
    for (i, l) in def.lights.iter().enumerate() {
        if let Err(e) = Light::new(l.dir, l.intensity) {
            return bad(&format!("lights[{i}]"), e.to_string());
        }
    }
    if !(def.ambient.is_finite() && (0.0..=1.0).contains(&def.ambient)) {
        return bad("ambient", format!("{} is outside 0..=1", def.ambient));
    }
    if def.lighting == LightingDef::Precomputed && def.channels.normal.is_none() {
        return bad(
            "lighting",
            "Precomputed needs a normal channel to compute from (channels.normal: Some(..))".into(),
        );
    }
    if def.channels.surface.is_some() && def.channels.normal.is_none() {
        return bad(
            "channels.surface",
            "the surface planes use the leaves' normals: it needs a normal channel (channels.normal: Some(..))".into(),
        );
    }
    for (f, v) in [("image.width", def.image.width), ("image.height", def.image.height)] {
        if v == 0 || v > MAX_IMAGE_SIDE {
            return bad(f, format!("{v} is outside 1..={MAX_IMAGE_SIDE}"));
        }
    }
    if let Some(c) = &def.camera
        && let Err(e) = Camera::new(c.eye, c.target, c.up, c.fov_y, def.image.width, def.image.height)
    {
        return bad("camera", e.to_string());
    }
    if !has_data(&def.source) {
        // Analytic sources are cheap: fit them now, so that building cannot fail.
        fit(expr_of(&def.source, "source", &cc.ctx)?, def, file)?;
    }
    Ok(())
}
