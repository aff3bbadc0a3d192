//! # octree-scene
//!
//! Scene files for Octant: a RON file names a source (spheres, boxes and
//! their unions now; data importers from `octree-sources` are to be added as
//! new [`Source`] variants), the depth, the form, the channels to build and
//! their encoding, the lighting mode and lights, the camera and the image
//! size. This crate reads and checks such a file once, reporting the file,
//! line, column and field of any fault, and turns it into what the lower
//! layers take: a [`Solid`], [`BuildOptions`], a built [`Tree`], a
//! [`Camera`] and a [`Shading`].
//!
//! What this crate must never do: trace rays or render (that is
//! `octree-render`), print or exit (callers report its errors), panic on a
//! bad scene file, or build a channel the scene did not ask for.
#![forbid(unsafe_code)]

pub mod error;
pub mod schema;

use std::path::Path;

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, ColourEncoding, Form, Frame, MAX_DEPTH, NormalEncoding, Progress,
    ROOT_EDGE, Solid, Sphere, Tree, Union,
};
use octree_render::{Camera, Light, Lighting, Lights, MAX_IMAGE_SIDE, MAX_LIGHTS, Shading};

pub use error::{SceneError, SceneErrorKind};
pub use schema::{
    BoxDef, CameraDef, ChannelsDef, ColourDef, FormDef, ImageDef, LightDef, LightingDef, NormalDef, SceneDef, Source,
    SphereDef,
};

/// A checked scene: a parsed [`SceneDef`] whose every value is usable, and
/// the name of the file it came from (for messages).
///
/// Invariant (enforced by [`Scene::parse`] and [`Scene::load`]): `check`
/// passed, so building the solid, the camera and the shading cannot fail.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    file: String,
    def: SceneDef,
}

impl Scene {
    /// Read and check the scene file at `path`.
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
        Scene::parse(&text, &path.display().to_string())
    }

    /// Parse and check scene text; `file` names it in messages.
    ///
    /// # Errors
    /// `Syntax` with line, column and field for malformed RON, unknown,
    /// missing or mistyped fields; `Invalid` naming the field for values out
    /// of range.
    pub fn parse(text: &str, file: &str) -> Result<Scene, SceneError> {
        let def = parse_def(text, file)?;
        Scene::from_def(def, file)
    }

    /// Check an in-memory definition.
    ///
    /// # Errors
    /// `Invalid` naming the first bad field.
    pub fn from_def(def: SceneDef, file: &str) -> Result<Scene, SceneError> {
        check(&def, file)?;
        Ok(Scene {
            file: file.to_string(),
            def,
        })
    }

    /// The definition.
    pub fn def(&self) -> &SceneDef {
        &self.def
    }

    /// The file name used in messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The source as a solid for the builder.
    pub fn solid(&self) -> Box<dyn Solid + Send> {
        solid_of(&self.def.source)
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
    /// `form` (the scene's own when `None`).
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
    /// threads.
    ///
    /// # Errors
    /// `Build` with the builder's message.
    pub fn build(
        &self,
        threads: usize,
        form: Option<Form>,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<Tree, SceneError> {
        let solid = self.solid();
        let build_err = |message: String| {
            SceneError::new(SceneErrorKind::Build {
                file: self.file.clone(),
                message,
            })
        };
        let mut tree = octree_core::build(solid.as_ref(), &self.build_options(threads, form), progress)
            .map_err(|e| build_err(e.to_string()))?;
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

fn check_source(s: &Source, field: &str, file: &str) -> Result<(), SceneError> {
    let bad = |f: String, m: String| Err(SceneError::invalid(file, f, m));
    let sphere = |d: &SphereDef, f: String| {
        if !finite(&d.centre) {
            return bad(format!("{f}.centre"), format!("{:?} is not finite", d.centre));
        }
        if !(d.radius.is_finite() && d.radius > 0.0) {
            return bad(format!("{f}.radius"), format!("{} must be finite and > 0", d.radius));
        }
        Ok(())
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
        Source::Box(b) => {
            let f = format!("{field}.Box");
            if !finite(&b.min) {
                return bad(format!("{f}.min"), format!("{:?} is not finite", b.min));
            }
            if !finite(&b.max) {
                return bad(format!("{f}.max"), format!("{:?} is not finite", b.max));
            }
            if (0..3).any(|a| b.min[a] >= b.max[a]) {
                return bad(
                    format!("{f}.max"),
                    format!("{:?} must exceed min {:?} on every axis", b.max, b.min),
                );
            }
            Ok(())
        }
        Source::Union(v) => {
            if v.is_empty() {
                return bad(format!("{field}.Union"), "needs at least one member".into());
            }
            for (i, m) in v.iter().enumerate() {
                check_source(m, &format!("{field}.Union[{i}]"), file)?;
            }
            Ok(())
        }
    }
}

fn check(def: &SceneDef, file: &str) -> Result<(), SceneError> {
    let bad = |f: &str, m: String| Err(SceneError::invalid(file, f, m));
    check_source(&def.source, "source", file)?;
    if def.depth == 0 || def.depth > MAX_DEPTH {
        return bad("depth", format!("{} is outside 1..={MAX_DEPTH}", def.depth));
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
    for (f, v) in [("image.width", def.image.width), ("image.height", def.image.height)] {
        if v == 0 || v > MAX_IMAGE_SIDE {
            return bad(f, format!("{v} is outside 1..={MAX_IMAGE_SIDE}"));
        }
    }
    let c = &def.camera;
    if let Err(e) = Camera::new(c.eye, c.target, c.up, c.fov_y, def.image.width, def.image.height) {
        return bad("camera", e.to_string());
    }
    if Frame::fit(&solid_of(&def.source).bounds(), def.margin).is_none() {
        return bad("source", "its bounds cannot be fitted into a scene box".into());
    }
    Ok(())
}

fn solid_of(s: &Source) -> Box<dyn Solid + Send> {
    let sphere = |d: &SphereDef| Sphere {
        centre: d.centre,
        radius: d.radius,
        colour: d.colour,
    };
    let union = |members: Vec<Box<dyn Solid + Send>>| -> Box<dyn Solid + Send> {
        Box::new(Union::new(members).expect("checked: a union has members"))
    };
    match s {
        Source::Sphere(d) => Box::new(sphere(d)),
        Source::Spheres(v) if v.len() == 1 => Box::new(sphere(&v[0])),
        Source::Spheres(v) => union(v.iter().map(|d| Box::new(sphere(d)) as Box<dyn Solid + Send>).collect()),
        Source::Box(b) => Box::new(BoxSolid {
            aabb: Aabb::new(b.min, b.max),
            colour: b.colour,
        }),
        Source::Union(v) => union(v.iter().map(solid_of).collect()),
    }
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
}
