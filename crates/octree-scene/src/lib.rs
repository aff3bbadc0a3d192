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
//! One module per step: `schema` (the file's types), `parse` (text to
//! schema, syntax faults by line and field), `check` (every value in range;
//! a [`Scene`] exists only once it passed), `build` (source to solids, frame
//! and tree), with `data` (the importers' sources) and `clip` (the clip box)
//! under it; `error` names the file and field of every fault.
//!
//! What this crate must never do: trace rays or render (that is
//! `octree-render`), print or exit (callers report its errors), panic on a
//! bad scene file, or build a channel the scene did not ask for.
#![forbid(unsafe_code)]

mod build;
mod camera_file;
mod check;
mod clip;
mod data;
pub mod error;
mod parse;
pub mod schema;

use std::path::{Path, PathBuf};

use octree_core::{
    BuildOptions, ChannelSpec, ColourEncoding, Form, Frame, NormalEncoding, Progress, Solid, SurfaceEncoding, Tree,
};
use octree_light::{Light, Lights};
use octree_render::{Camera, Lighting, Shading};

use crate::build::{Expr, build_expr, expr_of, fit};
use crate::check::check;
use crate::data::Ctx;
use crate::parse::parse_def;

pub use camera_file::{camera_block, load_camera, parse_camera};
pub use error::{SceneError, SceneErrorKind};
pub use schema::{
    BlobsDef, BoxDef, ByteOrderDef, CameraDef, ChannelsDef, CityDef, ClipDef, ColourDef, CsgDef, CtPhantomDef,
    ElementDef, FormDef, ImageDef, LightDef, LightingDef, MoleculeDef, NormalDef, OceanDef, OceanField, OpDef,
    PointClassDef, PointCloudDef, RawDef, RegionDef, SceneDef, SideDef, Source, SphereDef, SurfaceDef, TreeDef,
    VolumeDef, VolumeFile, VoxDef,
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
    /// or the combination's error as its source; `Lighting` when the diffuse
    /// channel cannot be filled.
    pub fn build(
        &self,
        threads: usize,
        form: Option<Form>,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<Tree, SceneError> {
        let build_err = |source: octree_core::Error| {
            SceneError::new(SceneErrorKind::Build {
                file: self.file.clone(),
                source,
            })
        };
        if let Source::Tree(d) = &self.def.source {
            let mut tree = self.load_tree(d, form)?;
            if self.def.lighting == LightingDef::Precomputed {
                octree_light::precompute_diffuse(&mut tree, &self.lights()).map_err(|source| {
                    SceneError::new(SceneErrorKind::Lighting {
                        file: self.file.clone(),
                        source,
                    })
                })?;
            }
            return Ok(tree);
        }
        let (expr, frame) = self.expr()?;
        let mut opts = self.build_options(threads, form);
        opts.frame = Some(frame);
        let mut tree = match expr {
            Expr::Leaf(solid) => {
                let t = octree_core::build(solid.as_ref(), &opts, progress).map_err(build_err)?;
                // Only a `Csg` result may be empty (a difference can remove
                // everything); a source that fills no voxel is a mistake.
                if t.n_leaves() == 0 {
                    let b = solid.bounds();
                    return Err(SceneError::invalid(
                        &self.file,
                        "source",
                        format!(
                            "fills no voxel at depth {} (its bounds {:?}..{:?} are smaller than a voxel, \
                             or lie outside the scene box); nothing would be drawn",
                            opts.depth, b.min, b.max
                        ),
                    ));
                }
                t
            }
            csg @ Expr::Csg(..) => {
                let want = opts.form;
                opts.form = Form::Volume;
                let n = csg.n_leaves();
                let mut k = 0;
                let t = build_expr(&csg, &opts, progress, &mut k, n).map_err(build_err)?;
                if want == Form::Shell { t.to_shell() } else { t }
            }
        };
        if self.def.lighting == LightingDef::Precomputed {
            octree_light::precompute_diffuse(&mut tree, &self.lights()).map_err(|source| {
                SceneError::new(SceneErrorKind::Lighting {
                    file: self.file.clone(),
                    source,
                })
            })?;
        }
        Ok(tree)
    }

    /// A `Tree` source's tree, read to its `max_depth`, in the form asked.
    fn load_tree(&self, d: &TreeDef, form: Option<Form>) -> Result<Tree, SceneError> {
        let field = "source.Tree.path";
        let path = self.ctx().resolve(&d.path);
        let bad = |m: String| SceneError::invalid(&self.file, field, m);
        let tree = match d.max_depth {
            None => Tree::load(&path).map_err(|e| bad(e.to_string()))?,
            Some(depth) => {
                let t = Tree::load_to_depth(&path, depth).map_err(|e| bad(e.to_string()))?.0;
                if t.depth() > depth { t.truncated(depth) } else { t }
            }
        };
        match (form, tree.form()) {
            (Some(Form::Volume), Form::Shell) => Err(SceneError::invalid(
                &self.file,
                field,
                format!(
                    "{} is a shell tree: a volume cannot be made from it (build the source with form: Volume)",
                    path.display()
                ),
            )),
            (Some(Form::Shell), Form::Volume) => Ok(tree.to_shell()),
            _ => Ok(tree),
        }
    }

    /// The scene's camera at its own image size; `None` when the scene has
    /// none (then [`Scene::view`] frames the built tree).
    pub fn camera(&self) -> Option<Camera> {
        let c = self.def.camera.as_ref()?;
        Some(
            Camera::new(
                c.eye,
                c.target,
                c.up,
                c.fov_y,
                self.def.image.width,
                self.def.image.height,
            )
            .expect("Scene::check validated the camera"),
        )
    }

    /// The view of `tree` (this scene's built tree) at the scene's image
    /// size: the scene's camera, or without one the framing of the tree's
    /// scene box (`octree_render::framing_camera`).
    pub fn view(&self, tree: &Tree) -> Camera {
        self.camera().unwrap_or_else(|| {
            octree_render::framing_camera(tree.frame(), self.def.image.width, self.def.image.height)
                .expect("Scene::check validated the image size")
        })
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

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::ROOT_EDGE;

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
        assert_eq!(s.camera().map(|c| c.width()), Some(800));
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

        let e = err_of("Scene(\n  source: Box((min: (0, 0, 0), max: (1, 1, 1))),\n  camera: (eye: (0, 0, 4)),\n)");
        assert!(e.to_string().contains("target"), "{e}");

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
        let cam = Camera::overview(&tree, 32, 24).unwrap();
        assert_eq!(cam.width(), 32);
    }

    #[test]
    fn a_scene_without_camera_frames_its_box() {
        let s = Scene::parse(
            "Scene(source: Box((min: (10, 0, 0), max: (12, 1, 3))), depth: 3, image: (width: 64, height: 48))",
            "t.ron",
        )
        .unwrap();
        assert!(s.camera().is_none());
        let tree = s.build(1, None, &|_| {}).unwrap();
        let cam = s.view(&tree);
        assert_eq!((cam.width(), cam.height()), (64, 48));
        assert_eq!(cam, octree_render::framing_camera(tree.frame(), 64, 48).unwrap());
        // The scene box's corners project inside the image.
        let e = ROOT_EDGE as f64;
        for i in 0..8 {
            let c = [0, 1, 2].map(|a| if i >> a & 1 == 1 { e } else { 0.0 });
            let p = cam.project(tree.frame().to_world(c)).unwrap();
            assert!((0.0..=64.0).contains(&p[0]) && (0.0..=48.0).contains(&p[1]), "{p:?}");
        }
    }

    #[test]
    fn tree_sources_load_the_built_tree() {
        let dir = std::env::temp_dir().join(format!("octree-scene-tree-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let built = Scene::parse(&MINI.replace("camera:", "depth: 5,\n    camera:"), "t.ron").unwrap();
        let tree = built.build(1, None, &|_| {}).unwrap();
        tree.save(&dir.join("b.oct")).unwrap();
        let file = dir.join("s.ron");
        let file = file.to_str().unwrap();
        let s = Scene::parse("Scene(source: Tree((path: \"b.oct\")), depth: 2)", file).unwrap();
        let back = s.build(1, None, &|_| {}).unwrap();
        assert_eq!(back.depth(), 5, "the scene's depth does not apply");
        assert_eq!(back.n_leaves(), tree.n_leaves());
        let s = Scene::parse("Scene(source: Tree((path: \"b.oct\", max_depth: Some(3))))", file).unwrap();
        assert_eq!(s.build(1, None, &|_| {}).unwrap().depth(), 3);
        let field_of = |text: &str| match Scene::parse(text, file).map(|s| s.build(1, None, &|_| {})) {
            Err(e) | Ok(Err(e)) => match e.kind() {
                SceneErrorKind::Invalid { field, .. } => field.clone(),
                k => panic!("{k:?}"),
            },
            Ok(Ok(_)) => panic!("{text}: expected an error"),
        };
        assert_eq!(
            field_of("Scene(source: Tree((path: \"missing.oct\")))"),
            "source.Tree.path"
        );
        assert_eq!(field_of("Scene(source: Tree((path: \"s.ron\")))"), "source.Tree.path");
        assert_eq!(
            field_of("Scene(source: Tree((path: \"b.oct\")), clip: Some((min: (0, 0, 0), max: (1, 1, 1))))"),
            "clip"
        );
        assert_eq!(
            field_of("Scene(source: Tree((path: \"b.oct\", max_depth: Some(15))))"),
            "source.Tree.max_depth"
        );
        assert_eq!(
            field_of("Scene(source: Union([Tree((path: \"b.oct\"))]))"),
            "source.Union[0].Tree"
        );
        std::fs::write(dir.join("s.ron"), "not a tree").unwrap();
        assert_eq!(field_of("Scene(source: Tree((path: \"s.ron\")))"), "source.Tree.path");
        std::fs::remove_dir_all(&dir).ok();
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
