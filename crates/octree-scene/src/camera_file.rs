//! Camera files: one RON camera block, `Camera(eye: (..), target: (..),
//! up: (..), fov_y: ..)` (the struct name optional), as `octree render
//! --camera` reads and the viewer prints. The same block is a scene file's
//! `camera` value.
//!
//! Not here: checking the camera's geometry (`octree_render::Camera::new`
//! does, when the image size is known).

use std::path::Path;

use crate::error::{SceneError, SceneErrorKind};
use crate::schema::CameraDef;

/// Parse a camera block; `file` names it in messages.
///
/// # Errors
/// `Syntax` with line, column and field (`eye`, `fov_y`, ...) for malformed
/// RON, unknown, missing or mistyped fields; `Invalid` naming the field for
/// a component that is not finite.
pub fn parse_camera(text: &str, file: &str) -> Result<CameraDef, SceneError> {
    let def: CameraDef = crate::parse::parse_ron(text, file, ron::Options::default())?;
    for (name, v) in [("eye", def.eye), ("target", def.target), ("up", def.up)] {
        if v.iter().any(|c| !c.is_finite()) {
            return Err(SceneError::invalid(file, name, format!("{v:?} is not finite")));
        }
    }
    if !def.fov_y.is_finite() {
        return Err(SceneError::invalid(
            file,
            "fov_y",
            format!("{} is not finite", def.fov_y),
        ));
    }
    Ok(def)
}

/// Read and parse the camera file at `path`.
///
/// # Errors
/// `Io` when it cannot be read; otherwise as [`parse_camera`].
pub fn load_camera(path: &Path) -> Result<CameraDef, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::new(SceneErrorKind::Io {
            path: path.to_path_buf(),
            source: e,
        })
    })?;
    parse_camera(&text, &path.display().to_string())
}

/// The camera block of `def`, as [`parse_camera`] reads it back exactly
/// (every number written in the shortest form that parses to the same
/// `f64`).
pub fn camera_block(def: &CameraDef) -> String {
    let v = |p: [f64; 3]| format!("({:?}, {:?}, {:?})", p[0], p[1], p[2]);
    format!(
        "Camera(eye: {}, target: {}, up: {}, fov_y: {:?})",
        v(def.eye),
        v(def.target),
        v(def.up),
        def.fov_y
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_round_trip_exactly() {
        let def = CameraDef {
            eye: [6.4, -4.6e-9, 1.0 / 3.0],
            target: [0.1 + 0.2, 1e300, -0.0],
            up: [0.0, 1.0, 0.0],
            fov_y: 40.000000000000014,
        };
        let text = camera_block(&def);
        assert_eq!(parse_camera(&text, "c.ron").unwrap(), def, "{text}");
        // The struct name is optional, up and fov_y have defaults.
        let d = parse_camera("(eye: (0, 0, 4), target: (0, 0, 0))", "c.ron").unwrap();
        assert_eq!((d.up, d.fov_y), ([0.0, 1.0, 0.0], 40.0));
    }

    #[test]
    fn faults_name_the_field() {
        let field = |text: &str| match parse_camera(text, "c.ron") {
            Err(e) => match e.kind() {
                SceneErrorKind::Syntax { field, .. } | SceneErrorKind::Invalid { field, .. } => field.clone(),
                k => panic!("{k:?}"),
            },
            Ok(d) => panic!("{text}: expected an error, got {d:?}"),
        };
        assert_eq!(field("(eye: (0, 0, NaN), target: (0, 0, 0))"), "eye");
        assert_eq!(field("(eye: (0, 0, 1), target: (0, 0, inf))"), "target");
        assert_eq!(field("(eye: (0, 0, 1), target: (0, 0, 0), fov_y: \"wide\")"), "fov_y");
        let missing = parse_camera("(eye: (0, 0, 1))", "c.ron").unwrap_err().to_string();
        assert!(missing.contains("target"), "{missing}");
        assert_eq!(field("(eye: (0, 0, 1), target: (0, 0, 0), fov: 3)"), "fov");
        assert!(parse_camera("(eye: (0, 0, 1), target: (0, 0, 0)) trailing", "c.ron").is_err());
    }
}
