//! # octree-scene
//!
//! Scene files for Octant: a RON file names a source (spheres, boxes and
//! their unions; molecules, ocean fields, volumes, the CT phantom and a city
//! from `octree-sources`; boolean combinations of any of them; a clip box),
//! the depth, the form, the channels to build and their encoding, the
//! lighting mode and lights, the camera and the image size. This crate reads
//! and checks such a file once, reporting the file, line, column and field
//! of any fault, and turns it into what the lower layers take: a [`Solid`],
//! [`BuildOptions`], a built [`Tree`], a [`Camera`] and a [`Shading`].
//!
//! Paths in a scene file are relative to the scene file's folder. Data files
//! are read when the scene is built (`Scene::load` only checks that they
//! can be opened), so a malformed file or an isovalue outside the data range
//! is reported by [`Scene::build`], naming the scene file and the field.
//!
//! What this crate must never do: trace rays or render (that is
//! `octree-render`), print or exit (callers report its errors), panic on a
//! bad scene file, or build a channel the scene did not ask for.
#![forbid(unsafe_code)]

mod clip;
mod data;
pub mod error;
pub mod schema;

use std::path::{Path, PathBuf};

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, ColourEncoding, Form, Frame, MAX_DEPTH, NormalEncoding, Op, Progress,
    ROOT_EDGE, Solid, Sphere, SurfaceEncoding, Tree, Union,
};
use octree_render::{Camera, Light, Lighting, Lights, MAX_IMAGE_SIDE, MAX_LIGHTS, Shading};

use crate::clip::{ClipSolid, intersect};
use crate::data::Ctx;

pub use error::{SceneError, SceneErrorKind};
pub use schema::{
    BlobsDef, BoxDef, ByteOrderDef, CameraDef, ChannelsDef, CityDef, ClipDef, ColourDef, CsgDef, CtPhantomDef,
    ElementDef, FormDef, ImageDef, LightDef, LightingDef, MoleculeDef, NormalDef, OceanDef, OceanField, OpDef, RawDef,
    RegionDef, SceneDef, SideDef, Source, SphereDef, SurfaceDef, VolumeDef, VolumeFile,
};

/// A checked scene: a parsed [`SceneDef`] whose every value is usable, the
/// name of the file it came from (for messages) and the folder its relative
/// paths resolve against.
///
/// Invariant (enforced by [`Scene::parse`], [`Scene::load`] and the depth
/// overrides): `check` passed, so the camera and the shading cannot fail,
/// every data file named could be opened, and building analytic sources
/// cannot fail.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    file: String,
    base: PathBuf,
    def: SceneDef,
}

/// The folder of `file` (the current folder for a bare name).
fn folder_of(file: &Path) -> PathBuf {
    file.parent().map_or_else(PathBuf::new, Path::to_path_buf)
}

