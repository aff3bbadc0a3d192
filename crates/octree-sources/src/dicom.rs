//! Volumes from DICOM (through dicom-rs: `dicom-object`, `dicom-pixeldata`):
//! a series folder of single-frame slices, or one enhanced multi-frame file.
//!
//! Both give a [`Volume`] like NIfTI's: a [`Grid`] of `f32` samples, x
//! fastest, at the origin, index axes as world axes (x along a row, y down
//! the columns, z along the slice normal; world units millimetres), the
//! modality rescale (`Rescale Slope`/`Rescale Intercept`, so Hounsfield units
//! for CT) applied per slice or frame.
//!
//! - **A folder**: every file in it (not below it) that carries the DICOM
//!   magic `DICM` at byte 128 is read; other files are skipped. The slices
//!   of one Series Instance UID (0020,000E) form the volume: a folder with
//!   several series is an error listing them, unless the caller names one.
//!   Slices are sorted by Image Position (Patient) (0020,0032) projected on
//!   the slice normal (the cross product of the two Image Orientation
//!   (Patient) (0020,0037) directions), never by file name; the slice
//!   spacing is the distance between those projections (not Slice
//!   Thickness). Duplicated positions, a gap of a missing slice (a step over
//!   1.5 times the smallest), uneven steps (more than 1% apart), differing
//!   orientation, size or pixel spacing, and a series of one slice are
//!   errors naming the files.
//! - **A file** with Number of Frames (0028,0008) above 1: its frames are
//!   placed by the Plane Position Sequence of the Per-Frame Functional Groups
//!   (5200,9230) and oriented by the Plane Orientation Sequence, per frame or
//!   shared (5200,9229), with Pixel Spacing from the Pixel Measures Sequence;
//!   the same checks hold, naming the frames. A single-frame file alone is
//!   one slice: an error asking for its folder.
//!
//! Pixel data is decoded by `dicom-pixeldata` with its pure-Rust codecs
//! only (native, deflated, RLE lossless, JPEG baseline/extended/lossless);
//! any other transfer syntax (JPEG 2000, JPEG-LS, ...) is an error naming
//! it. Only one sample per pixel (MONOCHROME1/2) is read.
//!
//! Not here: resampling oblique or uneven series, 4D series, colour images,
//! DICOMDIR indexes, patient-space orientation (world = index axes, as for
//! NIfTI).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_core::Tag;
use dicom_object::{InMemDicomObject, OpenFileOptions};
use glam::DVec3;

use crate::error::{Error, ErrorKind};
use crate::field::Grid;
use crate::nifti::Volume;

/// Most samples of a volume (2^28, 1 GiB of `f32`).
pub const MAX_SAMPLES: u64 = 1 << 28;
/// Most files read from one folder.
pub const MAX_FILES: usize = 8192;

mod tags {
    use dicom_core::Tag;
    pub const SERIES_INSTANCE_UID: Tag = Tag(0x0020, 0x000E);
    pub const SERIES_DESCRIPTION: Tag = Tag(0x0008, 0x103E);
    pub const IMAGE_POSITION: Tag = Tag(0x0020, 0x0032);
    pub const IMAGE_ORIENTATION: Tag = Tag(0x0020, 0x0037);
    pub const PIXEL_SPACING: Tag = Tag(0x0028, 0x0030);
    pub const ROWS: Tag = Tag(0x0028, 0x0010);
    pub const COLUMNS: Tag = Tag(0x0028, 0x0011);
    pub const SAMPLES_PER_PIXEL: Tag = Tag(0x0028, 0x0002);
    pub const NUMBER_OF_FRAMES: Tag = Tag(0x0028, 0x0008);
    pub const PIXEL_DATA: Tag = Tag(0x7FE0, 0x0010);
    pub const SHARED_GROUPS: Tag = Tag(0x5200, 0x9229);
    pub const PER_FRAME_GROUPS: Tag = Tag(0x5200, 0x9230);
    pub const PLANE_POSITION_SEQ: Tag = Tag(0x0020, 0x9113);
    pub const PLANE_ORIENTATION_SEQ: Tag = Tag(0x0020, 0x9116);
    pub const PIXEL_MEASURES_SEQ: Tag = Tag(0x0028, 0x9110);
}

type Obj = InMemDicomObject;

/// One slice (a file or a frame) with its geometry.
#[derive(Clone, Debug)]
struct Slice {
    /// The file, and for an enhanced file the frame ("frame 3").
    label: String,
    file: PathBuf,
    frame: u32,
    pos: [f64; 3],
    orient: [f64; 6],
    spacing: [f64; 2],
    rows: u32,
    cols: u32,
}

