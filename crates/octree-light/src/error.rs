//! The error type of `octree-light`.

/// An error from setting up lights or filling the diffuse channel.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LightError {
    /// A light or the ambient term is out of range; the message names it.
    #[error("invalid lighting: {0}")]
    Lights(String),
    /// Precomputed lighting asked of a tree without normals.
    #[error("precomputed lighting needs a normal channel to compute from")]
    NoNormals,
    /// The tree refused the diffuse channel.
    #[error("cannot store the diffuse channel: {0}")]
    Tree(#[source] octree_core::Error),
}

impl LightError {
    pub(crate) fn lights(msg: impl Into<String>) -> LightError {
        LightError::Lights(msg.into())
    }
}
