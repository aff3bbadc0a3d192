//! The exact certificate behind `--schedule exact`: a conservative cone
//! over a block of pixel rays, and its *clearance*: a lower bound `Z` of
//! the depth along the cone's axis of every occupied leaf that meets it.
//!
//! Argument (written out in `docs/COHERENCE.md`): every ray of the block
//! lies inside the cone, so none of its points at axial depth below `Z`
//! lies in an occupied leaf. A ray of direction `u` (unit) reaches axial
//! depth `Z` at distance `Z / (axis . u)`; the part of the ray before that
//! is empty, whatever the tree holds there.
//!
//! Conservative in floating point: the cone is widened by [`MARGIN`]
//! integer units (far more than the fixed-point rounding of a ray, 2^-15
//! units) and depths are lowered by the same margin.
//!
//! Not here: pixels (the renderer gives the cone's corner directions).

use octree_core::{CellBox, Child, ROOT_EDGE, Tree};
use octree_trace::Stats;

/// Slack, integer units, by which the cone is widened and distances are
/// lowered.
pub const MARGIN: f64 = 1e-3;

/// A convex cone with apex at the eye, in the integer frame: the points `p`
/// with `n_i . (p - eye) >= 0` for its four side planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    eye: [f64; 3],
    normals: [[f64; 3]; 4],
    /// Unit direction of the mean of the corner directions.
    axis: [f64; 3],
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Cone {
    /// The cone spanned by four corner directions in cyclic order (e.g. the
    /// rays through a pixel rectangle's corners). `None` for non-finite or
    /// degenerate input (directions not spanning a pointed cone).
    pub fn new(eye: [f64; 3], corners: [[f64; 3]; 4]) -> Option<Cone> {
        if eye.iter().chain(corners.iter().flatten()).any(|c| !c.is_finite()) {
            return None;
        }
        let unit = |d: [f64; 3]| {
            let l = dot(d, d).sqrt();
            (l > 0.0).then(|| d.map(|c| c / l))
        };
        let mut c = [[0.0; 3]; 4];
        for k in 0..4 {
            c[k] = unit(corners[k])?;
        }
        let centre = unit([0, 1, 2].map(|a| c.iter().map(|d| d[a]).sum::<f64>()))?;
        let mut normals = [[0.0; 3]; 4];
        for k in 0..4 {
            let mut n = unit(cross(c[k], c[(k + 1) % 4]))?;
            if dot(n, centre) < 0.0 {
                n = n.map(|x| -x);
            }
            // Every corner must lie on the inner side: a convex, pointed cone.
            if c.iter().any(|d| dot(n, *d) < -1e-9) {
                return None;
            }
            normals[k] = n;
        }
        // Pointed: every corner ahead of the eye along the axis.
        if c.iter().any(|d| dot(*d, centre) <= 1e-9) {
            return None;
        }
        Some(Cone {
            eye,
            normals,
            axis: centre,
        })
    }

    /// The unit axis: the direction of the mean of the corner directions.
    pub fn axis(&self) -> [f64; 3] {
        self.axis
    }

    /// Whether the closed box `[lo, hi]` may meet the cone (widened by
    /// [`MARGIN`]). Never false for a box that meets it.
    #[inline]
    pub fn meets(&self, lo: [f64; 3], hi: [f64; 3]) -> bool {
        self.normals.iter().all(|n| {
            // The box corner farthest along n.
            let p = [0, 1, 2].map(|a| if n[a] >= 0.0 { hi[a] } else { lo[a] });
            dot(*n, [p[0] - self.eye[0], p[1] - self.eye[1], p[2] - self.eye[2]]) >= -MARGIN
        })
    }

    /// The least depth along the axis of the closed box `[lo, hi]`, lowered
    /// by [`MARGIN`] (negative for a box behind or around the eye).
    #[inline]
    pub fn depth(&self, lo: [f64; 3], hi: [f64; 3]) -> f64 {
        let p = [0, 1, 2].map(|a| if self.axis[a] >= 0.0 { lo[a] } else { hi[a] });
        dot(self.axis, [p[0] - self.eye[0], p[1] - self.eye[1], p[2] - self.eye[2]]) - MARGIN
    }

    /// The distance along a ray from the eye with unit direction `u` (inside
    /// the cone) at which it reaches axial depth `z`, lowered by
    /// [`MARGIN`]; 0 when `z` is not ahead of the eye.
    #[inline]
    pub fn distance_at_depth(&self, u: [f64; 3], z: f64) -> f64 {
        let c = dot(self.axis, u);
        if z <= MARGIN || c <= 0.0 {
            return 0.0;
        }
        ((z - MARGIN) / c - MARGIN).max(0.0)
    }
}

