//! The camera: central projection from an eye towards a target, one primary
//! ray per pixel centre, and the inverse mapping (world point to pixel) that
//! the direct renderer uses.
//!
//! Conventions: pixel `(0, 0)` is the top-left pixel; pixel `(px, py)` covers
//! `[px, px + 1) x [py, py + 1)` in continuous pixel coordinates and its ray
//! goes through the centre `(px + 0.5, py + 0.5)`. Ray directions have unit
//! length, so a hit's `t` is the world distance from the eye.
//!
//! Not here: rays in the integer frame (see `octree_trace::WorldRay::to_index`).

use glam::DVec3;
use octree_core::Tree;
use octree_trace::WorldRay;

use crate::error::RenderError;
use crate::math::unit;

/// Largest accepted image width or height, in pixels.
pub const MAX_IMAGE_SIDE: u32 = 32768;

/// Smallest accepted `|forward x up|` for unit vectors: below it `up` is
/// taken as parallel to the view direction (about 0.06 degrees).
const MIN_UP_SINE: f64 = 1e-3;

/// A pinhole camera with a vertical field of view.
///
/// Invariants (enforced by [`Camera::new`]): every input finite; the eye is
/// not the target; `up` is not zero nor parallel to the view direction;
/// `0 < fov_y < 180` degrees; `1 <= width, height <= MAX_IMAGE_SIDE`. The
/// basis `forward`, `right`, `up_ortho` is orthonormal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    eye: DVec3,
    target: DVec3,
    up: DVec3,
    fov_y: f64,
    width: u32,
    height: u32,
    forward: DVec3,
    right: DVec3,
    up_ortho: DVec3,
    /// `tan(fov_y / 2)`.
    tan_half: f64,
    /// `width / height`.
    aspect: f64,
}