/// Read a DICOM volume: a series folder or an enhanced multi-frame file.
/// `series` picks a Series Instance UID in a folder holding several.
///
/// # Errors
/// `Io` naming the path; `Format` naming the file and field for a missing
/// or malformed attribute or unreadable file; `Options` for a folder with
/// several series and no `series` given (the message lists them), or a
/// `series` not in the folder; `Empty` for a folder without DICOM files or
/// a volume of one slice; `Unsupported` for a transfer syntax without a
/// pure-Rust decoder, several samples per pixel or an oblique mix of
/// orientations; `Format` for duplicated, missing or unevenly spaced slices.
pub fn read_dicom(path: impl AsRef<Path>, series: Option<&str>) -> Result<Volume, Error> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    let slices = if meta.is_dir() {
        series_slices(path, series)?
    } else {
        enhanced_slices(path)?
    };
    assemble(path, slices)
}

fn fmt_err(file: &Path, m: impl Into<String>) -> Error {
    Error::file(file, ErrorKind::Format(m.into()))
}

/// The DICOM magic: 128 bytes of preamble, then `DICM`.
fn has_magic(path: &Path) -> bool {
    use std::io::Read;
    let mut b = [0u8; 132];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut b))
        .is_ok_and(|()| &b[128..] == b"DICM")
}

fn open_header(path: &Path) -> Result<dicom_object::DefaultDicomObject, Error> {
    OpenFileOptions::new()
        .read_until(tags::PIXEL_DATA)
        .open_file(path)
        .map_err(|e| fmt_err(path, format!("not a readable DICOM file: {e}")))
}

fn element_str(obj: &Obj, tag: Tag) -> Option<String> {
    let e = obj.element_opt(tag).ok().flatten()?;
    let s = e.to_str().ok()?;
    Some(s.trim_matches(|c: char| c == '\0' || c.is_whitespace()).to_string())
}

fn floats(obj: &Obj, tag: Tag, name: &str, n: usize, file: &Path, label: &str) -> Result<Vec<f64>, Error> {
    let e = obj
        .element_opt(tag)
        .ok()
        .flatten()
        .ok_or_else(|| fmt_err(file, format!("{label}: missing {name} {tag}")))?;
    let v = e
        .to_multi_float64()
        .map_err(|err| fmt_err(file, format!("{label}: {name} {tag} is not numbers: {err}")))?;
    if v.len() != n || !v.iter().all(|x| x.is_finite()) {
        return Err(fmt_err(
            file,
            format!("{label}: {name} {tag} must be {n} finite numbers, got {v:?}"),
        ));
    }
    Ok(v)
}

fn uint(obj: &Obj, tag: Tag, name: &str, file: &Path, label: &str) -> Result<u32, Error> {
    let e = obj
        .element_opt(tag)
        .ok()
        .flatten()
        .ok_or_else(|| fmt_err(file, format!("{label}: missing {name} {tag}")))?;
    let v: i64 = e
        .to_int()
        .map_err(|err| fmt_err(file, format!("{label}: {name} {tag} is not an integer: {err}")))?;
    u32::try_from(v)
        .ok()
        .filter(|&v| v > 0)
        .ok_or_else(|| fmt_err(file, format!("{label}: {name} {tag} = {v} must be positive")))
}

/// The items of the sequence `tag` in `obj`.
fn items(obj: &Obj, tag: Tag) -> Option<&[Obj]> {
    obj.element_opt(tag).ok().flatten()?.items()
}

/// The first item of sequence `inner` inside the first item of `group`.
fn nested(group: Option<&Obj>, inner: Tag) -> Option<&Obj> {
    items(group?, inner)?.first()
}

