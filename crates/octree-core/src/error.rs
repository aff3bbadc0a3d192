//! The error type of `octree-core`.

use std::fmt;
use std::path::{Path, PathBuf};

/// An error from building, validating, reading or writing a tree.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
    /// The file being read or written, when there was one.
    path: Option<PathBuf>,
}

/// What went wrong.
#[derive(Debug)]
#[non_exhaustive]
pub enum ErrorKind {
    /// A tree or channel breaks an invariant (the message names which).
    Invalid(String),
    /// Build options are out of range (the message names the option).
    Options(String),
    /// The bytes are not an `.oct` file: wrong magic.
    NotOct,
    /// The file's format version is not one this build reads.
    Version(u32),
    /// The bytes end before `what` is complete.
    Truncated {
        /// The part being read.
        what: String,
    },
    /// A section's checksum does not match: the file is corrupt.
    Checksum {
        /// The section's name.
        section: String,
    },
    /// A field holds a value that cannot be right.
    Corrupt {
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
    /// Reading or writing a file failed.
    Io(std::io::Error),
}

impl Error {
    pub(crate) fn new(kind: ErrorKind) -> Error {
        Error { kind, path: None }
    }

    /// The same error, naming the file it came from.
    pub(crate) fn with_path(mut self, path: &Path) -> Error {
        self.path = Some(path.to_path_buf());
        self
    }

    /// A corrupt-field error.
    pub(crate) fn corrupt(field: impl Into<String>, reason: impl Into<String>) -> Error {
        Error::new(ErrorKind::Corrupt {
            field: field.into(),
            reason: reason.into(),
        })
    }

    /// What went wrong.
    pub fn kind(&self) -> &ErrorKind {
        &self.kind
    }

    /// The file being read or written when the error happened (set by
    /// `Tree::load` and `Tree::save`), if any.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{}: ", p.display())?;
        }
        match &self.kind {
            ErrorKind::Invalid(m) => write!(f, "invalid tree: {m}"),
            ErrorKind::Options(m) => write!(f, "invalid build options: {m}"),
            ErrorKind::NotOct => write!(f, "not an .oct file (bad magic)"),
            ErrorKind::Version(v) => write!(f, "unsupported .oct format version {v}"),
            ErrorKind::Truncated { what } => write!(f, "file is truncated in {what}"),
            ErrorKind::Checksum { section } => write!(f, "checksum mismatch in section {section}: file is corrupt"),
            ErrorKind::Corrupt { field, reason } => write!(f, "corrupt field {field}: {reason}"),
            ErrorKind::Io(e) => write!(f, "{e}"),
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

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Error {
        Error::new(ErrorKind::Io(e))
    }
}