impl Camera {
    /// A camera at `eye` looking at `target` with `up` pointing up, a
    /// vertical field of view of `fov_y_deg` degrees and an image of
    /// `width x height` pixels.
    ///
    /// # Errors
    /// `RenderErrorKind::Camera` naming the field at fault: a NaN or infinite
    /// component, `eye == target`, a zero `up` or one parallel to the view
    /// direction, `fov_y` outside `(0, 180)`, or a width or height of 0 or
    /// above [`MAX_IMAGE_SIDE`].
    pub fn new(
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
        fov_y_deg: f64,
        width: u32,
        height: u32,
    ) -> Result<Camera, RenderError> {
        for (name, v) in [("eye", eye), ("target", target), ("up", up)] {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(RenderError::camera(format!("{name} {v:?} is not finite")));
            }
        }
        if !fov_y_deg.is_finite() || fov_y_deg <= 0.0 || fov_y_deg >= 180.0 {
            return Err(RenderError::camera(format!(
                "fov_y {fov_y_deg} is outside (0, 180) degrees"
            )));
        }
        for (name, v) in [("width", width), ("height", height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(RenderError::camera(format!(
                    "{name} {v} is outside 1..={MAX_IMAGE_SIDE}"
                )));
            }
        }
        let (eye_v, target_v, up_v) = (DVec3::from(eye), DVec3::from(target), DVec3::from(up));
        let view = target_v - eye_v;
        let view_len = view.length();
        if !(view_len > 0.0 && view_len.is_finite()) {
            return Err(RenderError::camera(format!(
                "eye and target coincide (or are too far apart): eye {eye:?}, target {target:?}"
            )));
        }
        let up_len = up_v.length();
        if !(up_len > 0.0 && up_len.is_finite()) {
            return Err(RenderError::camera(format!("up {up:?} has zero length")));
        }
        let forward = unit(view);
        let up_unit = up_v / up_len;
        let side = forward.cross(up_unit);
        if side.length() < MIN_UP_SINE {
            return Err(RenderError::camera(format!(
                "up {up:?} is parallel to the view direction {:?}",
                forward.to_array()
            )));
        }
        let right = unit(side);
        let up_ortho = right.cross(forward);
        let tan_half = (fov_y_deg.to_radians() * 0.5).tan();
        Ok(Camera {
            eye: eye_v,
            target: target_v,
            up: up_v,
            fov_y: fov_y_deg,
            width,
            height,
            forward,
            right,
            up_ortho,
            tan_half,
            aspect: width as f64 / height as f64,
        })
    }

    /// The overview camera of a tree without a scene (a bare `.oct`): the
    /// automatic framing of its scene box ([`crate::framing_camera`]: from
    /// the upper right front, a 40-degree vertical field of view, far enough
    /// that the box's bounding sphere fits both ways), `width x height`
    /// pixels.
    ///
    /// # Errors
    /// As [`Camera::new`] for the size.
    pub fn overview(tree: &Tree, width: u32, height: u32) -> Result<Camera, RenderError> {
        crate::framing::framing_camera(tree.frame(), width, height)
    }

    /// The same view with another image size.
    ///
    /// # Errors
    /// As [`Camera::new`] for the size.
    pub fn with_size(&self, width: u32, height: u32) -> Result<Camera, RenderError> {
        Camera::new(self.eye(), self.target(), self.up(), self.fov_y, width, height)
    }

    /// The eye, world units.
    pub fn eye(&self) -> [f64; 3] {
        self.eye.to_array()
    }

    /// The target, world units.
    pub fn target(&self) -> [f64; 3] {
        self.target.to_array()
    }

    /// The up vector as given.
    pub fn up(&self) -> [f64; 3] {
        self.up.to_array()
    }

    /// Vertical field of view, degrees.
    pub fn fov_y(&self) -> f64 {
        self.fov_y
    }

    /// The angle one pixel spans at the image centre, radians (what a
    /// pixel's cone widens by per unit of distance).
    pub fn pixel_angle(&self) -> f64 {
        2.0 * self.tan_half / self.height as f64
    }

    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Unit view direction.
    pub fn forward(&self) -> [f64; 3] {
        self.forward.to_array()
    }

    /// Unit direction of increasing pixel `x` on the image plane (the
    /// camera's right), orthogonal to [`Camera::forward`].
    pub fn right(&self) -> [f64; 3] {
        self.right.to_array()
    }

    /// Unit direction of decreasing pixel `y` on the image plane (the
    /// camera's up made orthogonal to the view), orthogonal to both.
    pub fn up_ortho(&self) -> [f64; 3] {
        self.up_ortho.to_array()
    }

    /// `tan(fov_y / 2)`: the image plane at unit distance spans
    /// `[-tan_half, tan_half]` vertically and `aspect` times that across.
    pub fn tan_half(&self) -> f64 {
        self.tan_half
    }

    /// Unit direction through the continuous pixel position `(x, y)`
    /// (pixel centres are at half-integers). O(1).
    pub fn direction(&self, x: f64, y: f64) -> [f64; 3] {
        self.direction_at(self.screen_x(x), self.screen_y(y))
    }

    /// The horizontal screen coordinate of continuous pixel column `x`:
    /// the `right` component of [`Camera::direction`] before normalising.
    /// It depends on the column only, so a tile can compute it once per
    /// column ([`Camera::ray_at`] then gives the same ray bit for bit).
    #[inline]
    pub fn screen_x(&self, x: f64) -> f64 {
        (x / self.width as f64 * 2.0 - 1.0) * self.tan_half * self.aspect
    }

    /// The vertical screen coordinate of continuous pixel row `y` (see
    /// [`Camera::screen_x`]).
    #[inline]
    pub fn screen_y(&self, y: f64) -> f64 {
        (1.0 - y / self.height as f64 * 2.0) * self.tan_half
    }

    /// The unit direction at screen coordinates `(sx, sy)`.
    #[inline]
    fn direction_at(&self, sx: f64, sy: f64) -> [f64; 3] {
        unit(self.unnormalised_at_column(self.column(sx), sy)).to_array()
    }

    /// `forward + right * sx`: the part of [`Camera::ray_at`]'s direction
    /// that depends on the column only (the same sum, so
    /// [`Camera::ray_at_column`] gives `ray_at`'s ray bit for bit).
    #[inline]
    pub(crate) fn column(&self, sx: f64) -> DVec3 {
        self.forward + self.right * sx
    }

    /// The direction of [`Camera::ray_at_column`] before normalising (the one
    /// sum every pixel direction is made of): the same ray up to the
    /// direction's length, all a test of whether the ray meets a box needs
    /// (the effective-ray count makes one per pixel).
    #[inline]
    pub(crate) fn unnormalised_at_column(&self, column: DVec3, sy: f64) -> DVec3 {
        column + self.up_ortho * sy
    }

    /// [`Camera::unnormalised_at_column`] of pixel `(px, py)`'s centre.
    #[inline]
    pub(crate) fn unnormalised(&self, px: u32, py: u32) -> DVec3 {
        let column = self.column(self.screen_x(px as f64 + 0.5));
        self.unnormalised_at_column(column, self.screen_y(py as f64 + 0.5))
    }

    /// [`Camera::ray_at`] from [`Camera::column`]`(sx)`.
    #[inline]
    pub(crate) fn ray_at_column(&self, column: DVec3, sy: f64) -> WorldRay {
        let d = unit(self.unnormalised_at_column(column, sy)).to_array();
        WorldRay::new(self.eye.to_array(), d).expect("camera invariants give a finite eye and a unit direction")
    }

    /// The primary ray at screen coordinates `(sx, sy)` ([`Camera::screen_x`]
    /// of a pixel centre `px + 0.5`, [`Camera::screen_y`] of `py + 0.5`):
    /// [`Camera::ray`] without the two divisions per pixel.
    #[inline]
    pub fn ray_at(&self, sx: f64, sy: f64) -> WorldRay {
        let d = self.direction_at(sx, sy);
        WorldRay::new(self.eye.to_array(), d).expect("camera invariants give a finite eye and a unit direction")
    }

    /// The primary ray through the centre of pixel `(px, py)`, row 0 at the
    /// top. Pixels outside the image are allowed (the ray is still defined).
    pub fn ray(&self, px: u32, py: u32) -> WorldRay {
        let d = self.direction(px as f64 + 0.5, py as f64 + 0.5);
        // `d` is `forward` plus terms orthogonal to it, normalised: it has
        // unit length and finite components, and the eye is finite.
        WorldRay::new(self.eye.to_array(), d).expect("camera invariants give a finite eye and a unit direction")
    }

    /// Project a world point: `(x, y)` in continuous pixel coordinates and
    /// the depth along the view direction; `None` for points at or behind
    /// the eye plane.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 3]> {
        let v = DVec3::from(p) - self.eye;
        let z = v.dot(self.forward);
        if z.is_nan() || z <= 0.0 {
            return None;
        }
        let sx = v.dot(self.right) / z / (self.tan_half * self.aspect);
        let sy = v.dot(self.up_ortho) / z / self.tan_half;
        Some([
            (sx + 1.0) * 0.5 * self.width as f64,
            (1.0 - sy) * 0.5 * self.height as f64,
            z,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RenderErrorKind;
    use octree_core::ROOT_EDGE;

    fn err(r: Result<Camera, RenderError>) -> String {
        match r {
            Err(e) => {
                assert!(matches!(e.kind(), RenderErrorKind::Camera(_)));
                e.to_string()
            }
            Ok(c) => panic!("expected an error, got {c:?}"),
        }
    }

    #[test]
    fn rejects_bad_inputs() {
        let ok = |e, t, u, f, w, h| Camera::new(e, t, u, f, w, h);
        let (e, t, u) = ([0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0]);
        assert!(ok(e, t, u, 45.0, 8, 6).is_ok());
        assert!(err(ok([f64::NAN, 0.0, 0.0], t, u, 45.0, 8, 6)).contains("eye"));
        assert!(err(ok(e, [0.0, f64::INFINITY, 0.0], u, 45.0, 8, 6)).contains("target"));
        assert!(err(ok(e, t, [0.0, f64::NAN, 0.0], 45.0, 8, 6)).contains("up"));
        assert!(err(ok(e, e, u, 45.0, 8, 6)).contains("coincide"));
        assert!(err(ok(e, t, [0.0; 3], 45.0, 8, 6)).contains("zero length"));
        assert!(err(ok(e, t, [0.0, 0.0, -3.0], 45.0, 8, 6)).contains("parallel"));
        assert!(err(ok(e, t, u, 0.0, 8, 6)).contains("fov_y"));
        assert!(err(ok(e, t, u, 180.0, 8, 6)).contains("fov_y"));
        assert!(err(ok(e, t, u, -10.0, 8, 6)).contains("fov_y"));
        assert!(err(ok(e, t, u, f64::NAN, 8, 6)).contains("fov_y"));
        assert!(err(ok(e, t, u, 45.0, 0, 6)).contains("width"));
        assert!(err(ok(e, t, u, 45.0, 8, 0)).contains("height"));
        assert!(err(ok(e, t, u, 45.0, MAX_IMAGE_SIDE + 1, 6)).contains("width"));
        assert!(ok(e, t, u, 45.0, MAX_IMAGE_SIDE, 1).is_ok());
    }

    #[test]
    fn centre_ray_looks_at_target_and_rows_go_down() {
        let c = Camera::new([0.0, 0.0, 5.0], [0.0; 3], [0.0, 1.0, 0.0], 90.0, 3, 3).unwrap();
        let r = c.ray(1, 1);
        assert_eq!(r.origin(), [0.0, 0.0, 5.0]);
        let d = r.dir();
        assert!((d[2] + 1.0).abs() < 1e-12 && d[0].abs() < 1e-12 && d[1].abs() < 1e-12);
        // Row 0 is at the top: its ray points up (+Y); column 0 to the left (-X).
        assert!(c.ray(1, 0).dir()[1] > 0.0);
        assert!(c.ray(0, 1).dir()[0] < 0.0);
        for (px, py) in [(0, 0), (2, 1), (1, 2)] {
            let d = c.ray(px, py).dir();
            assert!((DVec3::from(d).length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn project_inverts_direction() {
        let c = Camera::new([1.0, 2.0, 7.0], [0.5, 0.0, 0.0], [0.0, 1.0, 0.2], 50.0, 160, 120).unwrap();
        for (x, y) in [(0.5, 0.5), (80.0, 60.0), (159.5, 3.25)] {
            let d = c.direction(x, y);
            let p = [0, 1, 2].map(|a| c.eye()[a] + 3.0 * d[a]);
            let q = c.project(p).unwrap();
            assert!((q[0] - x).abs() < 1e-9 && (q[1] - y).abs() < 1e-9, "{q:?} vs {x} {y}");
        }
        assert!(c.project(c.eye()).is_none());
    }

    #[test]
    fn overview_sees_the_whole_scene_box() {
        use octree_core::{BuildOptions, Sphere, build};
        let s = Sphere {
            centre: [3.0, -1.0, 2.0],
            radius: 2.5,
            colour: [200, 80, 40],
        };
        let opts = BuildOptions {
            depth: 3,
            ..BuildOptions::default()
        };
        let tree = build(&s, &opts, &|_| {}).unwrap();
        let c = Camera::overview(&tree, 64, 48).unwrap();
        assert_eq!((c.width(), c.height(), c.fov_y()), (64, 48, 40.0));
        let f = tree.frame();
        for corner in 0..8u32 {
            let p = [0, 1, 2].map(|a| if corner >> a & 1 == 1 { ROOT_EDGE as f64 } else { 0.0 });
            let q = c.project(f.to_world(p)).expect("every corner is in front of the eye");
            assert!(
                (0.0..=64.0).contains(&q[0]) && (0.0..=48.0).contains(&q[1]),
                "corner {corner}: {q:?}"
            );
        }
        assert!(Camera::overview(&tree, 0, 48).is_err());
    }
}
