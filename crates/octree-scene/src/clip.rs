//! The clip solid: a source intersected with an axis-aligned box, whose
//! faces on the scene box are left to the scene box, so that full cells
//! there become boundary terms (the paper's "visible where the box cuts the
//! object").
//!
//! The builder only looks inside the root cube, and it turns a full cell
//! with a face on the root cube into a boundary term. A clip face that lies
//! on (or beyond) a root face therefore needs no cutting by the solid: it is
//! *opened* (moved out to infinity), so cells along it can be `Inside`. The
//! other clip faces cut the source and become boundary voxels with the
//! face's normal.
//!
//! Not here: choosing the frame (the scene does that, fitting the clipped
//! bounds without margin, so the clip faces on the longest axis are root
//! faces).

use octree_core::{Aabb, Class, Frame, ROOT_EDGE, Solid, Surface};

/// `inner` restricted to a box; see the module docs.
///
/// Invariant: `bounds` is the intersection of the inner solid's bounds and
/// the clip box, with an interior; `cut` is the clip box with some faces
/// moved out to infinity.
pub(crate) struct ClipSolid {
    inner: Box<dyn Solid + Send>,
    bounds: Aabb,
    cut: Aabb,
}

/// The intersection of two boxes, or `None` when it has no interior.
pub(crate) fn intersect(a: &Aabb, b: &Aabb) -> Option<Aabb> {
    let min = [0, 1, 2].map(|k| a.min[k].max(b.min[k]));
    let max = [0, 1, 2].map(|k| a.max[k].min(b.max[k]));
    (0..3).all(|k| min[k] < max[k]).then_some(Aabb::new(min, max))
}

impl ClipSolid {
    /// `inner` clipped to `clip` in a scene whose integer frame is `frame`:
    /// faces of `clip` within a billionth of the scene box's edge of a root
    /// face, or beyond it, are opened. `None` when the clip box misses the
    /// inner solid's bounds.
    pub(crate) fn new(inner: Box<dyn Solid + Send>, clip: Aabb, frame: &Frame) -> Option<ClipSolid> {
        let bounds = intersect(&inner.bounds(), &clip)?;
        let edge = ROOT_EDGE as f64 / frame.scale();
        let root_min = frame.offset();
        let tol = edge * 1e-9;
        let mut cut = clip;
        for (a, &lo) in root_min.iter().enumerate() {
            if lo >= clip.min[a] - tol {
                cut.min[a] = f64::NEG_INFINITY;
            }
            if lo + edge <= clip.max[a] + tol {
                cut.max[a] = f64::INFINITY;
            }
        }
        Some(ClipSolid { inner, bounds, cut })
    }

    fn box_class(&self, b: &Aabb) -> Class {
        let c = &self.cut;
        if (0..3).any(|a| b.max[a] <= c.min[a] || b.min[a] >= c.max[a]) {
            Class::Outside
        } else if (0..3).all(|a| b.min[a] > c.min[a] && b.max[a] < c.max[a]) {
            Class::Inside
        } else {
            Class::Boundary
        }
    }

    /// The outward normal of the (finite) cut face nearest to `p`, and
    /// whether `p` lies outside the cut box.
    fn nearest_face(&self, p: [f64; 3]) -> ([f32; 3], bool) {
        let c = &self.cut;
        let mut best = (f64::INFINITY, [0.0f32, 0.0, 1.0]);
        let mut outside = false;
        for a in 0..3 {
            for (d, sign) in [(p[a] - c.min[a], -1.0f32), (c.max[a] - p[a], 1.0)] {
                outside |= d < 0.0;
                if d.is_finite() && d.abs() < best.0 {
                    let mut n = [0.0; 3];
                    n[a] = sign;
                    best = (d.abs(), n);
                }
            }
        }
        (best.1, outside)
    }
}