/// Per-cone constants of the clearance search: every box test is a few
/// multiply-adds of values carried down from the parent.
struct Search<'a> {
    tree: &'a Tree,
    /// Sum of the positive (planes) or negative (axis) components: the
    /// offset, per unit of edge, of the box corner each test uses.
    corner: [f64; 5],
    /// Per child index, per test: the normal (or axis) dotted with the
    /// child's offset bits (`x << 2 | y << 1 | z`).
    offset: [[f64; 5]; 8],
    /// The children by their axial offset, nearest first.
    order: [u8; 8],
    best: f64,
    visited: u64,
}

/// A lower bound of the axial depth ([`Cone::depth`]) of every occupied leaf
/// that meets `cone`, or `f64::INFINITY` when none does: then no ray inside
/// the cone hits anything. Integer units. Front to back with
/// pruning: boxes no nearer than the best bound so far are not opened.
/// `stats.nodes_visited` counts the nodes opened.
pub fn clearance(tree: &Tree, cone: &Cone, stats: &mut Stats) -> f64 {
    let (lo, hi) = bounds(&CellBox::ROOT);
    if !cone.meets(lo, hi) {
        return f64::INFINITY;
    }
    let root_depth = cone.depth(lo, hi);
    let mut dirs = [[0.0; 3]; 5];
    dirs[..4].copy_from_slice(&cone.normals);
    dirs[4] = cone.axis;
    let corner = [0, 1, 2, 3, 4].map(|k| {
        let d = dirs[k];
        let pick = |x: f64| if k < 4 { x.max(0.0) } else { x.min(0.0) };
        pick(d[0]) + pick(d[1]) + pick(d[2])
    });
    let offset = [0u8, 1, 2, 3, 4, 5, 6, 7].map(|c| {
        [0, 1, 2, 3, 4].map(|k| {
            let d = dirs[k];
            d[0] * ((c >> 2) & 1) as f64 + d[1] * ((c >> 1) & 1) as f64 + d[2] * (c & 1) as f64
        })
    });
    let base = [0, 1, 2, 3, 4].map(|k| dot(dirs[k], [-cone.eye[0], -cone.eye[1], -cone.eye[2]]));
    let mut order = [0u8, 1, 2, 3, 4, 5, 6, 7];
    order.sort_by(|&a, &b| offset[a as usize][4].total_cmp(&offset[b as usize][4]));
    let mut s = Search {
        tree,
        corner,
        offset,
        order,
        best: f64::INFINITY,
        visited: 0,
    };
    match tree.root_child() {
        Child::Empty => {}
        Child::Leaf { .. } => s.best = root_depth,
        Child::Node(i) => s.visit(i, ROOT_EDGE as f64, base),
    }
    stats.nodes_visited += s.visited;
    s.best
}

