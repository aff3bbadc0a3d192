//! The camera flags of `octree render` and `octree view`: `--camera
//! FILE.ron`, then `--eye`, `--target`, `--up` and `--fov` over it, all
//! over the input's own view (the scene's camera, or the framing of the
//! scene box). Every fault names the flag or the file and field.

use std::path::PathBuf;

use octree_render::Camera;
use octree_scene::CameraDef;

use crate::error::CliError;

/// Camera flags (flattened into the subcommands that render).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CameraArgs {
    /// Start from the camera in FILE: one RON block `Camera(eye: (x, y, z), target: (x, y, z), up: (x, y, z),
    /// fov_y: degrees)` (`up` and `fov_y` optional; what `octree view`'s C key prints). Replaces the input's
    /// own view; --eye, --target, --up and --fov then change single fields of it.
    #[arg(long, value_name = "FILE.ron", help_heading = "Camera")]
    pub camera: Option<PathBuf>,
    /// Eye position in world units, three finite numbers: `--eye 6.4,4.6,8.6` or `--eye -1,2,3`
    /// [default: the scene's camera, or the automatic framing: the scene box's centre seen
    /// from the direction (0.55, 0.45, 0.7), far enough for its bounding sphere to fit].
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, help_heading = "Camera")]
    pub eye: Option<String>,
    /// The point looked at, world units (not the eye) [default: as --eye; the scene box's centre when framed].
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, help_heading = "Camera")]
    pub target: Option<String>,
    /// Up direction, not zero and not parallel to target - eye [default: as --eye; 0,1,0 when framed].
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, help_heading = "Camera")]
    pub up: Option<String>,
    /// Vertical field of view in degrees, in (0, 180) [default: as --eye; 40 when framed].
    #[arg(long, value_name = "DEGREES", allow_hyphen_values = true, help_heading = "Camera")]
    pub fov: Option<f64>,
}

impl CameraArgs {
    /// Whether any camera flag is given.
    pub fn any(&self) -> bool {
        self.camera.is_some() || self.eye.is_some() || self.target.is_some() || self.up.is_some() || self.fov.is_some()
    }
}

/// Parse `X,Y,Z` given to `flag`: three finite decimal numbers.
pub fn parse_vec3(flag: &str, text: &str) -> Result<[f64; 3], CliError> {
    let bad = |why: String| Err(CliError(format!("{flag} {text}: {why}")));
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return bad(format!(
            "expected three numbers X,Y,Z separated by commas, got {}",
            parts.len()
        ));
    }
    let mut v = [0.0; 3];
    for (i, p) in parts.iter().enumerate() {
        match p.parse::<f64>() {
            Ok(x) if x.is_finite() => v[i] = x,
            Ok(x) => return bad(format!("component {} is {x}: coordinates must be finite", i + 1)),
            Err(_) => return bad(format!("component {} ({p:?}) is not a number", i + 1)),
        }
    }
    Ok(v)
}

/// The camera `base` (the input's own view) with the flags applied, at
/// `base`'s image size.
///
/// # Errors
/// A malformed flag (naming it), a camera file that cannot be read or
/// parsed (naming the file, line and field), or a camera that the result
/// cannot be (eye equal to target, up parallel to the view, a field of view
/// outside (0, 180): naming where each of eye, target, up and fov came
/// from).
pub fn apply(a: &CameraArgs, base: &Camera) -> Result<Camera, CliError> {
    if !a.any() {
        return Ok(*base);
    }
    let mut def = CameraDef {
        eye: base.eye(),
        target: base.target(),
        up: base.up(),
        fov_y: base.fov_y(),
    };
    let mut origin = "the input's view".to_string();
    if let Some(p) = &a.camera {
        def = octree_scene::load_camera(p).map_err(|e| CliError(format!("--camera: {e}")))?;
        origin = format!("--camera {}", p.display());
    }
    // Where each of eye, target, up and fov came from, for the message.
    let mut fields: [String; 4] = std::array::from_fn(|_| origin.clone());
    if let Some(t) = &a.eye {
        def.eye = parse_vec3("--eye", t)?;
        fields[0] = format!("--eye {t}");
    }
    if let Some(t) = &a.target {
        def.target = parse_vec3("--target", t)?;
        fields[1] = format!("--target {t}");
    }
    if let Some(t) = &a.up {
        def.up = parse_vec3("--up", t)?;
        fields[2] = format!("--up {t}");
    }
    if let Some(f) = a.fov {
        if !(f.is_finite() && f > 0.0 && f < 180.0) {
            return Err(CliError(format!(
                "--fov {f}: must be a finite angle in (0, 180) degrees"
            )));
        }
        def.fov_y = f;
        fields[3] = format!("--fov {f}");
    }
    Camera::new(def.eye, def.target, def.up, def.fov_y, base.width(), base.height()).map_err(|e| {
        CliError(format!(
            "camera (eye from {}, target from {}, up from {}, fov from {}): {e}",
            fields[0], fields[1], fields[2], fields[3]
        ))
    })
}

/// The RON camera block of `cam` (reads back exactly with `--camera`).
pub fn block(cam: &Camera) -> String {
    octree_scene::camera_block(&CameraDef {
        eye: cam.eye(),
        target: cam.target(),
        up: cam.up(),
        fov_y: cam.fov_y(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_parse_and_faults_name_the_flag() {
        assert_eq!(parse_vec3("--eye", "1, -2.5,3e2").unwrap(), [1.0, -2.5, 300.0]);
        for bad in ["1,2", "1,2,3,4", "1,x,3", "nan,0,0", "0,inf,0", ""] {
            let e = parse_vec3("--eye", bad).unwrap_err().0;
            assert!(e.starts_with("--eye "), "{e}");
        }
    }

    #[test]
    fn flags_override_fields_and_bad_cameras_say_where_from() {
        let base = Camera::new([0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0], 40.0, 8, 6).unwrap();
        let a = CameraArgs {
            eye: Some("1,2,3".into()),
            fov: Some(30.0),
            ..CameraArgs::default()
        };
        let c = apply(&a, &base).unwrap();
        assert_eq!(
            (c.eye(), c.target(), c.fov_y(), c.width()),
            ([1.0, 2.0, 3.0], [0.0; 3], 30.0, 8)
        );
        let a = CameraArgs {
            eye: Some("0,0,0".into()),
            ..CameraArgs::default()
        };
        let e = apply(&a, &base).unwrap_err().0;
        assert!(e.contains("--eye 0,0,0") && e.contains("coincide"), "{e}");
        let a = CameraArgs {
            up: Some("0,0,2".into()),
            ..CameraArgs::default()
        };
        let e = apply(&a, &base).unwrap_err().0;
        assert!(e.contains("--up 0,0,2") && e.contains("parallel"), "{e}");
        for f in [0.0, 180.0, f64::NAN, f64::INFINITY] {
            let a = CameraArgs {
                fov: Some(f),
                ..CameraArgs::default()
            };
            assert!(apply(&a, &base).unwrap_err().0.starts_with("--fov"));
        }
        assert_eq!(apply(&CameraArgs::default(), &base).unwrap(), base);
        let back = octree_scene::parse_camera(&block(&base), "b").unwrap();
        assert_eq!(back.eye, base.eye());
    }
}
