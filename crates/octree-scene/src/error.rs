//! The error type of `octree-scene`: every message names the scene file and
//! the field at fault (and, for syntax and type errors, the line and column).

use std::fmt;
use std::path::PathBuf;

/// An error from reading, checking or building a scene.
#[derive(Debug)]
pub struct SceneError {
    kind: SceneErrorKind,
}

/// What went wrong.
#[derive(Debug)]
#[non_exhaustive]
pub enum SceneErrorKind {
    /// The file cannot be read.
    Io {
        /// The scene file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The text is not a valid scene: bad RON, an unknown or missing field,
    /// a value of the wrong type.
    Syntax {
        /// The scene file (as given).
        file: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The serde path of the field being read, e.g. `camera.eye`
        /// (`.` for the top level).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A field parses but its value cannot be used.
    Invalid {
        /// The scene file.
        file: String,
        /// The field, e.g. `image.width` or `source.Spheres[2].radius`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A data file named by the scene cannot be used: it is malformed, or
    /// a value the scene gives does not fit it (an isovalue outside the
    /// data range, a clip box that misses the grid).
    Data {
        /// The scene file.
        file: String,
        /// The field that named the data or the value, e.g.
        /// `source.Ocean.iso` or `source.Volume.file.Nifti`.
        field: String,
        /// The importer's error (it names the data file).
        source: octree_sources::Error,
    },
    /// Building or combining the trees failed.
    Build {
        /// The scene file.
        file: String,
        /// The builder's or the combination's error.
        source: octree_core::Error,
    },
    /// Filling the precomputed diffuse channel failed.
    Lighting {
        /// The scene file.
        file: String,
        /// The lighting error.
        source: octree_light::LightError,
    },
}

impl SceneError {
    pub(crate) fn new(kind: SceneErrorKind) -> SceneError {
        SceneError { kind }
    }

    pub(crate) fn invalid(file: &str, field: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError::new(SceneErrorKind::Invalid {
            file: file.to_string(),
            field: field.into(),
            message: message.into(),
        })
    }

    /// What went wrong.
    pub fn kind(&self) -> &SceneErrorKind {
        &self.kind
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            SceneErrorKind::Io { path, source } => write!(f, "{}: cannot read scene: {source}", path.display()),
            SceneErrorKind::Syntax {
                file,
                line,
                col,
                field,
                message,
            } => {
                // The path is `.` at the top level and `?` where serde could not
                // tell (e.g. the text ended early): then there is no field to name.
                if field.chars().all(|c| c == '.' || c == '?') {
                    write!(f, "{file}:{line}:{col}: {message}")
                } else {
                    write!(f, "{file}:{line}:{col}: field `{field}`: {message}")
                }
            }
            SceneErrorKind::Invalid { file, field, message } => write!(f, "{file}: field `{field}`: {message}"),
            SceneErrorKind::Data { file, field, source } => write!(f, "{file}: field `{field}`: {source}"),
            SceneErrorKind::Build { file, source } => write!(f, "{file}: cannot build the tree: {source}"),
            SceneErrorKind::Lighting { file, source } => write!(f, "{file}: cannot light the tree: {source}"),
        }
    }
}

impl std::error::Error for SceneError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            SceneErrorKind::Io { source, .. } => Some(source),
            SceneErrorKind::Data { source, .. } => Some(source),
            SceneErrorKind::Build { source, .. } => Some(source),
            SceneErrorKind::Lighting { source, .. } => Some(source),
            _ => None,
        }
    }
}