impl Solid for ClipSolid {
    fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Inside when both the box and the inner solid hold the cell, outside
    /// when either misses it: conservative and monotone when the inner
    /// solid's classification is.
    fn classify(&self, b: &Aabb) -> Class {
        match self.box_class(b) {
            Class::Outside => Class::Outside,
            box_class => match (self.inner.classify(b), box_class) {
                (Class::Outside, _) => Class::Outside,
                (Class::Inside, Class::Inside) => Class::Inside,
                _ => Class::Boundary,
            },
        }
    }

    /// The inner surface where the cell is inside the box; a cut face's
    /// normal (with the inner solid's colour) where the cell is inside the
    /// inner solid, or its centre lies beyond a face.
    fn surface(&self, b: &Aabb) -> Surface {
        let inner = self.inner.surface(b);
        if self.box_class(b) == Class::Inside {
            return inner;
        }
        let centre = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
        let (normal, outside) = self.nearest_face(centre);
        if outside || self.inner.classify(b) == Class::Inside {
            Surface {
                normal,
                colour: inner.colour,
            }
        } else {
            inner
        }
    }

    fn depth_limit(&self, b: &Aabb) -> Option<u8> {
        self.inner.depth_limit(b)
    }

    /// The inner solid's points inside the cut box (points on the cut faces
    /// are not sampled: a cell there fits its plane to the inner surface).
    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        let c = &self.cut;
        let from = out.len();
        self.inner.surface_points(b, lines, out);
        let mut k = from;
        while k < out.len() {
            if (0..3).all(|a| out[k][a] >= c.min[a] && out[k][a] <= c.max[a]) {
                k += 1;
            } else {
                out.swap_remove(k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::Sphere;

    fn ball() -> Box<dyn Solid + Send> {
        Box::new(Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [1, 2, 3],
        })
    }

    #[test]
    fn faces_on_the_scene_box_open() {
        // A cube inside the ball: fitted without margin it is the scene box.
        let clip = Aabb::new([-0.5; 3], [0.5; 3]);
        let frame = Frame::fit(&clip, 0.0).unwrap();
        let c = ClipSolid::new(ball(), clip, &frame).unwrap();
        assert_eq!(c.bounds(), clip);
        assert!(c.cut.min.iter().all(|v| v.is_infinite()));
        assert!(c.cut.max.iter().all(|v| v.is_infinite()));
        // A cell along a face is inside (the builder makes it a boundary term).
        assert_eq!(c.classify(&Aabb::new([0.4, 0.0, 0.0], [0.5, 0.1, 0.1])), Class::Inside);
    }

    #[test]
    fn inner_faces_cut() {
        // A flat slab: only its x faces lie on the scene box.
        let clip = Aabb::new([-0.6, -0.2, -0.6], [0.6, 0.2, 0.6]);
        let frame = Frame::fit(&clip, 0.0).unwrap();
        let c = ClipSolid::new(ball(), clip, &frame).unwrap();
        assert!(c.cut.min[0].is_infinite() && c.cut.max[2].is_infinite());
        assert_eq!(c.cut.max[1], 0.2);
        let on_top = Aabb::new([0.0, 0.15, 0.0], [0.1, 0.25, 0.1]);
        assert_eq!(c.classify(&on_top), Class::Boundary);
        assert_eq!(c.surface(&on_top).normal, [0.0, 1.0, 0.0]);
        assert_eq!(c.surface(&on_top).colour, [1, 2, 3]);
        assert_eq!(c.classify(&Aabb::new([0.0, 0.3, 0.0], [0.1, 0.4, 0.1])), Class::Outside);
        // Away from the faces, the ball's own surface.
        let rim = Aabb::new([0.9, 0.0, 0.3], [1.0, 0.1, 0.4]);
        assert_eq!(c.classify(&rim), Class::Boundary);
        assert!(c.surface(&rim).normal[0] > 0.8);
        // A box that misses the ball.
        assert!(ClipSolid::new(ball(), Aabb::new([2.0; 3], [3.0; 3]), &frame).is_none());
    }
}
