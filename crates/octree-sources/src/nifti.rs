//! Volumes from NIfTI-1 files (`.nii`, `.nii.gz`, through the `nifti` crate)
//! and from raw files whose layout the caller gives.
//!
//! Both give a [`Grid`] of `f32` samples, x fastest, at the origin with the
//! voxel spacing as grid spacing (NIfTI: `pixdim[1..=3]`, `scl_slope` and
//! `scl_inter` applied when the slope is not 0). The qform/sform orientation
//! is not applied: index axes are world axes, which is what a viewer of one
//! volume needs.
//!
//! Not here: isosurfaces (see `field`), DICOM, multi-volume (4D) series.

use std::io::Read;
use std::path::Path;

use ::nifti::{InMemNiftiObject, NiftiError, NiftiObject, NiftiType, NiftiVolume};

use crate::error::{Error, ErrorKind, read_maybe_gz};
use crate::field::Grid;

/// Element type of a raw volume.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementType {
    /// Unsigned 8-bit.
    U8,
    /// Signed 16-bit.
    I16,
    /// Unsigned 16-bit.
    U16,
    /// 32-bit IEEE float.
    F32,
}

impl ElementType {
    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            ElementType::U8 => 1,
            ElementType::I16 | ElementType::U16 => 2,
            ElementType::F32 => 4,
        }
    }
}

/// Byte order of multi-byte elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ByteOrder {
    /// Least significant byte first.
    Little,
    /// Most significant byte first.
    Big,
}

/// The layout of a raw volume file: `dims[0] * dims[1] * dims[2]` elements,
/// x fastest, after `header_bytes` bytes that are skipped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawLayout {
    /// Samples per axis.
    pub dims: [usize; 3],
    /// Element type.
    pub element: ElementType,
    /// Byte order.
    pub byte_order: ByteOrder,
    /// World distance between samples, per axis.
    pub spacing: [f64; 3],
    /// Bytes to skip at the start of the file.
    pub header_bytes: usize,
}

/// A volume read from a file, with what its header said.
#[derive(Clone, Debug)]
pub struct Volume {
    /// The samples.
    pub grid: Grid,
    /// The element type as stored (`"uint8"`, `"int16"`, ...).
    pub element: &'static str,
    /// Smallest and largest sample after scaling.
    pub range: (f32, f32),
}

/// Read a raw volume (gzipped when it starts with the gzip magic).
///
/// # Errors
/// `ErrorKind::Io`; `ErrorKind::Truncated` when the file is shorter than
/// the layout needs; `ErrorKind::Options` for a bad layout; each names the
/// file.
pub fn read_raw(path: impl AsRef<Path>, layout: &RawLayout) -> Result<Volume, Error> {
    let path = path.as_ref();
    let bytes = read_maybe_gz(path)?;
    decode_raw(&bytes, layout, &path.display().to_string())
}

/// Decode raw volume bytes; `source_name` names them in errors.
///
/// # Errors
/// As [`read_raw`].
pub fn decode_raw(bytes: &[u8], layout: &RawLayout, source_name: &str) -> Result<Volume, Error> {
    let n = layout
        .dims
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| {
            Error::new(
                source_name,
                ErrorKind::Options(format!("dimensions {:?} overflow", layout.dims)),
            )
        })?;
    let need = n
        .checked_mul(layout.element.size())
        .and_then(|b| b.checked_add(layout.header_bytes))
        .ok_or_else(|| Error::new(source_name, ErrorKind::Options("volume size overflows".into())))?;
    if bytes.len() < need {
        return Err(Error::new(
            source_name,
            ErrorKind::Truncated {
                what: format!(
                    "voxel data: {:?} x {:?} needs {need} bytes, the file has {}",
                    layout.dims,
                    layout.element,
                    bytes.len()
                ),
            },
        ));
    }
    let data = &bytes[layout.header_bytes..need];
    let values = decode(data, layout.element, layout.byte_order);
    let grid = Grid::new(layout.dims, [0.0; 3], layout.spacing, values, source_name)?;
    let range = grid.range();
    let element = match layout.element {
        ElementType::U8 => "uint8",
        ElementType::I16 => "int16",
        ElementType::U16 => "uint16",
        ElementType::F32 => "float32",
    };
    Ok(Volume { grid, element, range })
}

