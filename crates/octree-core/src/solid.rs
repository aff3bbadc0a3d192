//! Solids: the [`Solid`] trait the builder takes (classify a box
//! conservatively, describe the surface in it), and the exact solids for
//! tests and examples: sphere, axis-aligned box, and their union.
//!
//! Not here: the builder (`build`); data-driven sources (fields, molecules,
//! terrain) live in `octree-sources`.

use crate::frame::Aabb;

/// How a solid sees a closed cell box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// The box does not meet the solid's interior.
    Outside,
    /// The closed box lies strictly inside the solid: it does not touch the
    /// surface.
    Inside,
    /// Anything else, or not known: the builder subdivides.
    Boundary,
}

/// Attributes of the surface inside a boundary cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// Outward unit normal.
    pub normal: [f32; 3],
    /// Colour.
    pub colour: [u8; 3],
}

/// Anything that can classify a box conservatively and describe its surface.
///
/// Contract: `classify` may answer `Boundary` when unsure, but `Outside` and
/// `Inside` must be true; and it must be monotone (a box inside an `Outside`
/// box is `Outside`, inside an `Inside` box is `Inside`).
pub trait Solid: Sync {
    /// World bounds of the solid (used to fit the frame).
    fn bounds(&self) -> Aabb;
    /// Classify a closed world box.
    fn classify(&self, b: &Aabb) -> Class;
    /// Normal and colour of the surface in a boundary box.
    fn surface(&self, b: &Aabb) -> Surface;
    /// A local depth limit below the build depth (for scenes that mix
    /// depths, such as terrain and buildings); `None` keeps the build depth.
    fn depth_limit(&self, _b: &Aabb) -> Option<u8> {
        None
    }
    /// Append points of the solid's surface that lie in the closed box `b`
    /// (a boundary leaf's cell), for fitting the surface channel's plane
    /// (`crate::surface`); called only when a scene asks for that channel.
    /// The points are where the surface crosses the `lines x lines` grid of
    /// axis-aligned lines along each axis of `surface::sample_lines`. A
    /// solid that appends nothing leaves the cell without a plane: its hit
    /// stays the cell's entry.
    fn surface_points(&self, _b: &Aabb, _lines: usize, _out: &mut Vec<[f64; 3]>) {}
}

/// A ball with a constant colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre, world units.
    pub centre: [f64; 3],
    /// Radius, world units.
    pub radius: f64,
    /// Colour.
    pub colour: [u8; 3],
}

impl Sphere {
    /// Squared distances from the centre to the nearest and farthest points
    /// of a closed box.
    pub fn dist2_range(&self, b: &Aabb) -> (f64, f64) {
        let mut near = 0.0;
        let mut far = 0.0;
        for a in 0..3 {
            let c = self.centre[a];
            let d_near = if c < b.min[a] {
                b.min[a] - c
            } else if c > b.max[a] {
                c - b.max[a]
            } else {
                0.0
            };
            let d_far = (c - b.min[a]).abs().max((b.max[a] - c).abs());
            near += d_near * d_near;
            far += d_far * d_far;
        }
        (near, far)
    }
}

impl Solid for Sphere {
    fn bounds(&self) -> Aabb {
        let r = self.radius;
        let c = self.centre;
        Aabb::new([c[0] - r, c[1] - r, c[2] - r], [c[0] + r, c[1] + r, c[2] + r])
    }

    fn classify(&self, b: &Aabb) -> Class {
        let (near, far) = self.dist2_range(b);
        let r2 = self.radius * self.radius;
        if near >= r2 {
            Class::Outside
        } else if far < r2 {
            Class::Inside
        } else {
            Class::Boundary
        }
    }

    fn surface(&self, b: &Aabb) -> Surface {
        let mut n = [0.0f64; 3];
        for (a, v) in n.iter_mut().enumerate() {
            *v = (b.min[a] + b.max[a]) * 0.5 - self.centre[a];
        }
        Surface {
            normal: normalise(n),
            colour: self.colour,
        }
    }

    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        crate::surface::sphere_points(b, lines, self.centre, self.radius, |_| true, out);
    }
}

/// An axis-aligned box solid with a constant colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxSolid {
    /// The box, world units.
    pub aabb: Aabb,
    /// Colour.
    pub colour: [u8; 3],
}

impl Solid for BoxSolid {
    fn bounds(&self) -> Aabb {
        self.aabb
    }

    fn classify(&self, b: &Aabb) -> Class {
        let s = &self.aabb;
        if (0..3).any(|a| b.max[a] <= s.min[a] || b.min[a] >= s.max[a]) {
            Class::Outside
        } else if (0..3).all(|a| b.min[a] > s.min[a] && b.max[a] < s.max[a]) {
            Class::Inside
        } else {
            Class::Boundary
        }
    }

    fn surface(&self, b: &Aabb) -> Surface {
        // The face nearest to the cell centre gives the normal.
        let s = &self.aabb;
        let mut best = (f64::INFINITY, [0.0f64; 3]);
        for a in 0..3 {
            let c = (b.min[a] + b.max[a]) * 0.5;
            for (d, sign) in [(c - s.min[a], -1.0), (s.max[a] - c, 1.0)] {
                if d.abs() < best.0 {
                    let mut n = [0.0; 3];
                    n[a] = sign;
                    best = (d.abs(), n);
                }
            }
        }
        Surface {
            normal: best.1.map(|v| v as f32),
            colour: self.colour,
        }
    }