impl Scene {
    /// Read and check the scene file at `path`; its relative paths resolve
    /// against `path`'s folder.
    ///
    /// # Errors
    /// `Io` when it cannot be read; otherwise as [`Scene::parse`].
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SceneError::new(SceneErrorKind::Io {
                path: path.to_path_buf(),
                source: e,
            })
        })?;
        let file = path.display().to_string();
        let def = parse_def(&text, &file)?;
        Scene::checked(def, file, folder_of(path))
    }

    /// Parse and check scene text; `file` names it in messages, and relative
    /// paths in it resolve against `file`'s folder.
    ///
    /// # Errors
    /// `Syntax` with line, column and field for malformed RON, unknown,
    /// missing or mistyped fields; `Invalid` naming the field for values out
    /// of range and data files that cannot be opened.
    pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
        let def = parse_def(text, file)?;
        Scene::from_def(def, file)
    }

    /// Check an in-memory definition; relative paths resolve against
    /// `file`'s folder.
    ///
    /// # Errors
    /// `Invalid` naming the first bad field.
    pub fn from_def(def: SceneDef, file: &str) -> Result<Scene, SceneError> {
        Scene::checked(def, file.to_string(), folder_of(Path::new(file)))
    }

    fn checked(def: SceneDef, file: String, base: PathBuf) -> Result<Scene, SceneError> {
        check(&def, &file, &base)?;
        Ok(Scene { file, base, def })
    }

    /// The same scene at depth `depth`, every part of it included: a city's
    /// terrain and building depths become `depth` too. For benchmarks that
    /// build one scene at several depths.
    ///
    /// # Errors
    /// `Invalid` naming `depth` when it is outside `1..=MAX_DEPTH`.
    pub fn with_depth(&self, depth: u8) -> Result<Scene, SceneError> {
        let mut def = self.def.clone();
        def.depth = depth;
        for_each_city(&mut def.source, &mut |c| {
            c.terrain_depth = None;
            c.building_depth = None;
        });
        Scene::checked(def, self.file.clone(), self.base.clone())
    }

    /// The same scene with a city's terrain at depth `terrain` and its
    /// buildings at `buildings` (the paper's two depths, e.g. (7, 9)); the
    /// scene's depth becomes the larger of the two (the only effect on a
    /// scene without a city).
    ///
    /// # Errors
    /// `Invalid` naming `depth` or the city's depth field when one is outside
    /// `1..=MAX_DEPTH`.
    pub fn with_depths(&self, terrain: u8, buildings: u8) -> Result<Scene, SceneError> {
        let mut def = self.def.clone();
        def.depth = terrain.max(buildings);
        for_each_city(&mut def.source, &mut |c| {
            c.terrain_depth = Some(terrain);
            c.building_depth = Some(buildings);
        });
        Scene::checked(def, self.file.clone(), self.base.clone())
    }

    /// The definition.
    pub fn def(&self) -> &SceneDef {
        &self.def
    }

    /// The file name used in messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The folder that relative paths in the scene resolve against.
    pub fn base_dir(&self) -> &Path {
        &self.base
    }

    fn ctx(&self) -> Ctx<'_> {
        Ctx {
            file: &self.file,
            base: &self.base,
            depth: self.def.depth,
        }
    }

    /// Load the source (reading its data files) into solids and fit the
    /// scene's frame.
    fn expr(&self) -> Result<(Expr, Frame), SceneError> {
        let ctx = self.ctx();
        let expr = expr_of(&self.def.source, "source", &ctx)?;
        fit(expr, &self.def, &self.file)
    }

    /// The source as one solid for the builder, with its frame (the scene
    /// box), data files read and the clip box applied.
    ///
    /// # Errors
    /// `Data` naming the field whose file is malformed or whose value does
    /// not fit the data (e.g. `source.Ocean.iso`); `Invalid` naming
    /// `source` for a `Csg` source (it is combined from trees, see
    /// [`Scene::build`]) and `clip` for a clip box that misses the source.
    pub fn solid(&self) -> Result<(Box<dyn Solid + Send>, Frame), SceneError> {
        match self.expr()? {
            (Expr::Leaf(s), frame) => Ok((s, frame)),
            (Expr::Csg(..), _) => Err(SceneError::invalid(
                &self.file,
                "source",
                "a Csg source has no single solid: its operands are built as volume trees and combined (Scene::build)",
            )),
        }
    }

    /// The channels to build: as listed, plus a diffuse channel when the
    /// lighting is precomputed.
    pub fn channel_spec(&self) -> ChannelSpec {
        let c = &self.def.channels;
        ChannelSpec {
            normal: c.normal.map(|n| match n {
                NormalDef::F32x3 => NormalEncoding::F32x3,
                NormalDef::Oct32 => NormalEncoding::Oct32,
                NormalDef::Oct16 => NormalEncoding::Oct16,
            }),
            colour: c.colour.map(|c| match c {
                ColourDef::Rgb8 => ColourEncoding::Rgb8,
                ColourDef::Palette => ColourEncoding::Palette,
            }),
            diffuse: c.diffuse || self.def.lighting == LightingDef::Precomputed,
            surface: c.surface.map(|s| match s {
                SurfaceDef::Plane8 => SurfaceEncoding::Plane8,
            }),
        }
    }

    /// The scene's form.
    pub fn form(&self) -> Form {
        match self.def.form {
            FormDef::Shell => Form::Shell,
            FormDef::Volume => Form::Volume,
        }
    }

    /// Builder options for this scene with `threads` workers and the form
    /// `form` (the scene's own when `None`). The frame is left to the
    /// builder (`None`); [`Scene::build`] sets the scene's own.
    pub fn build_options(&self, threads: usize, form: Option<Form>) -> BuildOptions {
        BuildOptions {
            depth: self.def.depth,
            form: form.unwrap_or_else(|| self.form()),
            channels: self.channel_spec(),
            frame: None,
            margin: self.def.margin,
            threads: threads.max(1),
        }
    }

    /// Build the tree (and, for precomputed lighting, fill its diffuse
    /// channel for the scene's lights). `progress` is called from worker
    /// threads. A `Csg` source builds each operand as a volume tree in the
    /// scene's frame and combines them (`octree_core::combine`), then takes
    /// the shell when the form asks for it.
    ///
    /// # Errors
    /// `Data` or `Invalid` as [`Scene::solid`]; `Build` with the builder's
    /// or the combination's message.
    pub fn build(
        &self,
        threads: usize,
        form: Option<Form>,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<Tree, SceneError> {
        let build_err = |message: String| {
            SceneError::new(SceneErrorKind::Build {
                file: self.file.clone(),
                message,
            })
        };
        let (expr, frame) = self.expr()?;
        let mut opts = self.build_options(threads, form);
        opts.frame = Some(frame);
        let mut tree = match expr {
            Expr::Leaf(solid) => {
                let t = octree_core::build(solid.as_ref(), &opts, progress).map_err(|e| build_err(e.to_string()))?;
                // Only a `Csg` result may be empty (a difference can remove
                // everything); a source that fills no voxel is a mistake.
                if t.n_leaves() == 0 {
                    let b = solid.bounds();
                    return Err(build_err(format!(
                        "source: fills no voxel at depth {} (its bounds {:?}..{:?} are smaller than a voxel,                          or lie outside the scene box); nothing would be drawn",
                        opts.depth, b.min, b.max
                    )));
                }
                t
            }
            csg @ Expr::Csg(..) => {
                let want = opts.form;
                opts.form = Form::Volume;
                let n = csg.n_leaves();
                let mut k = 0;
                let t = build_expr(&csg, &opts, progress, &mut k, n).map_err(|e| build_err(e.to_string()))?;
                if want == Form::Shell { t.to_shell() } else { t }
            }
        };
        if self.def.lighting == LightingDef::Precomputed {
            octree_render::precompute_diffuse(&mut tree, &self.lights()).map_err(|e| build_err(e.to_string()))?;
        }
        Ok(tree)
    }

    /// The scene's camera at its own image size.
    pub fn camera(&self) -> Camera {
        let c = &self.def.camera;
        Camera::new(
            c.eye,
            c.target,
            c.up,
            c.fov_y,
            self.def.image.width,
            self.def.image.height,
        )
        .expect("Scene::check validated the camera")
    }

    /// The scene's lights.
    pub fn lights(&self) -> Lights {
        let lights = self
            .def
            .lights
            .iter()
            .map(|l| Light::new(l.dir, l.intensity).expect("Scene::check validated the lights"))
            .collect();
        Lights::new(lights, self.def.ambient).expect("Scene::check validated the lights")
    }

    /// The scene's shading.
    pub fn shading(&self) -> Shading {
        Shading {
            lights: self.lights(),
            lighting: match self.def.lighting {
                LightingDef::Normals => Lighting::Normals,
                LightingDef::Precomputed => Lighting::Precomputed,
            },
            background: self.def.background,
            ..Shading::default()
        }
    }
}