fn series_slices(dir: &Path, want: Option<&str>) -> Result<Vec<Slice>, Error> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::file(dir, ErrorKind::Io(e)))?;
    let mut files: Vec<PathBuf> = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| Error::file(dir, ErrorKind::Io(e)))?;
        let p = entry.path();
        if p.is_file() && has_magic(&p) {
            files.push(p);
        }
        if files.len() > MAX_FILES {
            return Err(Error::file(
                dir,
                ErrorKind::Options(format!("more than {MAX_FILES} DICOM files in one folder")),
            ));
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(Error::file(
            dir,
            ErrorKind::Empty("no DICOM file (DICM at byte 128) in the folder".into()),
        ));
    }
    // Series UID -> (description, files).
    let mut by_series: BTreeMap<String, (String, Vec<(PathBuf, dicom_object::DefaultDicomObject)>)> = BTreeMap::new();
    for f in files {
        let obj = open_header(&f)?;
        let uid = element_str(&obj, tags::SERIES_INSTANCE_UID)
            .filter(|s| !s.is_empty())
            .ok_or_else(|| fmt_err(&f, format!("missing Series Instance UID {}", tags::SERIES_INSTANCE_UID)))?;
        let desc = element_str(&obj, tags::SERIES_DESCRIPTION).unwrap_or_default();
        let e = by_series.entry(uid).or_insert_with(|| (desc, Vec::new()));
        e.1.push((f, obj));
    }
    let list = || {
        by_series
            .iter()
            .map(|(u, (d, v))| {
                format!(
                    "{u} ({} files{})",
                    v.len(),
                    if d.is_empty() {
                        String::new()
                    } else {
                        format!(", {d:?}")
                    }
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    let chosen = match want {
        Some(u) => by_series.get(u).map(|_| u.to_string()).ok_or_else(|| {
            Error::file(
                dir,
                ErrorKind::Options(format!("no series {u:?} in the folder; it holds: {}", list())),
            )
        })?,
        None if by_series.len() == 1 => by_series.keys().next().expect("one series").clone(),
        None => {
            return Err(Error::file(
                dir,
                ErrorKind::Options(format!(
                    "the folder holds {} series; choose one with `series`: {}",
                    by_series.len(),
                    list()
                )),
            ));
        }
    };
    let (_, objs) = by_series.remove(&chosen).expect("chosen from the map");
    let mut out = Vec::with_capacity(objs.len());
    for (f, obj) in objs {
        let label = f
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        if let Some(n) = element_str(&obj, tags::NUMBER_OF_FRAMES).and_then(|s| s.parse::<u32>().ok())
            && n > 1
        {
            return Err(fmt_err(
                &f,
                format!("a multi-frame file ({n} frames) inside a series folder: open it alone"),
            ));
        }
        let pos = floats(&obj, tags::IMAGE_POSITION, "Image Position (Patient)", 3, &f, &label)?;
        let orient = floats(
            &obj,
            tags::IMAGE_ORIENTATION,
            "Image Orientation (Patient)",
            6,
            &f,
            &label,
        )?;
        let spacing = floats(&obj, tags::PIXEL_SPACING, "Pixel Spacing", 2, &f, &label)?;
        let rows = uint(&obj, tags::ROWS, "Rows", &f, &label)?;
        let cols = uint(&obj, tags::COLUMNS, "Columns", &f, &label)?;
        out.push(Slice {
            label,
            file: f,
            frame: 0,
            pos: [pos[0], pos[1], pos[2]],
            orient: std::array::from_fn(|i| orient[i]),
            spacing: [spacing[0], spacing[1]],
            rows,
            cols,
        });
    }
    Ok(out)
}

fn enhanced_slices(file: &Path) -> Result<Vec<Slice>, Error> {
    if !has_magic(file) {
        return Err(fmt_err(file, "not a DICOM file: no DICM magic at byte 128"));
    }
    let obj = open_header(file)?;
    let frames = element_str(&obj, tags::NUMBER_OF_FRAMES)
        .and_then(|s| s.parse::<u32>().ok())
        .unwrap_or(1);
    if frames < 2 {
        return Err(Error::file(
            file,
            ErrorKind::Empty(
                "one slice is not a volume: give the folder of its series, or an enhanced multi-frame file".into(),
            ),
        ));
    }
    let rows = uint(&obj, tags::ROWS, "Rows", file, "")?;
    let cols = uint(&obj, tags::COLUMNS, "Columns", file, "")?;
    let per_frame = items(&obj, tags::PER_FRAME_GROUPS).ok_or_else(|| {
        fmt_err(
            file,
            format!(
                "{frames} frames but no Per-Frame Functional Groups Sequence {}: cannot place them",
                tags::PER_FRAME_GROUPS
            ),
        )
    })?;
    if per_frame.len() != frames as usize {
        return Err(fmt_err(
            file,
            format!(
                "Per-Frame Functional Groups Sequence {} has {} items for {frames} frames",
                tags::PER_FRAME_GROUPS,
                per_frame.len()
            ),
        ));
    }
    let shared = items(&obj, tags::SHARED_GROUPS).and_then(|v| v.first());
    let mut out = Vec::with_capacity(frames as usize);
    for (i, item) in per_frame.iter().enumerate() {
        let label = format!("frame {}", i + 1);
        let pick = |seq: Tag| nested(Some(item), seq).or_else(|| nested(shared, seq));
        let missing = |what: &str, seq: Tag| {
            fmt_err(
                file,
                format!("{label}: no {what} {seq} in its per-frame or the shared functional groups"),
            )
        };
        let p = pick(tags::PLANE_POSITION_SEQ)
            .ok_or_else(|| missing("Plane Position Sequence", tags::PLANE_POSITION_SEQ))?;
        let o = pick(tags::PLANE_ORIENTATION_SEQ)
            .ok_or_else(|| missing("Plane Orientation Sequence", tags::PLANE_ORIENTATION_SEQ))?;
        let m = pick(tags::PIXEL_MEASURES_SEQ)
            .ok_or_else(|| missing("Pixel Measures Sequence", tags::PIXEL_MEASURES_SEQ))?;
        let pos = floats(p, tags::IMAGE_POSITION, "Image Position (Patient)", 3, file, &label)?;
        let orient = floats(
            o,
            tags::IMAGE_ORIENTATION,
            "Image Orientation (Patient)",
            6,
            file,
            &label,
        )?;
        let spacing = floats(m, tags::PIXEL_SPACING, "Pixel Spacing", 2, file, &label)?;
        out.push(Slice {
            label,
            file: file.to_path_buf(),
            frame: i as u32,
            pos: [pos[0], pos[1], pos[2]],
            orient: std::array::from_fn(|i| orient[i]),
            spacing: [spacing[0], spacing[1]],
            rows,
            cols,
        });
    }
    Ok(out)
}

/// Check the geometry, sort, decode and stack the slices.
fn assemble(path: &Path, mut slices: Vec<Slice>) -> Result<Volume, Error> {
    let first = slices
        .first()
        .cloned()
        .ok_or_else(|| Error::file(path, ErrorKind::Empty("no slices".into())))?;
    if slices.len() < 2 {
        return Err(Error::file(
            &first.file,
            ErrorKind::Empty(format!(
                "the series has one slice ({}): one slice is not a volume",
                first.label
            )),
        ));
    }
    let row = [first.orient[0], first.orient[1], first.orient[2]];
    let col = [first.orient[3], first.orient[4], first.orient[5]];
    let (row, col) = (DVec3::from(row), DVec3::from(col));
    let normal = row.cross(col);
    let nl = normal.length();
    if !(nl > 0.5 && (row.length() - 1.0).abs() < 1e-3 && (col.length() - 1.0).abs() < 1e-3) {
        return Err(fmt_err(
            &first.file,
            format!(
                "{}: Image Orientation (Patient) {:?} is not two orthogonal unit directions",
                first.label, first.orient
            ),
        ));
    }
    let normal = normal / nl;
    // Position along the slice normal.
    let along = |p: [f64; 3]| DVec3::from(p).dot(normal);
    if first.spacing.iter().any(|&s| s <= 0.0) {
        return Err(fmt_err(
            &first.file,
            format!("{}: Pixel Spacing {:?} must be positive", first.label, first.spacing),
        ));
    }
    for s in &slices[1..] {
        let same_orient = (0..6).all(|i| (s.orient[i] - first.orient[i]).abs() < 1e-4);
        if !same_orient {
            return Err(Error::file(
                &s.file,
                ErrorKind::Unsupported(format!(
                    "{}: Image Orientation (Patient) {:?} differs from {}'s {:?}: slices of one volume must be parallel",
                    s.label, s.orient, first.label, first.orient
                )),
            ));
        }
        if (s.rows, s.cols) != (first.rows, first.cols) {
            return Err(fmt_err(
                &s.file,
                format!(
                    "{}: Rows x Columns {} x {} differ from {}'s {} x {}",
                    s.label, s.rows, s.cols, first.label, first.rows, first.cols
                ),
            ));
        }
        if (0..2).any(|i| (s.spacing[i] - first.spacing[i]).abs() > 1e-4 * first.spacing[i]) {
            return Err(fmt_err(
                &s.file,
                format!(
                    "{}: Pixel Spacing {:?} differs from {}'s {:?}",
                    s.label, s.spacing, first.label, first.spacing
                ),
            ));
        }
    }
    slices.sort_by(|a, b| along(a.pos).total_cmp(&along(b.pos)));
    let d: Vec<f64> = slices.windows(2).map(|w| along(w[1].pos) - along(w[0].pos)).collect();
    let scale = first.spacing[0].max(first.spacing[1]);
    for (i, &g) in d.iter().enumerate() {
        if g < 1e-3 * scale {
            let (a, b) = (&slices[i], &slices[i + 1]);
            return Err(fmt_err(
                &b.file,
                format!(
                    "{} and {} lie at the same position along the slice normal ({:.4} mm apart): a duplicated slice",
                    a.label, b.label, g
                ),
            ));
        }
    }
    let step = d.iter().cloned().fold(f64::INFINITY, f64::min);
    for (i, &g) in d.iter().enumerate() {
        let (a, b) = (&slices[i], &slices[i + 1]);
        if g > 1.5 * step {
            return Err(fmt_err(
                &b.file,
                format!(
                    "a slice is missing between {} and {}: they are {g:.4} mm apart, the spacing elsewhere is {step:.4} mm",
                    a.label, b.label
                ),
            ));
        }
        if g > 1.01 * step {
            return Err(fmt_err(
                &b.file,
                format!(
                    "uneven slice spacing: {} to {} is {g:.4} mm, the smallest step is {step:.4} mm (more than 1% apart)",
                    a.label, b.label
                ),
            ));
        }
    }
    // The mean step: the positions, not Slice Thickness.
    let spacing_z = (along(slices[slices.len() - 1].pos) - along(slices[0].pos)) / d.len() as f64;
    let (rows, cols) = (first.rows as usize, first.cols as usize);
    let n = (rows as u64) * (cols as u64) * slices.len() as u64;
    if n > MAX_SAMPLES {
        return Err(Error::file(
            path,
            ErrorKind::Options(format!(
                "{cols} x {rows} x {} samples, more than {MAX_SAMPLES}",
                slices.len()
            )),
        ));
    }
    let mut values = Vec::with_capacity(n as usize);
    // Decode file by file (an enhanced file once, all its frames).
    let mut cache: Option<(PathBuf, dicom_object::DefaultDicomObject)> = None;
    for s in &slices {
        if cache.as_ref().is_none_or(|(p, _)| p != &s.file) {
            let obj = dicom_object::open_file(&s.file)
                .map_err(|e| fmt_err(&s.file, format!("not a readable DICOM file: {e}")))?;
            check_decodable(&s.file, &obj)?;
            cache = Some((s.file.clone(), obj));
        }
        let obj = &cache.as_ref().expect("just set").1;
        let frame = decode_frame(obj, s, rows * cols)?;
        values.extend_from_slice(&frame);
    }
    let name = path.display().to_string();
    let grid = Grid::new(
        [cols, rows, slices.len()],
        [0.0; 3],
        [first.spacing[1], first.spacing[0], spacing_z],
        values,
        &name,
    )?;
    let range = grid.range();
    Ok(Volume {
        grid,
        element: "dicom",
        range,
    })
}

/// Refuse transfer syntaxes without a pure-Rust pixel decoder, and images
/// of several samples per pixel, naming them.
fn check_decodable(file: &Path, obj: &dicom_object::DefaultDicomObject) -> Result<(), Error> {
    use dicom_encoding::transfer_syntax::TransferSyntaxIndex;
    let uid = obj.meta().transfer_syntax().trim_end_matches('\0').to_string();
    match dicom_transfer_syntax_registry::TransferSyntaxRegistry.get(&uid) {
        None => {
            return Err(Error::file(
                file,
                ErrorKind::Unsupported(format!("transfer syntax {uid} is unknown")),
            ));
        }
        Some(ts) if ts.is_unsupported_pixel_encapsulation() || !ts.can_decode_all() => {
            return Err(Error::file(
                file,
                ErrorKind::Unsupported(format!(
                    "transfer syntax {} ({uid}): no pure-Rust decoder is built in; convert the series to \
                     an uncompressed or RLE transfer syntax",
                    ts.name()
                )),
            ));
        }
        Some(_) => {}
    }
    if let Some(spp) = element_str(obj, tags::SAMPLES_PER_PIXEL).and_then(|s| s.parse::<u32>().ok())
        && spp != 1
    {
        return Err(Error::file(
            file,
            ErrorKind::Unsupported(format!(
                "Samples per Pixel {} = {spp}: only single-sample (grayscale) images are volumes",
                tags::SAMPLES_PER_PIXEL
            )),
        ));
    }
    Ok(())
}

/// One slice's samples, rescaled (modality LUT), row by row.
fn decode_frame(obj: &dicom_object::DefaultDicomObject, s: &Slice, n: usize) -> Result<Vec<f32>, Error> {
    use dicom_pixeldata::PixelDecoder;
    let bad = |m: String| Error::file(&s.file, ErrorKind::Format(format!("{}: pixel data: {m}", s.label)));
    let decoded = obj.decode_pixel_data_frame(s.frame).map_err(|e| bad(e.to_string()))?;
    // A frame decoded alone is frame 0 of the result.
    let v: Vec<f32> = decoded.to_vec_frame(0).map_err(|e| bad(e.to_string()))?;
    if v.len() != n {
        return Err(bad(format!("{} samples, Rows x Columns needs {n}", v.len())));
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(bad("a rescaled sample is not finite (Rescale Slope/Intercept)".into()));
    }
    Ok(v)
}

/// Writing DICOM fixtures: a synthetic series or enhanced file of a grid,
/// in Hounsfield units stored as `int16` with a rescale.
pub mod write {
    use std::path::Path;

    use dicom_core::value::DataSetSequence;
    use dicom_core::{DataElement, PrimitiveValue, Tag, VR};
    use dicom_object::{FileMetaTableBuilder, InMemDicomObject};

    use super::tags;
    use crate::field::Grid;

    /// Explicit VR Little Endian.
    pub const EXPLICIT_VR_LE: &str = "1.2.840.10008.1.2.1";
    /// CT Image Storage.
    const CT_IMAGE: &str = "1.2.840.10008.5.1.4.1.1.2";
    /// Enhanced CT Image Storage.
    const ENHANCED_CT_IMAGE: &str = "1.2.840.10008.5.1.4.1.1.2.1";
    const ROOT: &str = "1.2.826.0.1.3680043.10.1418";

    /// How a grid is written.
    #[derive(Clone, Debug)]
    pub struct WriteOptions {
        /// The Series Instance UID.
        pub series_uid: String,
        /// Stored value = (HU - intercept) / slope.
        pub slope: f64,
        /// See `slope`.
        pub intercept: f64,
        /// World position of the first sample of the first slice (mm).
        pub origin: [f64; 3],
        /// Transfer syntax UID.
        pub transfer_syntax: String,
    }

    impl Default for WriteOptions {
        fn default() -> WriteOptions {
            WriteOptions {
                series_uid: format!("{ROOT}.1"),
                slope: 2.0,
                intercept: -1024.0,
                origin: [-160.0, -160.0, -160.0],
                transfer_syntax: EXPLICIT_VR_LE.into(),
            }
        }
    }

    fn el(tag: Tag, vr: VR, v: impl Into<PrimitiveValue>) -> DataElement<InMemDicomObject> {
        DataElement::new(tag, vr, v.into())
    }

    fn ds(v: &[f64]) -> String {
        v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join("\\")
    }

    fn stored(grid: &Grid, z: usize, o: &WriteOptions) -> Vec<u16> {
        let [nx, ny, _] = grid.dims();
        (0..nx * ny)
            .map(|i| {
                let hu = f64::from(grid.values()[grid.index([i % nx, i / nx, z])]);
                let s = ((hu - o.intercept) / o.slope).round().clamp(-32768.0, 32767.0) as i16;
                s as u16
            })
            .collect()
    }

    fn common(grid: &Grid, o: &WriteOptions, sop_class: &str, sop_uid: &str) -> Vec<DataElement<InMemDicomObject>> {
        let [nx, ny, _] = grid.dims();
        let sp = grid.spacing();
        vec![
            el(Tag(0x0008, 0x0016), VR::UI, sop_class),
            el(Tag(0x0008, 0x0018), VR::UI, sop_uid),
            el(Tag(0x0008, 0x0060), VR::CS, "CT"),
            el(Tag(0x0010, 0x0010), VR::PN, "Octant^Phantom"),
            el(Tag(0x0010, 0x0020), VR::LO, "PHANTOM"),
            el(Tag(0x0020, 0x000D), VR::UI, format!("{ROOT}.0")),
            el(tags::SERIES_INSTANCE_UID, VR::UI, o.series_uid.as_str()),
            el(
                tags::SERIES_DESCRIPTION,
                VR::LO,
                "synthetic CT phantom (octree_sources::phantom)",
            ),
            el(tags::SAMPLES_PER_PIXEL, VR::US, PrimitiveValue::from(1u16)),
            el(Tag(0x0028, 0x0004), VR::CS, "MONOCHROME2"),
            el(tags::ROWS, VR::US, PrimitiveValue::from(ny as u16)),
            el(tags::COLUMNS, VR::US, PrimitiveValue::from(nx as u16)),
            el(Tag(0x0028, 0x0100), VR::US, PrimitiveValue::from(16u16)),
            el(Tag(0x0028, 0x0101), VR::US, PrimitiveValue::from(16u16)),
            el(Tag(0x0028, 0x0102), VR::US, PrimitiveValue::from(15u16)),
            el(Tag(0x0028, 0x0103), VR::US, PrimitiveValue::from(1u16)),
            el(Tag(0x0018, 0x0050), VR::DS, ds(&[sp[2]])),
            // Pixel Spacing: between rows (y), then between columns (x).
            el(tags::PIXEL_SPACING, VR::DS, ds(&[sp[1], sp[0]])),
        ]
    }

    fn pixel_data(words: Vec<u16>) -> DataElement<InMemDicomObject> {
        el(tags::PIXEL_DATA, VR::OW, PrimitiveValue::U16(words.into()))
    }

    fn save(obj: InMemDicomObject, o: &WriteOptions, path: &Path) -> std::io::Result<()> {
        let file = obj
            .with_meta(
                FileMetaTableBuilder::new()
                    .transfer_syntax(o.transfer_syntax.as_str())
                    .implementation_class_uid(format!("{ROOT}.99")),
            )
            .map_err(std::io::Error::other)?;
        // Beside the target, then renamed: never a half-written file.
        let tmp = path.with_extension("tmp");
        file.write_to_file(&tmp).map_err(std::io::Error::other)?;
        std::fs::rename(&tmp, path)
    }

    /// Write `grid` (x along rows, y down columns, z the slices) as a
    /// series of single-frame CT files `dir/IMG0001.dcm`, ... in an order
    /// (`order[k]` is the slice written to file `k + 1`) so that the reader
    /// must sort by position.
    ///
    /// # Errors
    /// What creating the files reports.
    pub fn write_series(grid: &Grid, dir: &Path, o: &WriteOptions, order: &[usize]) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let sp = grid.spacing();
        for (k, &z) in order.iter().enumerate() {
            let sop = format!("{}.{}", o.series_uid, z + 1);
            let mut els = common(grid, o, CT_IMAGE, &sop);
            let pos = [o.origin[0], o.origin[1], o.origin[2] + z as f64 * sp[2]];
            els.extend([
                el(Tag(0x0020, 0x0013), VR::IS, format!("{}", k + 1)),
                el(tags::IMAGE_POSITION, VR::DS, ds(&pos)),
                el(tags::IMAGE_ORIENTATION, VR::DS, ds(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0])),
                el(Tag(0x0028, 0x1052), VR::DS, ds(&[o.intercept])),
                el(Tag(0x0028, 0x1053), VR::DS, ds(&[o.slope])),
                pixel_data(stored(grid, z, o)),
            ]);
            save(
                InMemDicomObject::from_element_iter(els),
                o,
                &dir.join(format!("IMG{:04}.dcm", k + 1)),
            )?;
        }
        Ok(())
    }

    /// Write `grid` as one enhanced CT file whose frames (stored in `order`)
    /// are placed by per-frame Plane Position Sequences; orientation, pixel
    /// measures and the rescale are shared.
    ///
    /// # Errors
    /// What creating the file reports.
    pub fn write_enhanced(grid: &Grid, path: &Path, o: &WriteOptions, order: &[usize]) -> std::io::Result<()> {
        let sp = grid.spacing();
        let item = |els: Vec<DataElement<InMemDicomObject>>| InMemDicomObject::from_element_iter(els);
        let seq = |tag: Tag, obj: InMemDicomObject| DataElement::new(tag, VR::SQ, DataSetSequence::from(vec![obj]));
        let shared = item(vec![
            seq(
                tags::PLANE_ORIENTATION_SEQ,
                item(vec![el(
                    tags::IMAGE_ORIENTATION,
                    VR::DS,
                    ds(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
                )]),
            ),
            seq(
                tags::PIXEL_MEASURES_SEQ,
                item(vec![
                    el(tags::PIXEL_SPACING, VR::DS, ds(&[sp[1], sp[0]])),
                    el(Tag(0x0018, 0x0050), VR::DS, ds(&[sp[2]])),
                ]),
            ),
            seq(
                Tag(0x0028, 0x9145),
                item(vec![
                    el(Tag(0x0028, 0x1052), VR::DS, ds(&[o.intercept])),
                    el(Tag(0x0028, 0x1053), VR::DS, ds(&[o.slope])),
                    el(Tag(0x0028, 0x1054), VR::LO, "HU"),
                ]),
            ),
        ]);
        let per_frame: Vec<InMemDicomObject> = order
            .iter()
            .map(|&z| {
                let pos = [o.origin[0], o.origin[1], o.origin[2] + z as f64 * sp[2]];
                item(vec![seq(
                    tags::PLANE_POSITION_SEQ,
                    item(vec![el(tags::IMAGE_POSITION, VR::DS, ds(&pos))]),
                )])
            })
            .collect();
        let mut words = Vec::new();
        for &z in order {
            words.extend(stored(grid, z, o));
        }
        let mut els = common(grid, o, ENHANCED_CT_IMAGE, &format!("{}.1000", o.series_uid));
        els.extend([
            el(tags::NUMBER_OF_FRAMES, VR::IS, format!("{}", order.len())),
            DataElement::new(tags::SHARED_GROUPS, VR::SQ, DataSetSequence::from(vec![shared])),
            DataElement::new(tags::PER_FRAME_GROUPS, VR::SQ, DataSetSequence::from(per_frame)),
            pixel_data(words),
        ]);
        save(InMemDicomObject::from_element_iter(els), o, path)
    }
}

#[cfg(test)]
mod tests {
    use super::write::{WriteOptions, write_enhanced, write_series};
    use super::*;

    fn small_grid() -> Grid {
        crate::phantom::ct_phantom(12)
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("octant-dicom-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A shuffled slice order (file names must not decide).
    fn shuffled(n: usize) -> Vec<usize> {
        let mut o: Vec<usize> = (0..n).collect();
        o.reverse();
        o.swap(0, n / 2);
        o
    }

    fn assert_matches_grid(v: &Volume, g: &Grid, o: &WriteOptions) {
        assert_eq!(v.grid.dims(), g.dims());
        for a in 0..3 {
            assert!(
                (v.grid.spacing()[a] - g.spacing()[a]).abs() < 1e-9,
                "{:?}",
                v.grid.spacing()
            );
        }
        // Rescaled back to HU within the quantisation (slope / 2).
        for (a, b) in v.grid.values().iter().zip(g.values()) {
            assert!(
                (f64::from(*a) - f64::from(*b)).abs() <= o.slope / 2.0 + 1e-3,
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn series_folder_sorted_by_position_and_rescaled() {
        let g = small_grid();
        let d = tmp("series");
        let o = WriteOptions::default();
        write_series(&g, &d, &o, &shuffled(12)).unwrap();
        std::fs::write(d.join("README.txt"), "not dicom").unwrap();
        let v = read_dicom(&d, None).unwrap();
        assert_matches_grid(&v, &g, &o);
        // HU: air -1000 at a corner, bone somewhere.
        assert!(v.range.0 <= -999.0 && v.range.1 >= 300.0, "{:?}", v.range);
    }

    #[test]
    fn enhanced_file_placed_by_per_frame_groups() {
        let g = small_grid();
        let d = tmp("enhanced");
        let o = WriteOptions::default();
        let f = d.join("enhanced.dcm");
        write_enhanced(&g, &f, &o, &shuffled(12)).unwrap();
        let v = read_dicom(&f, None).unwrap();
        assert_matches_grid(&v, &g, &o);
    }

    #[test]
    fn bad_series_are_clear_errors() {
        let g = small_grid();
        let o = WriteOptions::default();
        let order: Vec<usize> = (0..12).collect();
        // One slice.
        let d = tmp("one");
        write_series(&g, &d, &o, &[3]).unwrap();
        let e = read_dicom(&d, None).unwrap_err();
        assert!(e.to_string().contains("one slice"), "{e}");
        let e = read_dicom(d.join("IMG0001.dcm"), None).unwrap_err();
        assert!(e.to_string().contains("one slice"), "{e}");
        // A series of these slices, read: its error.
        let series_error = |name: &str, slices: &[usize]| {
            let d = tmp(name);
            write_series(&g, &d, &o, slices).unwrap();
            read_dicom(&d, None).unwrap_err().to_string()
        };
        // Missing slice.
        let mut gap = order.clone();
        gap.remove(5);
        let e = series_error("gap", &gap);
        assert!(e.contains("missing"), "{e}");
        // Duplicated slice.
        let mut dup = order.clone();
        dup.push(4);
        let e = series_error("dup", &dup);
        assert!(e.contains("duplicated"), "{e}");
        // Mixed series: asks for `series`, and takes a named one.
        let d = tmp("mixed");
        write_series(&g, &d, &o, &order[..6]).unwrap();
        let o2 = WriteOptions {
            series_uid: "1.2.3.4".into(),
            ..WriteOptions::default()
        };
        std::fs::create_dir_all(d.join("x")).unwrap();
        write_series(&g, &d.join("x"), &o2, &order[6..]).unwrap();
        for f in std::fs::read_dir(d.join("x")).unwrap() {
            let f = f.unwrap().path();
            std::fs::rename(&f, d.join(format!("B{}", f.file_name().unwrap().to_string_lossy()))).unwrap();
        }
        let e = read_dicom(&d, None).unwrap_err();
        assert!(
            e.to_string().contains("2 series") && e.to_string().contains("1.2.3.4"),
            "{e}"
        );
        let v = read_dicom(&d, Some("1.2.3.4")).unwrap();
        assert_eq!(v.grid.dims()[2], 6);
        assert!(
            read_dicom(&d, Some("9.9"))
                .unwrap_err()
                .to_string()
                .contains("no series")
        );
        // Empty folder, garbage and truncated files.
        let d = tmp("garbage");
        assert!(matches!(read_dicom(&d, None).unwrap_err().kind(), ErrorKind::Empty(_)));
        let mut junk = vec![0u8; 128];
        junk.extend_from_slice(b"DICM");
        junk.extend((0..500u32).map(|i| (i * 37 % 256) as u8));
        std::fs::write(d.join("junk.dcm"), &junk).unwrap();
        let e = read_dicom(&d, None).unwrap_err();
        assert!(e.to_string().contains("junk.dcm"), "{e}");
        let d = tmp("trunc");
        write_series(&g, &d, &o, &order).unwrap();
        let f = d.join("IMG0004.dcm");
        let bytes = std::fs::read(&f).unwrap();
        for cut in [140, 400, bytes.len() - 100] {
            std::fs::write(&f, &bytes[..cut]).unwrap();
            let e = read_dicom(&d, None).unwrap_err();
            assert!(e.to_string().contains("IMG0004.dcm"), "cut {cut}: {e}");
        }
    }

    #[test]
    fn unsupported_transfer_syntax_is_named() {
        let g = small_grid();
        let d = tmp("jpeg2000");
        // A header that claims JPEG 2000 (the pixel data is native: the
        // check comes first and names the syntax).
        let o = WriteOptions {
            transfer_syntax: "1.2.840.10008.1.2.4.90".into(),
            ..WriteOptions::default()
        };
        write_series(&g, &d, &o, &[0, 1, 2]).unwrap();
        let e = read_dicom(&d, None).unwrap_err();
        assert!(e.to_string().contains("1.2.840.10008.1.2.4.90"), "{e}");
        assert!(
            matches!(e.kind(), ErrorKind::Unsupported(_) | ErrorKind::Format(_)),
            "{e}"
        );
    }
}
