//! Cameras made from a tree's frame and moved around a target: automatic
//! framing of the scene box's bounding sphere, and the orbit, pan and zoom
//! steps of turntables and the interactive viewer.
//!
//! Every function returns a camera through [`Camera::new`], so its result
//! holds the camera's invariants or is an error; none of them panics.
//!
//! Not here: input handling (keys, mouse: that is the viewer in
//! `octree-cli`), rays (see `camera`).

use octree_core::{Frame, ROOT_EDGE};

use crate::camera::Camera;
use crate::error::RenderError;
use glam::DVec3;

use crate::math::unit;

/// The direction from the target towards the eye of an automatically framed
/// camera: from the upper right front (+x right, +y up, +z towards the
/// viewer), unnormalised.
pub const FRAMING_DIR: [f64; 3] = [0.55, 0.45, 0.7];

/// The vertical field of view of an automatically framed camera, degrees.
pub const FRAMING_FOV_Y: f64 = 40.0;

/// The up vector of an automatically framed camera.
pub const FRAMING_UP: [f64; 3] = [0.0, 1.0, 0.0];

/// Head room around the bounding sphere: the eye stands this much farther
/// than the distance at which the sphere touches the image's nearer edges.
const FRAMING_SLACK: f64 = 1.05;

/// The centre and radius (world units) of the sphere around a frame's scene
/// box (the root cube).
pub fn bounding_sphere(frame: &Frame) -> ([f64; 3], f64) {
    let half = ROOT_EDGE as f64 * 0.5;
    (frame.to_world([half; 3]), half * 3f64.sqrt() / frame.scale())
}

/// A camera looking at the centre of `frame`'s scene box from
/// [`FRAMING_DIR`], with a field of view of [`FRAMING_FOV_Y`] and up
/// [`FRAMING_UP`], far enough that the box's bounding sphere fits inside the
/// image both ways (for images at least as wide as tall this is the
/// vertical fit), `width x height` pixels.
///
/// # Errors
/// As [`Camera::new`] for the size.
pub fn framing_camera(frame: &Frame, width: u32, height: u32) -> Result<Camera, RenderError> {
    let (centre, radius) = bounding_sphere(frame);
    framing_sphere(centre, radius, width, height)
}

/// As [`framing_camera`] for any sphere.
///
/// # Errors
/// As [`Camera::new`]: a non-finite centre or radius, a bad size.
pub fn framing_sphere(centre: [f64; 3], radius: f64, width: u32, height: u32) -> Result<Camera, RenderError> {
    let half_v = (FRAMING_FOV_Y.to_radians() * 0.5).min(std::f64::consts::FRAC_PI_2);
    let aspect = width.max(1) as f64 / height.max(1) as f64;
    let half_h = (half_v.tan() * aspect).atan();
    let dist = radius / half_v.min(half_h).sin() * FRAMING_SLACK;
    let dir = unit(DVec3::from(FRAMING_DIR));
    let eye = (DVec3::from(centre) + dir * dist).to_array();
    Camera::new(eye, centre, FRAMING_UP, FRAMING_FOV_Y, width, height)
}

/// Rotate `v` about the unit axis `k` by `angle` radians (Rodrigues).
fn rotate(v: DVec3, k: DVec3, angle: f64) -> DVec3 {
    let (s, c) = angle.sin_cos();
    let kxv = k.cross(v);
    let kv = k.dot(v);
    v * c + kxv * s + k * kv * (1.0 - c)
}