/// Call `f` on every city of a source.
fn for_each_city(s: &mut Source, f: &mut dyn FnMut(&mut CityDef)) {
    match s {
        Source::City(c) => f(c),
        Source::Union(v) => v.iter_mut().for_each(|m| for_each_city(m, f)),
        Source::Csg(c) => {
            for_each_city(&mut c.a, f);
            for_each_city(&mut c.b, f);
        }
        _ => {}
    }
}

/// A loaded source: one solid, or a boolean combination of two.
enum Expr {
    Leaf(Box<dyn Solid + Send>),
    Csg(Op, Box<Expr>, Box<Expr>),
}

impl Expr {
    /// Where the result can be non-empty; `None` for nowhere.
    fn bounds(&self) -> Option<Aabb> {
        match self {
            Expr::Leaf(s) => Some(s.bounds()),
            Expr::Csg(op, a, b) => {
                let (a, b) = (a.bounds(), b.bounds());
                match op {
                    Op::Union | Op::Xor => match (a, b) {
                        (Some(a), Some(b)) => Some(Aabb::new(
                            [0, 1, 2].map(|k| a.min[k].min(b.min[k])),
                            [0, 1, 2].map(|k| a.max[k].max(b.max[k])),
                        )),
                        (a, None) => a,
                        (None, b) => b,
                    },
                    Op::Intersection => intersect(&a?, &b?),
                    Op::Difference => a,
                }
            }
        }
    }

