//! The scene-file schema: plain serde types, read from RON.
//!
//! Every field except `source` and `camera` has a default, so small scenes
//! stay small; unknown fields are errors (a typo must not be ignored). The
//! schema grows by adding enum variants and defaulted fields, so old files
//! keep parsing. `docs/SCENES.md` documents it with an example.
//!
//! Not here: checking values (see `Scene::check`), building (see `lib`).

use serde::{Deserialize, Serialize};

/// A whole scene file: `Scene( ... )`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Scene", deny_unknown_fields)]
pub struct SceneDef {
    /// What to voxelise.
    pub source: Source,
    /// Depth limit of the tree (1..=14); cells at depth `d` have edge
    /// `2^-d` of the scene box.
    #[serde(default = "default_depth")]
    pub depth: u8,
    /// Volume or shell form.
    #[serde(default)]
    pub form: FormDef,
    /// Which attribute channels to build, and their encoding.
    #[serde(default)]
    pub channels: ChannelsDef,
    /// Padding around the source's bounds, as a fraction of its largest
    /// extent on each side, when fitting the scene box.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Shade from normals at render time or from precomputed diffuse.
    #[serde(default)]
    pub lighting: LightingDef,
    /// 1 to 4 directional lights.
    #[serde(default = "default_lights")]
    pub lights: Vec<LightDef>,
    /// Ambient term, 0..=1.
    #[serde(default = "default_ambient")]
    pub ambient: f64,
    /// Colour of pixels that hit nothing.
    #[serde(default = "default_background")]
    pub background: [u8; 3],
    /// The view.
    pub camera: CameraDef,
    /// The image size.
    #[serde(default)]
    pub image: ImageDef,
}

/// The geometry of a scene. New kinds of source (data importers) are added
/// as variants.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Source {
    /// One ball.
    Sphere(SphereDef),
    /// Several balls (their union).
    Spheres(Vec<SphereDef>),
    /// An axis-aligned box.
    Box(BoxDef),
    /// The union of other sources.
    Union(Vec<Source>),
}

/// A ball: `(centre: (x, y, z), radius: r, colour: (r, g, b))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Sphere", deny_unknown_fields)]
pub struct SphereDef {
    /// Centre, world units.
    pub centre: [f64; 3],
    /// Radius, world units, > 0.
    pub radius: f64,
    /// Colour.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
}

/// An axis-aligned box: `(min: (x, y, z), max: (x, y, z), colour: (r, g, b))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Box", deny_unknown_fields)]
pub struct BoxDef {
    /// Lowest corner, world units.
    pub min: [f64; 3],
    /// Highest corner, world units; above `min` on every axis.
    pub max: [f64; 3],
    /// Colour.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
}

/// `Shell` (boundary leaves only, for rendering) or `Volume` (every kind).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FormDef {
    /// Boundary leaves only.
    #[default]
    Shell,
    /// Every node kind.
    Volume,
}

/// `(normal: Some(Oct16), colour: Some(Rgb8), diffuse: false)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename = "Channels", deny_unknown_fields)]
pub struct ChannelsDef {
    /// Normal encoding, or `None` for no normal channel.
    #[serde(default = "default_normal")]
    pub normal: Option<NormalDef>,
    /// Colour encoding, or `None` for no colour channel.
    #[serde(default = "default_colour_enc")]
    pub colour: Option<ColourDef>,
    /// Store a precomputed diffuse channel (implied by `lighting: Precomputed`).
    #[serde(default)]
    pub diffuse: bool,
}

impl Default for ChannelsDef {
    fn default() -> ChannelsDef {
        ChannelsDef {
            normal: default_normal(),
            colour: default_colour_enc(),
            diffuse: false,
        }
    }
}

/// Normal encodings (see `octree_core::NormalEncoding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormalDef {
    /// 3 x f32, 12 bytes.
    F32x3,
    /// Octahedral 2 x 16 bits.
    Oct32,
    /// Octahedral 2 x 8 bits.
    Oct16,
}

/// Colour encodings (see `octree_core::ColourEncoding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ColourDef {
    /// 3 bytes per leaf.
    Rgb8,
    /// 1 byte per leaf into a palette of up to 256 colours.
    Palette,
}

/// The paper's two lighting modes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LightingDef {
    /// Lambert from stored normals at render time.
    #[default]
    Normals,
    /// Diffuse intensity precomputed per leaf when the tree is built (needs
    /// a normal channel; the lights are then fixed).
    Precomputed,
}

/// A directional light: `(dir: (x, y, z), intensity: 0.7)`; `dir` points
/// from the surface towards the light.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Light", deny_unknown_fields)]
pub struct LightDef {
    /// Direction towards the light (any length but zero).
    pub dir: [f64; 3],
    /// Intensity, >= 0 (1 = full colour on a surface facing the light).
    #[serde(default = "default_intensity")]
    pub intensity: f64,
}

/// Central projection: `(eye: (..), target: (..), up: (0, 1, 0), fov_y: 40)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Camera", deny_unknown_fields)]
pub struct CameraDef {
    /// Eye position, world units.
    pub eye: [f64; 3],
    /// Point looked at.
    pub target: [f64; 3],
    /// Up direction (not parallel to the view direction).
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view, degrees, in (0, 180).
    #[serde(default = "default_fov")]
    pub fov_y: f64,
}

/// `(width: 800, height: 600)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename = "Image", deny_unknown_fields)]
pub struct ImageDef {
    /// Pixels, 1..=32768.
    pub width: u32,
    /// Pixels, 1..=32768.
    pub height: u32,
}

impl Default for ImageDef {
    fn default() -> ImageDef {
        ImageDef {
            width: 800,
            height: 600,
        }
    }
}

fn default_depth() -> u8 {
    8
}
fn default_margin() -> f64 {
    0.01
}
fn default_ambient() -> f64 {
    0.2
}
fn default_background() -> [u8; 3] {
    [24, 26, 32]
}
fn default_colour() -> [u8; 3] {
    [200, 200, 200]
}
fn default_normal() -> Option<NormalDef> {
    Some(NormalDef::Oct16)
}
fn default_colour_enc() -> Option<ColourDef> {
    Some(ColourDef::Rgb8)
}
fn default_intensity() -> f64 {
    1.0
}
fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f64 {
    40.0
}

/// Two lights: a key light from the upper right front, a fill from the left.
pub fn default_lights() -> Vec<LightDef> {
    vec![
        LightDef {
            dir: [0.5, 0.8, 0.6],
            intensity: 0.75,
        },
        LightDef {
            dir: [-0.7, 0.3, 0.2],
            intensity: 0.3,
        },
    ]
}