/// The camera's eye turned about the target: `yaw` radians about the
/// camera's `up` axis (positive turns the eye to its right: the scene
/// seems to turn left), then `pitch` radians about its right axis
/// (positive raises the eye). The pitch stops short of the up axis (within
/// about 1 degree) so the view never becomes parallel to `up`. The target,
/// up, field of view and size stay.
///
/// # Errors
/// As [`Camera::new`] (a non-finite angle gives a non-finite eye).
pub fn orbit(cam: &Camera, yaw: f64, pitch: f64) -> Result<Camera, RenderError> {
    let t = DVec3::from(cam.target());
    let up = unit(DVec3::from(cam.up()));
    let mut v = DVec3::from(cam.eye()) - t;
    if yaw != 0.0 {
        v = rotate(v, up, yaw);
    }
    if pitch != 0.0 {
        let dist = v.length();
        // Angle between the eye direction and up, kept inside [1, 179] degrees.
        let now = (v.dot(up) / dist).clamp(-1.0, 1.0).acos();
        let lim = 1f64.to_radians();
        let want = (now - pitch).clamp(lim, std::f64::consts::PI - lim);
        let right = unit(v.cross(up));
        // Rotating about `right` by a positive angle moves `v` towards `up`.
        v = rotate(v, right, now - want);
    }
    Camera::new(
        (t + v).to_array(),
        t.to_array(),
        cam.up(),
        cam.fov_y(),
        cam.width(),
        cam.height(),
    )
}

/// Frame `i` of an `n`-frame turntable around `cam`'s target: [`orbit`]
/// by `2 pi i / n` about its up axis (frame 0 is the camera itself). The one
/// turn that `octree render --orbit` uses on one process and over MPI ranks.
///
/// # Errors
/// `n == 0` or `i >= n`; otherwise as [`Camera::new`].
pub fn turntable(cam: &Camera, i: u32, n: u32) -> Result<Camera, RenderError> {
    if n == 0 || i >= n {
        return Err(RenderError::camera(format!("turntable frame {i} of {n}")));
    }
    orbit(cam, std::f64::consts::TAU * i as f64 / n as f64, 0.0)
}

/// The camera moved parallel to the image plane by `dx` image widths to the
/// right and `dy` image heights up, measured at the target's distance (a
/// pan of 1 moves the target by the visible width there); eye and target
/// move together.
///
/// # Errors
/// As [`Camera::new`].
pub fn pan(cam: &Camera, dx: f64, dy: f64) -> Result<Camera, RenderError> {
    let (e, t) = (DVec3::from(cam.eye()), DVec3::from(cam.target()));
    let dist = (t - e).length();
    // The camera's own orthonormal basis and tan(fov / 2).
    let (right, up) = (DVec3::from(cam.right()), DVec3::from(cam.up_ortho()));
    let h = 2.0 * dist * cam.tan_half();
    let w = h * cam.width() as f64 / cam.height() as f64;
    let m = right * dx * w + up * dy * h;
    Camera::new(
        (e + m).to_array(),
        (t + m).to_array(),
        cam.up(),
        cam.fov_y(),
        cam.width(),
        cam.height(),
    )
}

