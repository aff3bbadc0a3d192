//! Data sources of a scene: from a checked [`Source`] variant to the solid
//! of an `octree-sources` importer, with paths resolved against the scene
//! file's folder and every importer error named by the scene file and the
//! field that led to it.
//!
//! Not here: analytic sources and unions (see `build`), clipping (`clip`),
//! boolean combinations of trees (`build`).

use std::path::{Path, PathBuf};

use octree_core::{Aabb, Solid};
use octree_sources::ErrorKind as DataKind;
use octree_sources::field::{IsoOptions, Isosurface, Side};
use octree_sources::levitus::{GridOptions, Quantity, Region, SEA_OF_JAPAN};
use octree_sources::nifti::{ByteOrder, ElementType, RawLayout};

use crate::error::{SceneError, SceneErrorKind};
use crate::schema::{
    BlobsDef, ByteOrderDef, CityDef, ClipDef, CtPhantomDef, ElementDef, MoleculeDef, OceanDef, OceanField,
    PointCloudDef, SideDef, Source, VolumeDef, VolumeFile, VoxDef,
};

/// What loading a data source needs to know about its scene.
pub(crate) struct Ctx<'a> {
    /// The scene file, for messages.
    pub file: &'a str,
    /// The folder relative paths are resolved against.
    pub base: &'a Path,
    /// The scene's depth (the default of per-part depths and of the ocean's
    /// refinement).
    pub depth: u8,
}

impl Ctx<'_> {
    /// `p` resolved against the scene file's folder (absolute paths as they are).
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base.join(p)
        }
    }

    fn data_err(&self, field: String, source: octree_sources::Error) -> SceneError {
        SceneError::new(SceneErrorKind::Data {
            file: self.file.to_string(),
            field,
            source,
        })
    }
}

/// Whether the file `p` (resolved) can be opened; the message names it.
pub(crate) fn check_readable(ctx: &Ctx<'_>, p: &Path) -> Result<(), String> {
    let r = ctx.resolve(p);
    match std::fs::File::open(&r) {
        Ok(f) if f.metadata().is_ok_and(|m| m.is_dir()) => Err(format!("{} is a folder, not a file", r.display())),
        Ok(_) => Ok(()),
        Err(e) => Err(format!("cannot read {}: {e}", r.display())),
    }
}

/// Whether `p` (resolved) exists, as a file or a folder; the message names it.
pub(crate) fn check_exists(ctx: &Ctx<'_>, p: &Path) -> Result<(), String> {
    let r = ctx.resolve(p);
    std::fs::metadata(&r)
        .map(|_| ())
        .map_err(|e| format!("cannot read {}: {e}", r.display()))
}

/// The voxel edge of a source whose voxels must be the tree's cells (a
/// `.vox` model, a point cloud at `depth`), given its loaded `bounds`;
/// `None` for other sources (their frame is fitted).
pub(crate) fn aligned_voxel(s: &Source, bounds: &Aabb, depth: u8) -> Option<f64> {
    let longest = |min: &[f64; 3], max: &[f64; 3]| (0..3).map(|a| max[a] - min[a]).fold(0.0, f64::max);
    match s {
        Source::Vox(v) => Some(v.voxel_size),
        Source::PointCloud(p) => {
            let l = match &p.world_box {
                Some(b) => longest(&b.min, &b.max),
                None => longest(&bounds.min, &bounds.max),
            };
            Some(octree_sources::las::voxel_edge(l, depth))
        }
        _ => None,
    }
}

/// Refinement of the 1-degree ocean grid for a build depth: a refined cell
/// spans a few voxels (1 up to depth 6, then 2, 4 and 8).
pub(crate) fn ocean_refine(depth: u8) -> usize {
    1 << depth.saturating_sub(6).min(3)
}

fn side(s: SideDef) -> Side {
    match s {
        SideDef::Above => Side::Above,
        SideDef::Below => Side::Below,
    }
}

fn aabb(c: &Option<ClipDef>) -> Option<Aabb> {
    c.as_ref().map(|c| Aabb::new(c.min, c.max))
}

