//! The error type of `octree-sources`: every fault in an input file, named
//! with the file (and line or feature, where there is one).
//!
//! Not here: build errors (those are `octree_core::Error`).

use std::fmt;
use std::path::Path;

/// An error from reading or checking a source.
///
/// `source_name` is the file (or, for data made in memory, a short
/// description such as `"<grid>"`) that the error is about.
#[derive(Debug)]
pub struct Error {
    source_name: String,
    kind: ErrorKind,
}

/// What went wrong.
#[derive(Debug)]
#[non_exhaustive]
pub enum ErrorKind {
    /// Reading the file failed.
    Io(std::io::Error),
    /// The bytes are not in the expected format at all (wrong magic, wrong
    /// container, unreadable header).
    Format(String),
    /// The file ends before `what` is complete.
    Truncated {
        /// The part being read.
        what: String,
    },
    /// The format is right but this variant of it is not supported (a data
    /// type, a bit depth, a geometry type).
    Unsupported(String),
    /// A value on a line of a text file is malformed.
    Line {
        /// 1-based line number.
        line: usize,
        /// Why.
        reason: String,
    },
    /// A feature (polygon) of a vector file is malformed.
    Feature {
        /// 0-based index of the feature in the file.
        index: usize,
        /// Why.
        reason: String,
    },
    /// The file holds nothing to build (no atoms, no valid samples).
    Empty(String),
    /// The requested isovalue lies outside the data range, so the surface
    /// would be empty or everything.
    IsoOutOfRange {
        /// The isovalue asked for.
        iso: f64,
        /// Smallest valid sample.
        min: f64,
        /// Largest valid sample.
        max: f64,
    },
    /// A parameter given by the caller is out of range.
    Options(String),
}

impl Error {
    /// An error about `source_name`.
    pub fn new(source_name: impl Into<String>, kind: ErrorKind) -> Error {
        Error {
            source_name: source_name.into(),
            kind,
        }
    }

    /// An error about the file at `path`.
    pub fn file(path: &Path, kind: ErrorKind) -> Error {
        Error::new(path.display().to_string(), kind)
    }

    /// What went wrong.
    pub fn kind(&self) -> &ErrorKind {
        &self.kind
    }

    /// The file or description the error is about.
    pub fn source_name(&self) -> &str {
        &self.source_name
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.source_name;
        match &self.kind {
            ErrorKind::Io(e) => write!(f, "{s}: {e}"),
            ErrorKind::Format(m) => write!(f, "{s}: not a valid file: {m}"),
            ErrorKind::Truncated { what } => write!(f, "{s}: file is truncated in {what}"),
            ErrorKind::Unsupported(m) => write!(f, "{s}: unsupported: {m}"),
            ErrorKind::Line { line, reason } => write!(f, "{s}:{line}: {reason}"),
            ErrorKind::Feature { index, reason } => write!(f, "{s}: feature {index}: {reason}"),
            ErrorKind::Empty(m) => write!(f, "{s}: {m}"),
            ErrorKind::IsoOutOfRange { iso, min, max } => {
                write!(f, "{s}: isovalue {iso} lies outside the data range {min}..{max}")
            }
            ErrorKind::Options(m) => write!(f, "{s}: {m}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            ErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// Read a whole file, gunzipping it when it starts with the gzip magic.
///
/// # Errors
/// `ErrorKind::Io` naming the file, or `ErrorKind::Format` for a broken gzip
/// stream.
pub(crate) fn read_maybe_gz(path: &Path) -> Result<Vec<u8>, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    gunzip_if_needed(bytes).map_err(|m| Error::file(path, m))
}

/// At most `limit` bytes of a file, gunzipped as a stream when it starts
/// with the gzip magic: a small file that inflates to gigabytes costs at
/// most `limit` bytes of memory. The caller asks for one byte more than it
/// needs to tell a file that goes on.
///
/// # Errors
/// As [`read_maybe_gz`].
pub(crate) fn read_maybe_gz_at_most(path: &Path, limit: u64) -> Result<Vec<u8>, Error> {
    use std::io::{BufRead, Read};
    let file = std::fs::File::open(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    let mut file = std::io::BufReader::new(file);
    let head = file.fill_buf().map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    let gz = head.len() >= 2 && head[0] == 0x1f && head[1] == 0x8b;
    let mut out = Vec::new();
    if gz {
        flate2::bufread::MultiGzDecoder::new(file)
            .take(limit)
            .read_to_end(&mut out)
            .map_err(|e| Error::file(path, ErrorKind::Format(format!("broken gzip stream: {e}"))))?;
    } else {
        file.take(limit)
            .read_to_end(&mut out)
            .map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    }
    Ok(out)
}

/// `bytes`, gunzipped when they start with the gzip magic `1f 8b`.
pub(crate) fn gunzip_if_needed(bytes: Vec<u8>) -> Result<Vec<u8>, ErrorKind> {
    if bytes.len() >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b {
        use std::io::Read;
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut out)
            .map_err(|e| ErrorKind::Format(format!("broken gzip stream: {e}")))?;
        Ok(out)
    } else {
        Ok(bytes)
    }
}
