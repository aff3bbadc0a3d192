//! The scene-file schema: plain serde types, read from RON.
//!
//! Every field except `source` has a default (no `camera` frames the scene
//! box automatically), so small scenes
//! stay small; unknown fields are errors (a typo must not be ignored). The
//! schema grows by adding enum variants and defaulted fields, so old files
//! keep parsing. `docs/SCENES.md` documents it with an example.
//!
//! Not here: checking values (see `Scene::check`), building (see `lib`).

use std::path::PathBuf;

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
    /// The view; `None` frames the scene box's bounding sphere from
    /// `octree_render::FRAMING_DIR` (`octree_render::framing_camera`).
    #[serde(default)]
    pub camera: Option<CameraDef>,
    /// The image size.
    #[serde(default)]
    pub image: ImageDef,
    /// Keep only the part of the source inside this box. The scene box is
    /// then fitted to the clipped bounds without `margin`, so clip faces on
    /// its longest axis (all six for a cube) lie on the scene box and full
    /// cells there become boundary terms.
    #[serde(default)]
    pub clip: Option<ClipDef>,
    /// Fit the scene box (made cubic, padded by `margin`) to this box
    /// instead of the source's bounds. Scenes with the same `scene_box`,
    /// `margin` and `clip` share one integer frame, so `octree csg` can
    /// combine their trees.
    #[serde(default)]
    pub scene_box: Option<ClipDef>,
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
    /// A molecule from a PDB file: van der Waals spheres, CPK colours.
    Molecule(MoleculeDef),
    /// An isosurface of the Levitus ocean climatology (netCDF-3).
    Ocean(OceanDef),
    /// An isosurface of a NIfTI-1 or raw volume.
    Volume(VolumeDef),
    /// An isosurface of the synthetic CT phantom (Hounsfield units).
    CtPhantom(CtPhantomDef),
    /// The analytic blobs field of the peer benchmark, sampled on a grid
    /// over world `[0, 1]^3` (`octree_sources::blobs`).
    Blobs(BlobsDef),
    /// Terrain from a 16-bit heightmap with a texture, and buildings from
    /// GeoJSON footprints, each part at its own depth.
    City(CityDef),
    /// A boolean combination of two sources, built as two volume trees and
    /// combined node by node (`octree_core::combine`). Only at the top of
    /// `source` or inside another `Csg`.
    Csg(CsgDef),
    /// A built `.oct` tree, rendered as it was built: the scene's `depth`,
    /// `form`, `channels` and `margin` do not apply to it (its own do), and
    /// `clip` and `scene_box` are errors. Only alone at the top of
    /// `source`.
    Tree(TreeDef),
    /// A MagicaVoxel `.vox` model: one voxel one leaf, palette colours.
    Vox(VoxDef),
    /// A LiDAR point cloud (LAS or LAZ): occupied voxels at the scene's depth.
    PointCloud(PointCloudDef),
}

/// `(path: "built.oct", max_depth: Some(6))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Tree", deny_unknown_fields)]
pub struct TreeDef {
    /// The `.oct` file; relative to the scene file's folder.
    pub path: PathBuf,
    /// Read the tree only to this depth (0..=14; a progressive file's
    /// prefix, others truncated after loading); `None` for all of it.
    #[serde(default)]
    pub max_depth: Option<u8>,
}

/// ASPRS point classes for `PointCloud.classes`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PointClassDef {
    /// Codes 0 (never classified) and 1 (unclassified).
    Unclassified,
    /// Code 2.
    Ground,
    /// Codes 3, 4 and 5 (low, medium, high vegetation).
    Vegetation,
    /// Code 6.
    Building,
    /// Code 9.
    Water,
    /// Any code, 0..=255.
    Code(u8),
}

impl PointClassDef {
    /// The ASPRS codes of the class.
    pub fn codes(self) -> Vec<u8> {
        match self {
            PointClassDef::Unclassified => vec![0, 1],
            PointClassDef::Ground => vec![2],
            PointClassDef::Vegetation => vec![3, 4, 5],
            PointClassDef::Building => vec![6],
            PointClassDef::Water => vec![9],
            PointClassDef::Code(c) => vec![c],
        }
    }
}

/// `(path: "survey.laz", classes: Some([Ground, Building]), box: Some((min: .., max: ..)))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "PointCloud", deny_unknown_fields)]
pub struct PointCloudDef {
    /// A LAS or LAZ file; relative to the scene file's folder.
    pub path: PathBuf,
    /// Keep only points of these classes; `None` keeps all.
    #[serde(default)]
    pub classes: Option<Vec<PointClassDef>>,
    /// Keep only points inside this world box (the file's coordinates);
    /// the voxel edge is then the box's longest side over `2^depth`.
    #[serde(default, rename = "box")]
    pub world_box: Option<ClipDef>,
    /// One colour for every voxel; `None` uses the file's RGB, else a ramp
    /// by height.
    #[serde(default)]
    pub colour: Option<[u8; 3]>,
}