    fn n_leaves(&self) -> u64 {
        match self {
            Expr::Leaf(_) => 1,
            Expr::Csg(_, a, b) => a.n_leaves() + b.n_leaves(),
        }
    }

    /// Apply `f` to every leaf solid.
    fn map_leaves(self, f: &mut dyn FnMut(Box<dyn Solid + Send>) -> Option<Box<dyn Solid + Send>>) -> Option<Expr> {
        match self {
            Expr::Leaf(s) => f(s).map(Expr::Leaf),
            Expr::Csg(op, a, b) => {
                let a = a.map_leaves(f);
                let b = b.map_leaves(f);
                match (op, a, b) {
                    (op, Some(a), Some(b)) => Some(Expr::Csg(op, Box::new(a), Box::new(b))),
                    // An operand clipped away entirely is empty.
                    (Op::Union | Op::Xor | Op::Difference, Some(a), None) => Some(a),
                    (Op::Union | Op::Xor, None, Some(b)) => Some(b),
                    _ => None,
                }
            }
        }
    }
}

/// The frame of a loaded source, and the source with the scene's clip box
/// applied to every leaf (clipping distributes over all four operations).
fn fit(expr: Expr, def: &SceneDef, file: &str) -> Result<(Expr, Frame), SceneError> {
    let no_fit = || SceneError::invalid(file, "source", "its bounds cannot be fitted into a scene box");
    let bounds = expr.bounds().ok_or_else(no_fit)?;
    let fixed = def.scene_box.map(|b| Aabb::new(b.min, b.max));
    if let Some(b) = &fixed
        && intersect(&bounds, b).is_none()
    {
        return Err(SceneError::invalid(
            file,
            "scene_box",
            format!(
                "the scene box {:?}..{:?} misses the source's bounds {:?}..{:?}: the tree would be empty",
                b.min, b.max, bounds.min, bounds.max
            ),
        ));
    }
    let Some(c) = &def.clip else {
        let frame = Frame::fit(&fixed.unwrap_or(bounds), def.margin).ok_or_else(no_fit)?;
        return Ok((expr, frame));
    };
    let clip = Aabb::new(c.min, c.max);
    let misses = || {
        SceneError::invalid(
            file,
            "clip",
            format!(
                "the clip box {:?}..{:?} misses the source's bounds {bounds:?}",
                c.min, c.max
            ),
        )
    };
    let clipped = intersect(&bounds, &clip).ok_or_else(misses)?;
    // No margin: the clip faces on the longest axis are the scene box's
    // (unless a fixed scene box is asked for).
    let frame = match fixed {
        Some(b) => Frame::fit(&b, def.margin),
        None => Frame::fit(&clipped, 0.0),
    }
    .ok_or_else(no_fit)?;
    let expr = expr
        .map_leaves(&mut |s| ClipSolid::new(s, clip, &frame).map(|c| Box::new(c) as Box<dyn Solid + Send>))
        .ok_or_else(misses)?;
    Ok((expr, frame))
}