/// The eye moved along the view direction to `factor` times its distance
/// from the target (below 1 comes closer); the target stays.
///
/// # Errors
/// As [`Camera::new`]: a factor that is not finite and > 0 is a camera
/// error naming it.
pub fn zoom(cam: &Camera, factor: f64) -> Result<Camera, RenderError> {
    if !(factor.is_finite() && factor > 0.0) {
        return Err(RenderError::camera(format!(
            "zoom factor {factor} must be finite and > 0"
        )));
    }
    let t = DVec3::from(cam.target());
    let v = DVec3::from(cam.eye()) - t;
    Camera::new(
        (t + v * factor).to_array(),
        t.to_array(),
        cam.up(),
        cam.fov_y(),
        cam.width(),
        cam.height(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::Aabb;

    fn corners(b: &Aabb) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..8).map(move |i| [0, 1, 2].map(|a| if i >> a & 1 == 1 { b.max[a] } else { b.min[a] }))
    }

    #[test]
    fn framed_scene_box_projects_inside_the_image() {
        let boxes = [
            Aabb::new([-4.0, -0.25, -4.0], [4.0, 2.0, 4.0]),
            Aabb::new([10.0, 20.0, 30.0], [10.5, 20.1, 30.2]),
            Aabb::new([-1e3, -1e3, -1e3], [1e3, 1e3, 1e3]),
        ];
        for b in &boxes {
            let frame = Frame::fit(b, 0.01).unwrap();
            // The scene box is the root cube in world units.
            let e = ROOT_EDGE as f64;
            let root = Aabb::new(frame.to_world([0.0; 3]), frame.to_world([e; 3]));
            for (w, h) in [(800, 600), (600, 800), (64, 64), (1600, 200), (200, 1600)] {
                let cam = framing_camera(&frame, w, h).unwrap();
                let mut max_x = 0f64;
                for c in corners(&root) {
                    let p = cam.project(c).expect("the box is in front of the eye");
                    assert!(
                        p[0] >= 0.0 && p[0] <= w as f64 && p[1] >= 0.0 && p[1] <= h as f64,
                        "{b:?} {w}x{h}: corner {c:?} projects to {p:?}"
                    );
                    max_x = max_x
                        .max((p[0] - w as f64 * 0.5).abs() / w as f64)
                        .max((p[1] - h as f64 * 0.5).abs() / h as f64);
                }
                // And it is not lost in the middle: some corner reaches past a quarter of the image
                // in one direction.
                assert!(max_x > 0.25, "{b:?} {w}x{h}: {max_x}");
            }
        }
    }

    #[test]
    fn orbit_keeps_distance_and_target_and_full_turn_returns() {
        let cam = Camera::new([6.4, 4.6, 8.6], [0.2, 0.2, 0.0], [0.0, 1.0, 0.0], 40.0, 80, 60).unwrap();
        let d0 = (DVec3::from(cam.eye()) - DVec3::from(cam.target())).length();
        let mut c = cam;
        for _ in 0..8 {
            c = orbit(&c, std::f64::consts::TAU / 8.0, 0.0).unwrap();
            assert!(((DVec3::from(c.eye()) - DVec3::from(c.target())).length() - d0).abs() < 1e-9);
            assert_eq!(c.target(), cam.target());
            // Yaw about up keeps the height.
            assert!((c.eye()[1] - cam.eye()[1]).abs() < 1e-9);
        }
        for a in 0..3 {
            assert!(
                (c.eye()[a] - cam.eye()[a]).abs() < 1e-9,
                "{:?} vs {:?}",
                c.eye(),
                cam.eye()
            );
        }
        // Pitching far past the pole stops short of it: the camera stays valid.
        let top = orbit(&cam, 0.0, 10.0).unwrap();
        assert!(top.eye()[1] > cam.eye()[1]);
        let bottom = orbit(&cam, 0.0, -10.0).unwrap();
        assert!(bottom.eye()[1] < cam.target()[1]);
        assert!(orbit(&cam, f64::NAN, 0.0).is_err());
    }

    #[test]
    fn pan_and_zoom_move_as_documented() {
        let cam = Camera::new([0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0], 90.0, 100, 50).unwrap();
        let p = pan(&cam, 0.5, 0.0).unwrap();
        // Visible height at distance 5 with 90 degrees is 10, width 20; half of it is 10 to the right.
        assert!((p.target()[0] - 10.0).abs() < 1e-9 && p.target()[1].abs() < 1e-12);
        assert!((p.eye()[0] - 10.0).abs() < 1e-9 && (p.eye()[2] - 5.0).abs() < 1e-12);
        let p = pan(&cam, 0.0, 0.1).unwrap();
        assert!((p.target()[1] - 1.0).abs() < 1e-9);
        let z = zoom(&cam, 0.5).unwrap();
        assert!((z.eye()[2] - 2.5).abs() < 1e-12);
        assert!(zoom(&cam, 0.0).is_err() && zoom(&cam, f64::INFINITY).is_err());
    }
}
