//! The crate's error: one message, already naming the file, field or rank.

use std::fmt;

/// A failure of a distributed step, with its message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DistError(String);

impl DistError {
    /// An error saying `message`.
    pub fn new(message: impl Into<String>) -> DistError {
        DistError(message.into())
    }

    /// The message.
    pub fn message(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for DistError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DistError {}

impl From<octree_render::RenderError> for DistError {
    fn from(e: octree_render::RenderError) -> DistError {
        DistError(e.to_string())
    }
}