    /// Where the sample lines cross the box's faces (within the faces).
    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        let s = &self.aabb;
        for (axis, st, en) in crate::surface::sample_lines(b.min, b.max, lines) {
            let on_face = (0..3)
                .filter(|&k| k != axis)
                .all(|k| st[k] >= s.min[k] && st[k] <= s.max[k]);
            if !on_face {
                continue;
            }
            for x in [s.min[axis], s.max[axis]] {
                if x >= st[axis] && x <= en[axis] {
                    let mut p = st;
                    p[axis] = x;
                    out.push(p);
                }
            }
        }
    }
}

/// The union of several solids. Classification is conservative: `Inside`
/// when one member holds the box, `Outside` when all miss it.
///
/// A union of more than [`Union::INDEXED_FROM`] members indexes them by
/// their bounds (`member_index`), so that a box is tested against the
/// members near it only; the answers are the same.
pub struct Union {
    members: Vec<Box<dyn Solid + Send>>,
    index: Option<crate::member_index::MemberIndex>,
}

impl Union {
    /// Unions of more members than this get a spatial index.
    pub const INDEXED_FROM: usize = 8;

    /// A union; `None` if `members` is empty.
    pub fn new(members: Vec<Box<dyn Solid + Send>>) -> Option<Union> {
        let index = (members.len() > Self::INDEXED_FROM).then(|| crate::member_index::MemberIndex::new(&members));
        (!members.is_empty()).then_some(Union { members, index })
    }

    /// The members that may meet `b`, in member order.
    fn near(&self, b: &Aabb) -> crate::member_index::Near {
        use crate::member_index::Near;
        match &self.index {
            None => Near::All(0..self.members.len()),
            Some(ix) => {
                let mut v = Vec::new();
                ix.candidates(b, &mut v);
                Near::Listed(v.into_iter())
            }
        }
    }
}

impl Solid for Union {
    fn bounds(&self) -> Aabb {
        let mut min = [f64::INFINITY; 3];
        let mut max = [f64::NEG_INFINITY; 3];
        for m in &self.members {
            let b = m.bounds();
            for a in 0..3 {
                min[a] = min[a].min(b.min[a]);
                max[a] = max[a].max(b.max[a]);
            }
        }
        Aabb::new(min, max)
    }

    fn classify(&self, b: &Aabb) -> Class {
        let mut all_out = true;
        for i in self.near(b) {
            match self.members[i].classify(b) {
                Class::Inside => return Class::Inside,
                Class::Boundary => all_out = false,
                Class::Outside => {}
            }
        }
        if all_out { Class::Outside } else { Class::Boundary }
    }

    fn surface(&self, b: &Aabb) -> Surface {
        // The first member (in member order) that holds the box: the builder
        // asks this for full cells too (boundary terms take their colour from
        // it). Else the first whose surface passes through the box. One
        // classification per member, as in `classify`.
        let mut first_boundary = None;
        for m in self.near(b).map(|i| &self.members[i]) {
            match m.classify(b) {
                Class::Inside => return m.surface(b),
                Class::Boundary if first_boundary.is_none() => first_boundary = Some(m),
                _ => {}
            }
        }
        first_boundary.unwrap_or(&self.members[0]).surface(b)
    }

    /// The members' points that lie in no other member's interior (told by
    /// classifying a tiny box around the point).
    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        let live: Vec<usize> = self
            .near(b)
            .filter(|&i| self.members[i].classify(b) == Class::Boundary)
            .collect();
        let eps = 1e-9 * (b.max[0] - b.min[0]);
        let mut mine = Vec::new();
        for &i in &live {
            mine.clear();
            self.members[i].surface_points(b, lines, &mut mine);
            for &p in &mine {
                let tiny = Aabb::new(p.map(|c| c - eps), p.map(|c| c + eps));
                if !self
                    .near(&tiny)
                    .any(|j| j != i && self.members[j].classify(&tiny) == Class::Inside)
                {
                    out.push(p);
                }
            }
        }
    }

    fn depth_limit(&self, b: &Aabb) -> Option<u8> {
        // Only members that meet the box bound its depth, and one that meets
        // it without a limit of its own keeps the build depth (`None` is the
        // deepest). Most unions have no limits at all: skip the classifying.
        if self.near(b).all(|i| self.members[i].depth_limit(b).is_none()) {
            return None;
        }
        let mut limit = None;
        for m in self.near(b).map(|i| &self.members[i]) {
            if m.classify(b) == Class::Outside {
                continue;
            }
            let d = m.depth_limit(b)?;
            limit = Some(limit.map_or(d, |l: u8| l.max(d)));
        }
        limit
    }
}

/// Unit vector along `v` as `f32` (+Z for a zero vector).
pub fn normalise(v: [f64; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        v.map(|c| (c / l) as f32)
    } else {
        [0.0, 0.0, 1.0]
    }
}