/// Build a combination's operands as volume trees (in `opts.frame`) and
/// combine them. Progress runs over all `n` leaves; `k` counts those done.
fn build_expr(
    e: &Expr,
    opts: &BuildOptions,
    progress: &(dyn Fn(Progress) + Sync),
    k: &mut u64,
    n: u64,
) -> Result<Tree, octree_core::Error> {
    const UNITS: u64 = 1 << 20;
    match e {
        Expr::Leaf(s) => {
            let before = *k * UNITS;
            let t = octree_core::build(s.as_ref(), opts, &|p: Progress| {
                progress(Progress {
                    done: before + p.done * UNITS / p.total.max(1),
                    total: n * UNITS,
                })
            })?;
            *k += 1;
            Ok(t)
        }
        Expr::Csg(op, a, b) => {
            let ta = build_expr(a, opts, progress, k, n)?;
            let tb = build_expr(b, opts, progress, k, n)?;
            octree_core::combine(&ta, &tb, *op)
        }
    }
}

/// Options of the RON reader: `implicit_some` lets `normal: Oct16` stand for
/// `normal: Some(Oct16)` (both are accepted).
fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

fn parse_def(text: &str, file: &str) -> Result<SceneDef, SceneError> {
    let syntax = |e: ron::error::SpannedError, field: String| {
        SceneError::new(SceneErrorKind::Syntax {
            file: file.to_string(),
            line: e.position.line,
            col: e.position.col,
            field,
            message: e.code.to_string(),
        })
    };
    let mut de = ron::Deserializer::from_str_with_options(text, ron_options()).map_err(|e| syntax(e, ".".into()))?;
    let res: Result<SceneDef, serde_path_to_error::Error<ron::Error>> = serde_path_to_error::deserialize(&mut de);
    match res {
        Ok(def) => {
            de.end().map_err(|e| syntax(de.span_error(e), ".".into()))?;
            Ok(def)
        }
        Err(e) => {
            let field = e.path().to_string();
            let inner = e.into_inner();
            Err(syntax(de.span_error(inner), field))
        }
    }
}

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
    let clip = |c: &Option<ClipDef>, f: String| match c {
        Some(c) => check_box(&c.min, &c.max, &f, file),
        None => Ok(()),
    };
    let sphere = |d: &SphereDef, f: String| {
        if !finite(&d.centre) {
            return bad(format!("{f}.centre"), format!("{:?} is not finite", d.centre));
        }
        if !(d.radius.is_finite() && d.radius > 0.0) {
            return bad(format!("{f}.radius"), format!("{} must be finite and > 0", d.radius));
        }
        Ok(())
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
            if !(d.level_height.is_finite() && d.level_height > 0.0) {
                return bad(
                    format!("{f}.level_height"),
                    format!("{} must be finite and > 0", d.level_height),
                );
            }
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
            clip(&d.clip, format!("{f}.clip"))?;
            match &d.file {
                VolumeFile::Nifti(p) => readable(p, format!("{f}.file.Nifti")),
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

fn check(def: &SceneDef, file: &str, base: &Path) -> Result<(), SceneError> {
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
    check_source(&def.source, "source", &cc)?;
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
    let c = &def.camera;
    if let Err(e) = Camera::new(c.eye, c.target, c.up, c.fov_y, def.image.width, def.image.height) {
        return bad("camera", e.to_string());
    }
    if !has_data(&def.source) {
        // Analytic sources are cheap: fit them now, so that building cannot fail.
        fit(expr_of(&def.source, "source", &cc.ctx)?, def, file)?;
    }
    Ok(())
}

/// Load a source: its solid, or for `Csg` its operands'.
fn expr_of(s: &Source, field: &str, ctx: &Ctx<'_>) -> Result<Expr, SceneError> {
    match s {
        Source::Csg(c) => {
            let op = match c.op {
                OpDef::Union => Op::Union,
                OpDef::Intersection => Op::Intersection,
                OpDef::Difference => Op::Difference,
                OpDef::Xor => Op::Xor,
            };
            let a = expr_of(&c.a, &format!("{field}.Csg.a"), ctx)?;
            let b = expr_of(&c.b, &format!("{field}.Csg.b"), ctx)?;
            Ok(Expr::Csg(op, Box::new(a), Box::new(b)))
        }
        _ => solid_of(s, field, ctx).map(Expr::Leaf),
    }
}

fn solid_of(s: &Source, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let sphere = |d: &SphereDef| Sphere {
        centre: d.centre,
        radius: d.radius,
        colour: d.colour,
    };
    let union = |members: Vec<Box<dyn Solid + Send>>| -> Box<dyn Solid + Send> {
        Box::new(Union::new(members).expect("checked: a union has members"))
    };
    Ok(match s {
        Source::Sphere(d) => Box::new(sphere(d)),
        Source::Spheres(v) if v.len() == 1 => Box::new(sphere(&v[0])),
        Source::Spheres(v) => union(v.iter().map(|d| Box::new(sphere(d)) as Box<dyn Solid + Send>).collect()),
        Source::Box(b) => Box::new(BoxSolid {
            aabb: Aabb::new(b.min, b.max),
            colour: b.colour,
        }),
        Source::Union(v) => union(
            v.iter()
                .enumerate()
                .map(|(i, m)| solid_of(m, &format!("{field}.Union[{i}]"), ctx))
                .collect::<Result<_, _>>()?,
        ),
        Source::Molecule(d) => data::molecule(d, &format!("{field}.Molecule"), ctx)?,
        Source::Ocean(d) => data::ocean(d, &format!("{field}.Ocean"), ctx)?,
        Source::Volume(d) => data::volume(d, &format!("{field}.Volume"), ctx)?,
        Source::CtPhantom(d) => data::ct_phantom(d, &format!("{field}.CtPhantom"), ctx)?,
        Source::Blobs(d) => data::blobs(d, &format!("{field}.Blobs"), ctx)?,
        Source::City(d) => data::city(d, &format!("{field}.City"), ctx)?,
        Source::Csg(_) => {
            return Err(SceneError::invalid(
                ctx.file,
                format!("{field}.Csg"),
                "a Csg source may stand only at the top of `source` or inside another Csg",
            ));
        }
    })
}

/// A camera for a tree without a scene (a bare `.oct`): looking at the
/// centre of the scene box from the upper right front, far enough to see the
/// whole box, `width x height` pixels.
///
/// # Errors
/// As `Camera::new` for the size.
pub fn camera_for_tree(tree: &Tree, width: u32, height: u32) -> Result<Camera, octree_render::RenderError> {
    let f = tree.frame();
    let half = ROOT_EDGE as f64 * 0.5;
    let centre = f.to_world([half; 3]);
    let radius = half * 3f64.sqrt() / f.scale();
    let fov: f64 = 40.0;
    let dist = radius / (fov.to_radians() * 0.5).sin() * 1.05;
    let dir: [f64; 3] = [0.55, 0.45, 0.7];
    let l = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
    let eye = [0, 1, 2].map(|a| centre[a] + dir[a] / l * dist);
    Camera::new(eye, centre, [0.0, 1.0, 0.0], fov, width, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINI: &str = r#"Scene(
    source: Sphere((centre: (0, 0, 0), radius: 1)),
    camera: (eye: (0, 0, 4), target: (0, 0, 0)),
)"#;

    fn err_of(text: &str) -> SceneError {
        match Scene::parse(text, "t.ron") {
            Err(e) => e,
            Ok(s) => panic!("expected an error, got {s:?}"),
        }
    }

    #[test]
    fn minimal_scene_gets_defaults() {
        let s = Scene::parse(MINI, "t.ron").unwrap();
        assert_eq!(s.def().depth, 8);
        assert_eq!(s.def().image, ImageDef::default());
        assert_eq!(s.form(), Form::Shell);
        assert_eq!(s.channel_spec().normal, Some(NormalEncoding::Oct16));
        assert_eq!(s.camera().width(), 800);
        assert_eq!(s.shading().lights.lights().len(), 2);
    }

    #[test]
    fn implicit_and_explicit_some_both_parse() {
        for normal in ["Some(Oct32)", "Oct32"] {
            let t = MINI.replace(
                "camera:",
                &format!("channels: (normal: {normal}, colour: None),\n    camera:"),
            );
            let s = Scene::parse(&t, "t.ron").unwrap();
            assert_eq!(s.channel_spec().normal, Some(NormalEncoding::Oct32));
            assert_eq!(s.channel_spec().colour, None);
        }
    }

    #[test]
    fn syntax_errors_name_line_and_field() {
        let t = MINI.replace("radius: 1", "radius: \"big\"");
        let e = err_of(&t);
        match e.kind() {
            SceneErrorKind::Syntax { line, field, .. } => {
                assert_eq!(*line, 2);
                assert!(field.contains("radius"), "{field}");
            }
            k => panic!("{k:?}"),
        }
        let msg = e.to_string();
        assert!(msg.starts_with("t.ron:2:"), "{msg}");

        let t = MINI.replace("target:", "taget:");
        let e = err_of(&t);
        assert!(matches!(e.kind(), SceneErrorKind::Syntax { line: 3, .. }), "{e}");
        assert!(e.to_string().contains("taget"), "{e}");

        let e = err_of("Scene(\n  source: Box((min: (0, 0, 0), max: (1, 1, 1))),\n)");
        assert!(e.to_string().contains("camera"), "{e}");

        let e = err_of(
            "Scene(\n  source: Sphere((centre: (0, 0, 0), radius: 1)),\n  camera: (eye: (0, 0, 4), target: (0, 0, 0),\n",
        );
        assert!(matches!(e.kind(), SceneErrorKind::Syntax { .. }), "{e}");
    }

    #[test]
    fn bad_values_name_the_field() {
        let cases = [
            ("radius: 1", "radius: -1", "source.Sphere.radius"),
            ("camera:", "depth: 40,\n    camera:", "depth"),
            ("camera:", "image: (width: 0, height: 10),\n    camera:", "image.width"),
            ("camera:", "ambient: 2,\n    camera:", "ambient"),
            ("camera:", "lights: [],\n    camera:", "lights"),
            ("camera:", "lights: [(dir: (0, 0, 0))],\n    camera:", "lights[0]"),
            ("eye: (0, 0, 4)", "eye: (0, 0, 0)", "camera"),
            (
                "camera:",
                "scene_box: Some((min: (0, 0, 0), max: (0, 1, 1))),\n    camera:",
                "scene_box.max",
            ),
            (
                "camera:",
                "clip: Some((min: (0, 0, NaN), max: (1, 1, 1))),\n    camera:",
                "clip.min",
            ),
            (
                "camera:",
                "clip: Some((min: (5, 5, 5), max: (6, 6, 6))),\n    camera:",
                "clip",
            ),
            ("eye: (0, 0, 4)", "eye: (0, NaN, 4)", "camera"),
            ("target: (0, 0, 0)", "target: (0, 0, 0), up: (0, 0, 1)", "camera"),
            (
                "camera:",
                "lighting: Precomputed, channels: (normal: None),\n    camera:",
                "lighting",
            ),
        ];
        for (from, to, field) in cases {
            let e = err_of(&MINI.replace(from, to));
            match e.kind() {
                SceneErrorKind::Invalid { field: f, file, .. } => {
                    assert_eq!(f, field, "{e}");
                    assert_eq!(file, "t.ron");
                }
                k => panic!("{to}: {k:?}"),
            }
        }
    }

    #[test]
    fn builds_and_precomputes() {
        let t = MINI.replace("camera:", "depth: 4, lighting: Precomputed,\n    camera:");
        let s = Scene::parse(&t, "t.ron").unwrap();
        let tree = s.build(1, None, &|_| {}).unwrap();
        assert!(tree.n_leaves() > 0);
        assert_eq!(
            tree.channels().diffuse.as_ref().map(Vec::len),
            Some(tree.n_leaves() as usize)
        );
        let cam = camera_for_tree(&tree, 32, 24).unwrap();
        assert_eq!(cam.width(), 32);
    }

    #[test]
    fn fixture_scenes_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "ron") {
                Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 3, "expected the fixture scenes in {}", dir.display());
    }

    #[test]
    fn fixture_scenes_round_trip() {
        // Tools rewrite scenes through serde (the benchmark overrides fields):
        // writing a definition and reading it back must give it again.
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes");
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "ron") {
                let s = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
                let text = ron::to_string(s.def()).unwrap();
                let back = Scene::parse(&text, &p.display().to_string()).unwrap_or_else(|e| panic!("{e}\n{text}"));
                assert_eq!(back, s, "{}", p.display());
            }
        }
    }
}