/// An isosurface of `grid`, its errors named by `field`'s `iso` and `clip`.
fn isosurface(
    ctx: &Ctx<'_>,
    field: &str,
    grid: &octree_sources::field::Grid,
    opts: &IsoOptions,
    name: &str,
) -> Result<Isosurface, SceneError> {
    Isosurface::new(grid, opts, name).map_err(|e| {
        let f = match e.kind() {
            DataKind::IsoOutOfRange { .. } => "iso",
            _ => "clip",
        };
        ctx.data_err(format!("{field}.{f}"), e)
    })
}

/// A molecule: CPK colours, or every ball in one colour.
pub(crate) fn molecule(d: &MoleculeDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let path_err = |e| ctx.data_err(format!("{field}.path"), e);
    let m = octree_sources::pdb::read_pdb(ctx.resolve(&d.path)).map_err(path_err)?;
    match d.colour {
        None => Ok(Box::new(m)),
        Some(colour) => {
            let balls = m
                .spheres()
                .balls()
                .iter()
                .map(|b| octree_sources::spheres::Ball { colour, ..*b })
                .collect();
            Ok(Box::new(
                octree_sources::spheres::SphereSet::new(balls).map_err(path_err)?,
            ))
        }
    }
}

/// An ocean isosurface.
pub(crate) fn ocean(d: &OceanDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let region = d.region.map_or(SEA_OF_JAPAN, |r| Region { lon: r.lon, lat: r.lat });
    let path = ctx.resolve(&d.path);
    let ocean = octree_sources::levitus::read_levitus(&path, &region).map_err(|e| {
        let f = match e.kind() {
            DataKind::Options(_) | DataKind::Empty(_) if d.region.is_some() => "region",
            _ => "path",
        };
        ctx.data_err(format!("{field}.{f}"), e)
    })?;
    let q = match d.field {
        OceanField::T => Quantity::Temperature,
        OceanField::V => Quantity::SoundSpeed,
        OceanField::S => Quantity::Salinity,
    };
    // The range is checked before the (costly) refinement.
    let (lo, hi) = ocean.range(q);
    if !(d.iso >= lo as f64 && d.iso <= hi as f64) {
        let e = octree_sources::Error::new(
            path.display().to_string(),
            DataKind::IsoOutOfRange {
                iso: d.iso,
                min: lo as f64,
                max: hi as f64,
            },
        );
        return Err(ctx.data_err(format!("{field}.iso"), e));
    }
    let r = d.refine.map_or_else(|| ocean_refine(ctx.depth), |r| r as usize);
    let grid = ocean
        .grid(
            q,
            &GridOptions {
                level_height: d.level_height,
                refine: [r; 3],
            },
        )
        .map_err(|e| ctx.data_err(format!("{field}.level_height"), e))?;
    let opts = IsoOptions {
        iso: d.iso,
        side: side(d.side),
        colour: d.colour,
        clip: aabb(&d.clip),
    };
    Ok(Box::new(isosurface(
        ctx,
        field,
        &grid,
        &opts,
        &path.display().to_string(),
    )?))
}

/// An isosurface of a NIfTI or raw volume.
pub(crate) fn volume(d: &VolumeDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let (v, name) = match &d.file {
        VolumeFile::Nifti(p) => {
            let path = ctx.resolve(p);
            let v =
                octree_sources::nifti::read_nifti(&path).map_err(|e| ctx.data_err(format!("{field}.file.Nifti"), e))?;
            (v, path.display().to_string())
        }
        VolumeFile::Raw(r) => {
            let path = ctx.resolve(&r.path);
            let layout = RawLayout {
                dims: r.dims,
                element: match r.element {
                    ElementDef::U8 => ElementType::U8,
                    ElementDef::I16 => ElementType::I16,
                    ElementDef::U16 => ElementType::U16,
                    ElementDef::F32 => ElementType::F32,
                },
                byte_order: match r.byte_order {
                    ByteOrderDef::Little => ByteOrder::Little,
                    ByteOrderDef::Big => ByteOrder::Big,
                },
                spacing: r.spacing,
                header_bytes: r.header_bytes,
            };
            let v = octree_sources::nifti::read_raw(&path, &layout)
                .map_err(|e| ctx.data_err(format!("{field}.file.Raw.path"), e))?;
            (v, path.display().to_string())
        }
        VolumeFile::Dicom(p) => {
            let path = ctx.resolve(p);
            let v = octree_sources::dicom::read_dicom(&path, d.series.as_deref()).map_err(|e| {
                let f = match e.kind() {
                    DataKind::Options(m) if m.contains("series") => "series".to_string(),
                    _ => "file.Dicom".to_string(),
                };
                ctx.data_err(format!("{field}.{f}"), e)
            })?;
            (v, path.display().to_string())
        }
    };
    let opts = IsoOptions {
        iso: d.iso,
        side: side(d.side),
        colour: d.colour,
        clip: aabb(&d.clip),
    };
    Ok(Box::new(isosurface(ctx, field, &v.grid, &opts, &name)?))
}

