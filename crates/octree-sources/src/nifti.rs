//! Volumes from NIfTI-1 files (`.nii`, and `.nii.gz` through `flate2`; the
//! header is read here, field by field) and from raw files whose layout the caller gives.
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

use crate::error::{Error, ErrorKind, read_maybe_gz_at_most};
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
/// the layout needs, `ErrorKind::Format` when it is longer (a wrong `dims`
/// or element type would otherwise read as a plausible, wrong volume);
/// `ErrorKind::Options` for a bad layout; each names the file.
pub fn read_raw(path: impl AsRef<Path>, layout: &RawLayout) -> Result<Volume, Error> {
    let path = path.as_ref();
    // Never more than the layout needs and one byte to tell a longer file.
    let need = layout
        .dims
        .iter()
        .try_fold(layout.element.size() as u64, |a, &d| a.checked_mul(d as u64))
        .and_then(|b| b.checked_add(layout.header_bytes as u64))
        .unwrap_or(u64::MAX);
    let bytes = read_maybe_gz_at_most(path, need.saturating_add(1))?;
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
    if bytes.len() > need {
        return Err(Error::new(
            source_name,
            ErrorKind::Format(format!(
                "raw volume longer than its layout: {:?} x {:?} after {} header bytes is {need} bytes, the file has more",
                layout.dims, layout.element, layout.header_bytes,
            )),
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
/// The header is read first; the rest of the file (decompressed as a
/// stream) is then read only up to the length the header justifies
/// (`vox_offset` plus the declared samples) and one byte more, so a small
/// `.nii.gz` that inflates to gigabytes costs no more than its header
/// claims, and a file longer than its header says is refused.
///
/// # Errors
/// `ErrorKind::Io`; `ErrorKind::Truncated` for a file that ends inside the
/// header or the voxel data; `ErrorKind::Format` for a header that is not
/// NIfTI-1, or a field that cannot be right (each named: `dim`, `pixdim`,
/// `vox_offset`, `scl_slope`, `scl_inter`, `bitpix`), or bytes after the
/// voxel data; `ErrorKind::Unsupported` for a data type other than
/// integers and floats, or more than one volume; each names the file.
pub fn read_nifti(path: impl AsRef<Path>) -> Result<Volume, Error> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    let mut file = std::io::BufReader::new(file);
    let gz = {
        use std::io::BufRead;
        let head = file.fill_buf().map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
        head.len() >= 2 && head[0] == 0x1f && head[1] == 0x8b
    };
    let mut reader: Box<dyn Read> = if gz {
        Box::new(flate2::bufread::MultiGzDecoder::new(file))
    } else {
        Box::new(file)
    };
    let read_err = |e: std::io::Error| {
        Error::file(
            path,
            if gz {
                ErrorKind::Format(format!("broken gzip stream: {e}"))
            } else {
                ErrorKind::Io(e)
            },
        )
    };
    let mut bytes = Vec::with_capacity(HEADER_LEN);
    reader
        .by_ref()
        .take(HEADER_LEN as u64)
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    let h = Header::parse(&bytes, &name)?;
    let need = h.data_end(&name)?;
    // At most the bytes the header justifies, and one more to tell a file
    // that goes on.
    let more = (need + 1).saturating_sub(bytes.len() as u64);
    bytes.try_reserve_exact(more as usize).map_err(|_| {
        Error::file(
            path,
            ErrorKind::Options(format!("cannot allocate the {need} bytes the header declares")),
        )
    })?;
    reader.take(more).read_to_end(&mut bytes).map_err(read_err)?;
    decode_nifti(&bytes, &name)
}

/// Bytes of a NIfTI-1 header with its extender flag.
const HEADER_LEN: usize = 352;

/// The fields of a NIfTI-1 header this reader uses, in native values.
#[derive(Clone, Copy, Debug)]
struct Header {
    little: bool,
    dim: [i16; 8],
    datatype: i16,
    bitpix: i16,
    pixdim: [f32; 8],
    vox_offset: f32,
    scl_slope: f32,
    scl_inter: f32,
}

impl Header {
    /// Parse and check the header at the start of `b` (at least 348 bytes).
    fn parse(b: &[u8], name: &str) -> Result<Header, Error> {
        let err = |k: ErrorKind| Error::new(name, k);
        if b.len() < 348 {
            return Err(err(ErrorKind::Truncated {
                what: format!("the header: {} of 348 bytes", b.len()),
            }));
        }
        if &b[344..347] != b"n+1" {
            return Err(err(ErrorKind::Format(format!(
                "magic {:?} at byte 344 is not \"n+1\" (a NIfTI-1 single file)",
                String::from_utf8_lossy(&b[344..348])
            ))));
        }
        let sizeof_hdr = [b[0], b[1], b[2], b[3]];
        let little = match (i32::from_le_bytes(sizeof_hdr), i32::from_be_bytes(sizeof_hdr)) {
            (348, _) => true,
            (_, 348) => false,
            (v, _) => {
                return Err(err(ErrorKind::Format(format!(
                    "sizeof_hdr = {v} at byte 0; NIfTI-1 has 348 (either byte order)"
                ))));
            }
        };
        let i16_at = |o: usize| {
            let x = [b[o], b[o + 1]];
            if little {
                i16::from_le_bytes(x)
            } else {
                i16::from_be_bytes(x)
            }
        };
        let f32_at = |o: usize| {
            let x = [b[o], b[o + 1], b[o + 2], b[o + 3]];
            if little {
                f32::from_le_bytes(x)
            } else {
                f32::from_be_bytes(x)
            }
        };
        let h = Header {
            little,
            dim: std::array::from_fn(|i| i16_at(40 + 2 * i)),
            datatype: i16_at(70),
            bitpix: i16_at(72),
            pixdim: std::array::from_fn(|i| f32_at(76 + 4 * i)),
            vox_offset: f32_at(108),
            scl_slope: f32_at(112),
            scl_inter: f32_at(116),
        };
        h.check(name)?;
        Ok(h)
    }

    fn check(&self, name: &str) -> Result<(), Error> {
        let fmt = |m: String| Err(Error::new(name, ErrorKind::Format(m)));
        let n_dims = self.dim[0];
        if !(1..=7).contains(&n_dims) {
            return fmt(format!("dim[0] = {n_dims}: the number of dimensions must be 1..=7"));
        }
        for i in 1..=n_dims as usize {
            if self.dim[i] < 1 {
                return fmt(format!("dim[{i}] = {}: a dimension must be at least 1", self.dim[i]));
            }
        }
        if let Some(i) = (4..=n_dims as usize).find(|&i| self.dim[i] > 1) {
            return Err(Error::new(
                name,
                ErrorKind::Unsupported(format!(
                    "dim[{i}] = {} (dim = {:?}): only single 3D volumes are read",
                    self.dim[i],
                    &self.dim[..=n_dims as usize]
                )),
            ));
        }
        for i in 1..=3 {
            let p = self.pixdim[i];
            if !(p.is_finite() && p != 0.0) {
                return fmt(format!(
                    "pixdim[{i}] = {p}: a voxel spacing must be finite and non-zero"
                ));
            }
        }
        let size = self.element_size(name)?;
        if self.bitpix as usize != 8 * size {
            return fmt(format!(
                "bitpix = {} where datatype {} has {} bits",
                self.bitpix,
                self.datatype,
                8 * size
            ));
        }
        let v = self.vox_offset;
        if !(v.is_finite() && v >= HEADER_LEN as f32 && v.fract() == 0.0 && v <= 1e15) {
            return fmt(format!(
                "vox_offset = {v}: the voxel data must start at a whole byte offset of at least {HEADER_LEN}"
            ));
        }
        // scl_slope 0 means "no scaling" (NIfTI-1); any other slope and its
        // intercept must be usable numbers.
        if !self.scl_slope.is_finite() {
            return fmt(format!("scl_slope = {}: must be finite", self.scl_slope));
        }
        if self.scl_slope != 0.0 && !self.scl_inter.is_finite() {
            return fmt(format!("scl_inter = {}: must be finite", self.scl_inter));
        }
        Ok(())
    }

    /// Samples along x, y, z (dimensions past `dim[0]` are 1).
    fn dims(&self) -> [usize; 3] {
        std::array::from_fn(|i| {
            if i < self.dim[0] as usize {
                self.dim[i + 1] as usize
            } else {
                1
            }
        })
    }

    fn element_size(&self, name: &str) -> Result<usize, Error> {
        Ok(match self.datatype {
            2 | 256 => 1,
            4 | 512 => 2,
            8 | 16 | 768 => 4,
            64 => 8,
            t => {
                return Err(Error::new(
                    name,
                    ErrorKind::Unsupported(format!(
                        "NIfTI datatype {t}; only integers (2, 4, 8, 256, 512, 768) and floats (16, 64) are read"
                    )),
                ));
            }
        })
    }

    /// The byte just past the voxel data: `vox_offset` plus the declared
    /// samples times their size.
    fn data_end(&self, name: &str) -> Result<u64, Error> {
        let n: u64 = self.dims().iter().map(|&d| d as u64).product();
        Ok(self.vox_offset as u64 + n * self.element_size(name)? as u64)
    }
}

/// Decode the bytes of a NIfTI-1 single file; `source_name` names them in
/// errors.
///
/// # Errors
/// As [`read_nifti`].
pub fn decode_nifti(bytes: &[u8], source_name: &str) -> Result<Volume, Error> {
    let err = |k: ErrorKind| Error::new(source_name, k);
    let h = Header::parse(bytes, source_name)?;
    let dims = h.dims();
    let spacing = [1, 2, 3].map(|i| h.pixdim[i].abs() as f64);
    let start = h.vox_offset as u64;
    let end = h.data_end(source_name)?;
    let len = bytes.len() as u64;
    if end > len {
        return Err(err(ErrorKind::Truncated {
            what: format!("voxel data: {dims:?} samples from vox_offset {start} end at byte {end}, the file has {len}"),
        }));
    }
    if end < len {
        return Err(err(ErrorKind::Format(format!(
            "{} bytes after the voxel data ({dims:?} samples from vox_offset {start} end at byte {end})",
            len - end
        ))));
    }
    let raw = &bytes[start as usize..end as usize];
    let n = dims.iter().product::<usize>();
    let mut values: Vec<f32> = Vec::new();
    values
        .try_reserve_exact(n)
        .map_err(|_| err(ErrorKind::Options(format!("cannot allocate {n} samples"))))?;
    let little = h.little;
    let size = h.element_size(source_name)?;
    let convert: fn([u8; 8]) -> f64 = match h.datatype {
        2 => |b| b[0] as f64,
        256 => |b| b[0] as i8 as f64,
        4 => |b| i16::from_le_bytes([b[0], b[1]]) as f64,
        512 => |b| u16::from_le_bytes([b[0], b[1]]) as f64,
        8 => |b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        768 => |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        16 => |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        _ => f64::from_le_bytes,
    };
    values.extend(raw.chunks_exact(size).map(|c| {
        let mut b = [0u8; 8];
        b[..size].copy_from_slice(c);
        if !little {
            b[..size].reverse();
        }
        convert(b) as f32
    }));
    let element = match h.datatype {
        2 => "uint8",
        256 => "int8",
        4 => "int16",
        512 => "uint16",
        8 => "int32",
        768 => "uint32",
        16 => "float32",
        _ => "float64",
    };
    let (slope, inter) = (h.scl_slope, h.scl_inter);
    if slope != 0.0 && (slope != 1.0 || inter != 0.0) {
        for v in &mut values {
            *v = *v * slope + inter;
        }
    }
    let grid = Grid::new(dims, [0.0; 3], spacing, values, source_name)?;
    let range = grid.range();
    Ok(Volume { grid, element, range })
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

    /// A 4^3 uint8 volume whose header fields `edit` changes.
    fn edited(edit: impl Fn(&mut Vec<u8>)) -> Vec<u8> {
        let data: Vec<u8> = (0..64).collect();
        let mut b = encode_nifti([4, 4, 4], [1.0; 3], &NiftiData::U8(&data));
        edit(&mut b);
        b
    }

    fn put_f32(b: &mut [u8], at: usize, v: f32) {
        b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    }

    fn format_error(b: &[u8]) -> String {
        let e = decode_nifti(b, "h.nii").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Format(_)), "{e}");
        assert!(e.to_string().starts_with("h.nii: "), "{e}");
        e.to_string()
    }

    #[test]
    fn wrong_data_vox_offset_is_honoured_and_checked() {
        // 16 bytes of an extension between the header and the data.
        let b = edited(|b| {
            put_f32(b, 108, 368.0);
            b[348] = 1;
            let ext: Vec<u8> = [16i32.to_le_bytes(), 0i32.to_le_bytes(), [0xEE; 4], [0xEE; 4]].concat();
            b.splice(352..352, ext);
        });
        let v = decode_nifti(&b, "h.nii").unwrap();
        assert_eq!(v.grid.values()[0], 0.0);
        assert_eq!(v.grid.values()[63], 63.0);
        assert_eq!(v.range, (0.0, 63.0));
        // Past the end of the file, inside the header, not a whole byte.
        let e = decode_nifti(&edited(|b| put_f32(b, 108, 1e6)), "h.nii").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Truncated { .. }), "{e}");
        assert!(e.to_string().contains("vox_offset 1000000"), "{e}");
        for v in [0.0, 100.0, 352.5, f32::NAN, f32::INFINITY, -400.0] {
            let m = format_error(&edited(|b| put_f32(b, 108, v)));
            assert!(m.contains("vox_offset = "), "{m}");
        }
    }

    #[test]
    fn wrong_data_pixdim_scl_and_dim_are_rejected_by_name() {
        for i in 1..=3 {
            for v in [0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let m = format_error(&edited(|b| put_f32(b, 76 + 4 * i, v)));
                assert!(m.contains(&format!("pixdim[{i}] = ")), "{m}");
            }
        }
        for v in [f32::NAN, f32::INFINITY] {
            let m = format_error(&edited(|b| put_f32(b, 112, v)));
            assert!(m.contains("scl_slope = "), "{m}");
            let m = format_error(&edited(|b| put_f32(b, 116, v)));
            assert!(m.contains("scl_inter = "), "{m}");
        }
        // A slope of 0 means no scaling, whatever the intercept.
        let no_scaling = edited(|b| {
            put_f32(b, 112, 0.0);
            put_f32(b, 116, f32::NAN);
        });
        let v = decode_nifti(&no_scaling, "h.nii").unwrap();
        assert_eq!(v.range, (0.0, 63.0));
        // A slope is applied.
        let v = decode_nifti(&edited(|b| put_f32(b, 112, 2.0)), "h.nii").unwrap();
        assert_eq!(v.range, (0.0, 126.0));
        // dim errors quote the field and its own value.
        let m = format_error(&edited(|b| b[42..44].copy_from_slice(&(-5i16).to_le_bytes())));
        assert!(m.contains("dim[1] = -5"), "{m}");
        let m = format_error(&edited(|b| b[40..42].copy_from_slice(&9i16.to_le_bytes())));
        assert!(m.contains("dim[0] = 9"), "{m}");
        let m = format_error(&edited(|b| b[72..74].copy_from_slice(&16i16.to_le_bytes())));
        assert!(m.contains("bitpix = 16"), "{m}");
    }

    #[test]
    fn wrong_data_volumes_longer_than_their_dims_are_rejected() {
        let m = format_error(&edited(|b| b.push(0)));
        assert!(m.contains("1 bytes after the voxel data"), "{m}");
        let layout = RawLayout {
            dims: [2, 2, 2],
            element: ElementType::U8,
            byte_order: ByteOrder::Little,
            spacing: [1.0; 3],
            header_bytes: 0,
        };
        assert!(decode_raw(&[1; 8], &layout, "v.raw").is_ok());
        let e = decode_raw(&[1; 9], &layout, "v.raw").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Format(_)), "{e}");
        assert!(e.to_string().contains("longer than its layout"), "{e}");
    }

    #[test]
    fn abort_gzip_bomb_is_read_only_as_far_as_the_header_justifies() {
        let dir = std::env::temp_dir().join(format!("octant-nifti-bomb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A 4^3 header followed by 256 MiB of zeros, gzipped (about 250 KB):
        // refused after reading 64 bytes past the header and one more.
        let mut big = edited(|_| {});
        big.resize(big.len() + (256 << 20), 0);
        let p = dir.join("bomb.nii.gz");
        let mut enc = flate2::write::GzEncoder::new(std::fs::File::create(&p).unwrap(), flate2::Compression::fast());
        std::io::Write::write_all(&mut enc, &big).unwrap();
        enc.finish().unwrap();
        drop(big);
        let t0 = std::time::Instant::now();
        let e = read_nifti(&p).unwrap_err();
        assert!(e.to_string().contains("bytes after the voxel data"), "{e}");
        assert!(t0.elapsed().as_millis() < 500, "{:?}", t0.elapsed());
        // A header declaring 1024^3 samples over 1000 bytes of data.
        let mut h = edited(|b| {
            for i in 1..=3 {
                b[40 + 2 * i..42 + 2 * i].copy_from_slice(&1024i16.to_le_bytes());
            }
        });
        h.resize(1352, 7);
        std::fs::write(&p, gzip(&h)).unwrap();
        let e = read_nifti(&p).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Truncated { .. }), "{e}");
        assert!(
            e.to_string().contains("end at byte 1073742176, the file has 1352"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