fn decode(data: &[u8], element: ElementType, order: ByteOrder) -> Vec<f32> {
    let size = element.size();
    data.chunks_exact(size)
        .map(|c| {
            let mut b = [0u8; 4];
            b[..size].copy_from_slice(c);
            if order == ByteOrder::Big {
                b[..size].reverse();
            }
            match element {
                ElementType::U8 => b[0] as f32,
                ElementType::I16 => i16::from_le_bytes([b[0], b[1]]) as f32,
                ElementType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32,
                ElementType::F32 => f32::from_le_bytes(b),
            }
        })
        .collect()
}

/// Read a NIfTI-1 single file, plain or gzipped (detected by the magic, not
/// the name).
///
/// # Errors
/// `ErrorKind::Io`; `ErrorKind::Truncated` for a file that ends inside the
/// header or the voxel data; `ErrorKind::Format` for a header that is not
/// NIfTI-1; `ErrorKind::Unsupported` for a data type other than integers and
/// floats, or more than one volume; each names the file.
pub fn read_nifti(path: impl AsRef<Path>) -> Result<Volume, Error> {
    let path = path.as_ref();
    let bytes = read_maybe_gz(path)?;
    decode_nifti(&bytes, &path.display().to_string())
}

/// Decode the bytes of a NIfTI-1 single file; `source_name` names them in
/// errors.
///
/// # Errors
/// As [`read_nifti`].
pub fn decode_nifti(bytes: &[u8], source_name: &str) -> Result<Volume, Error> {
    let err = |k: ErrorKind| Error::new(source_name, k);
    if bytes.len() < 348 {
        return Err(err(ErrorKind::Truncated {
            what: format!("the header: {} of 348 bytes", bytes.len()),
        }));
    }
    if &bytes[344..347] != b"n+1" {
        return Err(err(ErrorKind::Format(format!(
            "magic {:?} at byte 344 is not \"n+1\" (a NIfTI-1 single file)",
            String::from_utf8_lossy(&bytes[344..348])
        ))));
    }
    let obj = InMemNiftiObject::from_reader(bytes).map_err(|e| err(nifti_kind(e)))?;
    let h = obj.header();
    let dim = h.dim().map_err(|e| err(nifti_kind(e)))?;
    if dim.len() < 3 || dim.iter().skip(3).any(|&d| d > 1) {
        return Err(err(ErrorKind::Unsupported(format!(
            "dimensions {dim:?}: only single 3D volumes are read"
        ))));
    }
    let dims = [dim[0] as usize, dim[1] as usize, dim[2] as usize];
    let spacing = [1, 2, 3].map(|i| {
        let s = h.pixdim[i].abs() as f64;
        if s.is_finite() && s > 0.0 { s } else { 1.0 }
    });
    let (slope, inter) = (h.scl_slope, h.scl_inter);
    let endianness = h.endianness;
    let vol = obj.volume();
    let datatype = vol.data_type();
    let raw = vol.raw_data();
    let little = endianness == ::nifti::Endianness::Little;
    let (element, values): (&'static str, Vec<f32>) = {
        let grab = |size: usize, f: &dyn Fn([u8; 8]) -> f64| -> Vec<f32> {
            raw.chunks_exact(size)
                .map(|c| {
                    let mut b = [0u8; 8];
                    b[..size].copy_from_slice(c);
                    if !little {
                        b[..size].reverse();
                    }
                    f(b) as f32
                })
                .collect()
        };
        match datatype {
            NiftiType::Uint8 => ("uint8", grab(1, &|b| b[0] as f64)),
            NiftiType::Int8 => ("int8", grab(1, &|b| b[0] as i8 as f64)),
            NiftiType::Int16 => ("int16", grab(2, &|b| i16::from_le_bytes([b[0], b[1]]) as f64)),
            NiftiType::Uint16 => ("uint16", grab(2, &|b| u16::from_le_bytes([b[0], b[1]]) as f64)),
            NiftiType::Int32 => (
                "int32",
                grab(4, &|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            ),
            NiftiType::Uint32 => (
                "uint32",
                grab(4, &|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            ),
            NiftiType::Float32 => (
                "float32",
                grab(4, &|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            ),
            NiftiType::Float64 => ("float64", grab(8, &|b| f64::from_le_bytes(b))),
            other => return Err(err(ErrorKind::Unsupported(format!("NIfTI data type {other:?}")))),
        }
    };
    let n: usize = dims.iter().product();
    if values.len() < n {
        return Err(err(ErrorKind::Truncated {
            what: format!("voxel data: {} of {n} voxels", values.len()),
        }));
    }
    let mut values = values;
    values.truncate(n);
    if slope != 0.0 && slope.is_finite() && inter.is_finite() && (slope != 1.0 || inter != 0.0) {
        for v in &mut values {
            *v = *v * slope + inter;
        }
    }
    let grid = Grid::new(dims, [0.0; 3], spacing, values, source_name)?;
    let range = grid.range();
    Ok(Volume { grid, element, range })
}

/// Our error kind for an error of the `nifti` crate.
fn nifti_kind(e: NiftiError) -> ErrorKind {
    match e {
        NiftiError::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => ErrorKind::Truncated {
            what: "the header, extensions or voxel data".into(),
        },
        NiftiError::Io(io) => ErrorKind::Io(io),
        NiftiError::UnsupportedDataType(t) => ErrorKind::Unsupported(format!("NIfTI data type {t:?}")),
        NiftiError::IncompatibleLength(got, want) => ErrorKind::Truncated {
            what: format!("voxel data: {got} bytes for {want} voxels"),
        },
        other => ErrorKind::Format(other.to_string()),
    }
}

/// Write a NIfTI-1 single file (`.nii`, little-endian, no extensions) of a
/// `uint8` or `float32` volume: a helper for tests and conversion tools.
pub fn encode_nifti(dims: [u16; 3], spacing: [f32; 3], data: &NiftiData<'_>) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    let dim: [i16; 8] = [3, dims[0] as i16, dims[1] as i16, dims[2] as i16, 1, 1, 1, 1];
    for (i, d) in dim.iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    let (code, bitpix): (i16, i16) = match data {
        NiftiData::U8(_) => (2, 8),
        NiftiData::F32(_) => (16, 32),
    };
    h[70..72].copy_from_slice(&code.to_le_bytes());
    h[72..74].copy_from_slice(&bitpix.to_le_bytes());
    let pixdim = [1.0f32, spacing[0], spacing[1], spacing[2], 1.0, 1.0, 1.0, 1.0];
    for (i, p) in pixdim.iter().enumerate() {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&p.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352.0f32.to_le_bytes());
    h[112..116].copy_from_slice(&1.0f32.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    match data {
        NiftiData::U8(v) => h.extend_from_slice(v),
        NiftiData::F32(v) => v.iter().for_each(|x| h.extend_from_slice(&x.to_le_bytes())),
    }
    h
}

/// Voxels for [`encode_nifti`].
#[derive(Clone, Copy, Debug)]
pub enum NiftiData<'a> {
    /// `uint8` voxels.
    U8(&'a [u8]),
    /// `float32` voxels.
    F32(&'a [f32]),
}

/// Gzip `bytes` (for `.nii.gz` test files).
pub fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = flate2::read::GzEncoder::new(bytes, flate2::Compression::default());
    let mut out = Vec::new();
    enc.read_to_end(&mut out).expect("gzip into memory cannot fail");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{IsoOptions, Isosurface};

    fn cube_u8(n: usize) -> Vec<u8> {
        let mut v = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let inside = [x, y, z].iter().all(|&c| c >= 2 && c < n - 2);
                    v.push(if inside { 200 } else { 10 });
                }
            }
        }
        v
    }

    #[test]
    fn nifti_round_trip_plain_and_gz() {
        let data = cube_u8(8);
        let bytes = encode_nifti([8, 8, 8], [1.0, 2.0, 0.5], &NiftiData::U8(&data));
        for b in [bytes.clone(), gzip(&bytes)] {
            let b = crate::error::gunzip_if_needed(b).unwrap();
            let v = decode_nifti(&b, "cube.nii").unwrap();
            assert_eq!(v.element, "uint8");
            assert_eq!(v.range, (10.0, 200.0));
            assert_eq!(v.grid.dims(), [8, 8, 8]);
            assert_eq!(v.grid.spacing(), [1.0, 2.0, 0.5]);
            assert_eq!(v.grid.values()[v.grid.index([3, 3, 3])], 200.0);
        }
        let f: Vec<f32> = data.iter().map(|&b| b as f32 * 0.5).collect();
        let v = decode_nifti(&encode_nifti([8, 8, 8], [1.0; 3], &NiftiData::F32(&f)), "cube.nii").unwrap();
        assert_eq!(v.range, (5.0, 100.0));
    }

    #[test]
    fn truncated_and_wrong_nifti_name_the_file() {
        let data = cube_u8(8);
        let bytes = encode_nifti([8, 8, 8], [1.0; 3], &NiftiData::U8(&data));
        let e = decode_nifti(&bytes[..bytes.len() - 100], "head.nii").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Truncated { .. }), "{e}");
        assert!(e.to_string().starts_with("head.nii: file is truncated"), "{e}");
        let e = decode_nifti(&bytes[..200], "head.nii").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Truncated { .. }), "{e}");
        let mut wrong = bytes.clone();
        wrong[344..348].copy_from_slice(b"ni1\0");
        let e = decode_nifti(&wrong, "head.nii").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Format(_)), "{e}");
        // Data type 128 (RGB24) is valid NIfTI but not a scalar field.
        let mut rgb = bytes.clone();
        rgb[70..72].copy_from_slice(&128i16.to_le_bytes());
        rgb[72..74].copy_from_slice(&24i16.to_le_bytes());
        rgb.extend(vec![0u8; 2 * 512]);
        let e = decode_nifti(&rgb, "head.nii").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Unsupported(_)), "{e}");
        assert!(e.to_string().contains("head.nii"));
    }

    #[test]
    fn raw_volumes_decode_each_type_and_order() {
        let layout = |element, byte_order| RawLayout {
            dims: [2, 2, 2],
            element,
            byte_order,
            spacing: [1.0; 3],
            header_bytes: 3,
        };
        let vals: Vec<i16> = vec![-300, -1, 0, 1, 2, 3, 1000, 2000];
        let mut be = vec![9u8; 3];
        vals.iter().for_each(|v| be.extend_from_slice(&v.to_be_bytes()));
        let v = decode_raw(&be, &layout(ElementType::I16, ByteOrder::Big), "ct.raw").unwrap();
        assert_eq!(v.range, (-300.0, 2000.0));
        let mut le = vec![0u8; 3];
        [1.5f32, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
            .iter()
            .for_each(|v| le.extend_from_slice(&v.to_le_bytes()));
        let v = decode_raw(&le, &layout(ElementType::F32, ByteOrder::Little), "f.raw").unwrap();
        assert_eq!(v.grid.values()[0], 1.5);
        let u: Vec<u8> = vec![0, 0, 0, 0, 1, 2, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 255];
        let v = decode_raw(&u, &layout(ElementType::U16, ByteOrder::Little), "u.raw").unwrap();
        assert_eq!(v.grid.values()[1], 258.0);
        let e = decode_raw(&u[..10], &layout(ElementType::U16, ByteOrder::Little), "u.raw").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Truncated { .. }));
        assert!(e.to_string().starts_with("u.raw:"));
    }

    #[test]
    fn nifti_isosurface_is_conservative() {
        let data = cube_u8(8);
        let v = decode_nifti(&encode_nifti([8, 8, 8], [1.0; 3], &NiftiData::U8(&data)), "cube.nii").unwrap();
        let s = Isosurface::new(&v.grid, &IsoOptions::above(100.0), "cube.nii").unwrap();
        crate::testing::check_conservative(&s, |p| s.contains(p), 4, 3);
        let e = Isosurface::new(&v.grid, &IsoOptions::above(255.0), "cube.nii").unwrap_err();
        assert!(e.to_string().contains("cube.nii"));
    }
}