/// An isosurface of the CT phantom.
pub(crate) fn ct_phantom(d: &CtPhantomDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let grid = octree_sources::phantom::ct_phantom(d.samples);
    let opts = IsoOptions {
        iso: d.iso,
        side: side(d.side),
        colour: d.colour,
        clip: aabb(&d.clip),
    };
    Ok(Box::new(isosurface(ctx, field, &grid, &opts, "<ct phantom>")?))
}

/// An isosurface of the blobs field.
pub(crate) fn blobs(d: &BlobsDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let grid = octree_sources::blobs::blobs(d.samples);
    let opts = IsoOptions {
        colour: d.colour,
        ..IsoOptions::above(d.iso)
    };
    Ok(Box::new(isosurface(ctx, field, &grid, &opts, "<blobs>")?))
}

/// A city: terrain, texture and buildings from their own files.
pub(crate) fn city(d: &CityDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    use octree_sources::city;
    let err = |f: &'static str| move |e| ctx.data_err(format!("{field}.{f}"), e);
    let spec = city::TerrainSpec::read_json(ctx.resolve(&d.terrain)).map_err(err("terrain"))?;
    let hm = city::read_heightmap(ctx.resolve(&d.heightmap), &spec).map_err(err("heightmap"))?;
    let texture = match &d.texture {
        Some(p) => city::read_texture(ctx.resolve(p)).map_err(err("texture"))?,
        None => city::Texture::uniform(d.colour),
    };
    let footprints = match &d.buildings {
        Some(p) => city::read_buildings(ctx.resolve(p)).map_err(err("buildings"))?,
        None => Vec::new(),
    };
    let depths = (
        d.terrain_depth.unwrap_or(ctx.depth),
        d.building_depth.unwrap_or(ctx.depth),
    );
    let c = city::City::new(&spec, &hm, texture, &footprints, depths).map_err(err("terrain"))?;
    Ok(Box::new(c))
}

/// A MagicaVoxel model (or its composed scene graph).
pub(crate) fn vox(d: &VoxDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    use octree_sources::vox::{VoxSelect, read_vox};
    let select = d.model.map_or(VoxSelect::Scene, VoxSelect::Model);
    let m = read_vox(ctx.resolve(&d.path), select, d.voxel_size).map_err(|e| {
        let f = match e.kind() {
            DataKind::Options(m) if m.contains("does not exist") || m.contains("`model`") => "model",
            _ => "path",
        };
        ctx.data_err(format!("{field}.{f}"), e)
    })?;
    Ok(Box::new(m))
}

/// A LiDAR point cloud as voxels at the scene's depth.
pub(crate) fn point_cloud(d: &PointCloudDef, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    use octree_sources::las::{CloudOptions, read_las};
    let opts = CloudOptions {
        classes: d.classes.as_ref().map(|v| v.iter().flat_map(|c| c.codes()).collect()),
        world_box: aabb(&d.world_box),
        depth: ctx.depth,
        colour: d.colour,
    };
    let (cloud, _) = read_las(ctx.resolve(&d.path), &opts).map_err(|e| {
        let f = match e.kind() {
            DataKind::Empty(_) if d.world_box.is_some() => "box",
            DataKind::Empty(_) if d.classes.is_some() => "classes",
            _ => "path",
        };
        ctx.data_err(format!("{field}.{f}"), e)
    })?;
    Ok(Box::new(cloud))
}