/// `(path: "castle.vox", model: None, voxel_size: 1.0)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Vox", deny_unknown_fields)]
pub struct VoxDef {
    /// A MagicaVoxel `.vox` file; relative to the scene file's folder.
    pub path: PathBuf,
    /// One model (0-based, in file order) alone and untransformed; `None`
    /// composes the file's scene graph (or takes its only model).
    #[serde(default)]
    pub model: Option<usize>,
    /// World edge of one voxel, > 0.
    #[serde(default = "default_voxel_size")]
    pub voxel_size: f64,
}

/// `(path: "1a28.pdb.gz", colour: None)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Molecule", deny_unknown_fields)]
pub struct MoleculeDef {
    /// A PDB file, plain or gzipped; relative to the scene file's folder.
    pub path: PathBuf,
    /// One colour for every atom, or `None` for CPK colours by element.
    #[serde(default)]
    pub colour: Option<[u8; 3]>,
}

/// Which side of the isovalue is solid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SideDef {
    /// Values above the isovalue are solid.
    #[default]
    Above,
    /// Values below the isovalue are solid.
    Below,
}

/// A box in world units: `(min: (x, y, z), max: (x, y, z))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Clip", deny_unknown_fields)]
pub struct ClipDef {
    /// Lowest corner.
    pub min: [f64; 3],
    /// Highest corner; above `min` on every axis.
    pub max: [f64; 3],
}

/// A quantity of the Levitus climatology.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum OceanField {
    /// Temperature, degrees C.
    T,
    /// Speed of sound, m/s (Mackenzie 1981, from T, S and depth).
    V,
    /// Salinity, practical salinity units.
    S,
}

/// A longitude/latitude window: `(lon: (126.5, 142.5), lat: (32.5, 52.5))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Region", deny_unknown_fields)]
pub struct RegionDef {
    /// Westmost and eastmost sample longitude, degrees east.
    pub lon: (f64, f64),
    /// Southmost and northmost sample latitude, degrees north.
    pub lat: (f64, f64),
}

/// `(path: "levitus.nc", field: T, iso: 10.0, ...)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Ocean", deny_unknown_fields)]
pub struct OceanDef {
    /// A Levitus netCDF-3 file; relative to the scene file's folder.
    pub path: PathBuf,
    /// Temperature, sound speed or salinity.
    pub field: OceanField,
    /// The isovalue, in the field's units; inside the field's range in the
    /// region.
    pub iso: f64,
    /// Which side is solid.
    #[serde(default)]
    pub side: SideDef,
    /// Colour of the surface.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
    /// The window to read; `None` is the Sea of Japan (126.5..142.5 E,
    /// 32.5..52.5 N).
    #[serde(default)]
    pub region: Option<RegionDef>,
    /// World height of one of the 20 standard levels (world x and y are
    /// degrees of latitude).
    #[serde(default = "default_level_height")]
    pub level_height: f64,
    /// Catmull-Rom refinement of the 1-degree grid per axis, 1..=16; `None`
    /// picks it from the depth (1 up to depth 6, then 2, 4, 8).
    #[serde(default)]
    pub refine: Option<u32>,
    /// Keep only the part inside this world box; its faces become surface.
    #[serde(default)]
    pub clip: Option<ClipDef>,
}

/// Where a volume's samples come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VolumeFile {
    /// A NIfTI-1 file (`.nii` or `.nii.gz`).
    Nifti(PathBuf),
    /// A raw file of samples with the given layout.
    Raw(RawDef),
    /// A DICOM series folder, or one enhanced multi-frame file.
    Dicom(PathBuf),
}

/// Element types of raw volumes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ElementDef {
    /// Unsigned 8-bit.
    U8,
    /// Signed 16-bit.
    I16,
    /// Unsigned 16-bit.
    U16,
    /// 32-bit float.
    F32,
}

/// Byte orders of raw volumes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ByteOrderDef {
    /// Least significant byte first.
    #[default]
    Little,
    /// Most significant byte first.
    Big,
}

/// `(path: "ct.raw", dims: (64, 64, 64), type: I16, byte_order: Big, spacing: (1, 1, 1))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Raw", deny_unknown_fields)]
pub struct RawDef {
    /// The file (gzipped or not); relative to the scene file's folder.
    pub path: PathBuf,
    /// Samples per axis, x fastest; each at least 2.
    pub dims: [usize; 3],
    /// Element type.
    #[serde(rename = "type")]
    pub element: ElementDef,
    /// Byte order of multi-byte elements.
    #[serde(default)]
    pub byte_order: ByteOrderDef,
    /// World distance between samples per axis, > 0.
    #[serde(default = "default_spacing")]
    pub spacing: [f64; 3],
    /// Bytes to skip at the start of the file.
    #[serde(default)]
    pub header_bytes: usize,
}

