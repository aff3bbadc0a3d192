//! The command's error: one message, already naming the file and field.

use std::fmt;

/// A failure to report on stderr before exiting with status 1.
#[derive(Debug)]
pub struct CliError(pub String);

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<octree_scene::SceneError> for CliError {
    fn from(e: octree_scene::SceneError) -> CliError {
        CliError(e.to_string())
    }
}

impl From<octree_render::RenderError> for CliError {
    fn from(e: octree_render::RenderError) -> CliError {
        CliError(e.to_string())
    }
}

impl From<octree_core::Error> for CliError {
    fn from(e: octree_core::Error) -> CliError {
        CliError(e.to_string())
    }
}

/// A write to stdout failed (e.g. a closed pipe).
pub fn stdout_error(e: std::io::Error) -> CliError {
    CliError(format!("cannot write to stdout: {e}"))
}
