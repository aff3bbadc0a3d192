//! The error type of `octree-render`: bad cameras and options,
//! trees that lack a channel the shading needs, and failed writes.
//!
//! Not here: errors of loading trees (`octree_core::Error`), of lights
//! (`octree_light::LightError`) or of scene files (`octree-scene`).

use std::fmt;
use std::path::PathBuf;

/// An error from setting up or writing a frame.
#[derive(Debug)]
pub struct RenderError {
    kind: RenderErrorKind,
}

/// What went wrong.
#[derive(Debug)]
#[non_exhaustive]
pub enum RenderErrorKind {
    /// The camera is degenerate; the message names the field (`eye`,
    /// `target`, `up`, `fov_y`, `width`, `height`).
    Camera(String),
    /// Render options are out of range (e.g. zero threads).
    Options(String),
    /// The tree cannot be rendered as asked (e.g. precomputed lighting on a
    /// tree without a diffuse channel).
    Tree(String),
    /// Two frames cannot be compared (different sizes).
    Mismatch(String),
    /// Writing `path` failed.
    Io {
        /// The file being written.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Encoding an image for `path` failed.
    Encode {
        /// The file being written.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

impl RenderError {
    pub(crate) fn new(kind: RenderErrorKind) -> RenderError {
        RenderError { kind }
    }

    pub(crate) fn camera(msg: impl Into<String>) -> RenderError {
        RenderError::new(RenderErrorKind::Camera(msg.into()))
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> RenderError {
        RenderError::new(RenderErrorKind::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// What went wrong.
    pub fn kind(&self) -> &RenderErrorKind {
        &self.kind
    }
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            RenderErrorKind::Camera(m) => write!(f, "invalid camera: {m}"),
            RenderErrorKind::Options(m) => write!(f, "invalid render options: {m}"),
            RenderErrorKind::Tree(m) => write!(f, "cannot render this tree: {m}"),
            RenderErrorKind::Mismatch(m) => write!(f, "frames cannot be compared: {m}"),
            RenderErrorKind::Io { path, source } => write!(f, "{}: {source}", path.display()),
            RenderErrorKind::Encode { path, message } => {
                write!(f, "{}: cannot encode image: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for RenderError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            RenderErrorKind::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