impl Search<'_> {
    /// Open `node`, whose box has edge `edge` and whose lowest corner gives
    /// the values `base` (four plane values, then the axial depth, each of
    /// the corner itself).
    fn visit(&mut self, node: u32, edge: f64, base: [f64; 5]) {
        self.visited += 1;
        let n = *self.tree.node(node);
        let half = edge * 0.5;
        let mask = n.child_mask();
        // The children of one box differ in depth by their offsets only, so
        // `order` (by the axis' offset) is nearest first: stop at the first
        // child no nearer than the best bound.
        let order = self.order;
        for c in order {
            if mask & (1 << c) == 0 {
                continue;
            }
            let o = &self.offset[c as usize];
            let z = base[4] + half * (o[4] + self.corner[4]) - MARGIN;
            if z >= self.best {
                break;
            }
            let v = [
                base[0] + half * o[0],
                base[1] + half * o[1],
                base[2] + half * o[2],
                base[3] + half * o[3],
                base[4] + half * o[4],
            ];
            if (0..4).any(|t| v[t] + half * self.corner[t] < -MARGIN) {
                continue;
            }
            match n.child(c) {
                Child::Empty => {}
                Child::Leaf { .. } => self.best = z,
                Child::Node(j) => self.visit(j, half, v),
            }
        }
    }
}

fn bounds(cell: &CellBox) -> ([f64; 3], [f64; 3]) {
    let o = cell.origin().map(f64::from);
    let e = cell.edge() as f64;
    (o, [o[0] + e, o[1] + e, o[2] + e])
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::{Aabb, BoxSolid, BuildOptions, Form, Frame, build};

    fn cone_towards(eye: [f64; 3], target: [f64; 3], half: f64) -> Cone {
        let f = [0, 1, 2].map(|a| target[a] - eye[a]);
        // Two perpendicular offsets.
        let u = if f[0].abs() < 0.9 {
            cross(f, [1.0, 0.0, 0.0])
        } else {
            cross(f, [0.0, 1.0, 0.0])
        };
        let v = cross(f, u);
        let (lu, lv) = (dot(u, u).sqrt(), dot(v, v).sqrt());
        let fl = dot(f, f).sqrt();
        let c = |su: f64, sv: f64| [0, 1, 2].map(|a| f[a] / fl + su * half * u[a] / lu + sv * half * v[a] / lv);
        Cone::new(eye, [c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)]).expect("valid cone")
    }

    #[test]
    fn clearance_is_a_lower_bound() {
        // A box solid in the unit frame: integer coordinates = world.
        let solid = BoxSolid {
            aabb: Aabb::new([6000.0, 6000.0, 6000.0], [10000.0, 10000.0, 10000.0]),
            colour: [1; 3],
        };
        let opts = BuildOptions {
            depth: 6,
            form: Form::Shell,
            frame: Some(Frame::UNIT),
            ..Default::default()
        };
        let tree = build(&solid, &opts, &|_| {}).expect("builds");
        let eye = [8000.0, 8000.0, -5000.0];
        let cone = cone_towards(eye, [8000.0, 8000.0, 8000.0], 0.01);
        let mut st = Stats::default();
        let z = clearance(&tree, &cone, &mut st);
        // The front face is at z = 6000: depth 11000 from the eye, less the
        // voxel (256 units) the boundary layer starts in.
        assert!(z <= 11000.0 && z > 11000.0 - 300.0, "clearance {z}");
        // A cone pointing away sees nothing.
        let away = cone_towards(eye, [8000.0, 8000.0, -9000.0], 0.01);
        assert_eq!(clearance(&tree, &away, &mut st), f64::INFINITY);
        // Along the axis, distance = depth (less the margins).
        let d = cone.distance_at_depth(cone.axis(), 1000.0);
        assert!((d - 1000.0).abs() < 0.01);
    }

    #[test]
    fn meets_is_conservative() {
        let cone = cone_towards([0.0, 0.0, 0.0], [0.0, 0.0, 100.0], 0.1);
        assert!(cone.meets([-1.0, -1.0, 50.0], [1.0, 1.0, 51.0]));
        assert!(!cone.meets([20.0, 20.0, 50.0], [21.0, 21.0, 51.0]));
        assert!(!cone.meets([-1.0, -1.0, -51.0], [1.0, 1.0, -50.0]), "behind the eye");
        assert!(Cone::new([0.0; 3], [[0.0, 0.0, 1.0]; 4]).is_none(), "degenerate");
    }
}