/// `(file: Nifti("head.nii.gz"), iso: 40, ...)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Volume", deny_unknown_fields)]
pub struct VolumeDef {
    /// The samples.
    pub file: VolumeFile,
    /// The isovalue, in the file's units (NIfTI scaling applied).
    pub iso: f64,
    /// Which side is solid.
    #[serde(default)]
    pub side: SideDef,
    /// Colour of the surface.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
    /// Keep only the part inside this world box; its faces become surface.
    #[serde(default)]
    pub clip: Option<ClipDef>,
    /// DICOM only: the Series Instance UID to read from a folder holding
    /// several series.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<String>,
}

/// `(samples: 160, iso: 300)`: the phantom covers 320 mm centred on the
/// origin, world units millimetres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "CtPhantom", deny_unknown_fields)]
pub struct CtPhantomDef {
    /// Samples per axis, 2..=512.
    #[serde(default = "default_ct_samples")]
    pub samples: usize,
    /// The isovalue in Hounsfield units (air -1000, soft tissue 40, bone 700).
    pub iso: f64,
    /// Which side is solid.
    #[serde(default)]
    pub side: SideDef,
    /// Colour of the surface.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
    /// Keep only the part inside this world box; its faces become surface.
    #[serde(default)]
    pub clip: Option<ClipDef>,
}

/// `(samples: 512)`: the blobs field sampled at `(i, j, k) / samples` on
/// world `[0, 1]^3`, solid where it exceeds `iso`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Blobs", deny_unknown_fields)]
pub struct BlobsDef {
    /// Samples per axis, 3..=1024.
    #[serde(default = "default_blobs_samples")]
    pub samples: usize,
    /// The isovalue (the benchmark's is 0.4).
    #[serde(default = "default_blobs_iso")]
    pub iso: f64,
    /// Colour of the surface.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
}

/// `(terrain: "terrain.json", heightmap: "heightmap.png", texture: Some(..), buildings: Some(..), ...)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "City", deny_unknown_fields)]
pub struct CityDef {
    /// JSON with the heightmap's `extent` `[xmin, ymin, xmax, ymax]` and
    /// `height_range` `[lo, hi]` (world heights of PNG values 0 and 65535).
    pub terrain: PathBuf,
    /// A 16-bit grayscale PNG, row 0 = north.
    pub heightmap: PathBuf,
    /// An RGB PNG draped over the extent; `None` paints it `colour`.
    #[serde(default)]
    pub texture: Option<PathBuf>,
    /// GeoJSON footprints with a numeric `height` each; `None` for none.
    #[serde(default)]
    pub buildings: Option<PathBuf>,
    /// Terrain colour without a texture.
    #[serde(default = "default_colour")]
    pub colour: [u8; 3],
    /// Depth limit away from buildings; `None` is the scene's `depth`.
    #[serde(default)]
    pub terrain_depth: Option<u8>,
    /// Depth limit at building walls and roofs; `None` is the scene's `depth`.
    #[serde(default)]
    pub building_depth: Option<u8>,
}

/// Boolean operations of `Csg`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum OpDef {
    /// A or B.
    Union,
    /// A and B.
    Intersection,
    /// A without B.
    Difference,
    /// A or B but not both.
    Xor,
}

/// `(op: Difference, a: Sphere(..), b: Box(..))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Csg", deny_unknown_fields)]
pub struct CsgDef {
    /// The operation.
    pub op: OpDef,
    /// The left operand.
    pub a: Box<Source>,
    /// The right operand.
    pub b: Box<Source>,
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
    /// The sub-voxel surface plane per boundary leaf, so that hits lie on
    /// the surface rather than on the voxel (needs `normal`); `None` for
    /// none.
    #[serde(default)]
    pub surface: Option<SurfaceDef>,
}

impl Default for ChannelsDef {
    fn default() -> ChannelsDef {
        ChannelsDef {
            normal: default_normal(),
            colour: default_colour_enc(),
            diffuse: false,
            surface: None,
        }
    }
}

/// Surface encodings (see `octree_core::SurfaceEncoding`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SurfaceDef {
    /// One byte per leaf: the plane's offset along the leaf's normal.
    Plane8,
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
fn default_level_height() -> f64 {
    0.42
}
fn default_spacing() -> [f64; 3] {
    [1.0; 3]
}
fn default_voxel_size() -> f64 {
    1.0
}
fn default_blobs_samples() -> usize {
    512
}
fn default_blobs_iso() -> f64 {
    octree_sources::blobs::BLOBS_ISO
}
fn default_ct_samples() -> usize {
    160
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
