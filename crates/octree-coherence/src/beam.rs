//! The exact certificate behind `--schedule exact`: a conservative cone
//! over a block of pixel rays, and the *clearance* of the cone outside a
//! fork box.
//!
//! Argument (written out in `docs/COHERENCE.md`): every ray of the block
//! lies inside the cone. Let `D` be a lower bound of the distance from the
//! eye to every occupied leaf that meets the cone and lies outside the fork
//! box `F`. If a ray restarted in `F` finds a hit whose entry lies nearer
//! than `D`, no leaf outside `F` can come before it (all their points are at
//! least `D` away), and no leaf inside `F` can either (the subtree traversal
//! is front to back): the hit is the full trace's hit. Otherwise the ray is
//! traced again from the root. So the image equals full tracing by
//! construction; only the speed depends on how often the test passes.
//!
//! Conservative in floating point: the cone is widened by [`MARGIN`]
//! integer units (far more than the fixed-point rounding of a ray, 2^-15
//! units) and distances are lowered by the same margin.
//!
//! Not here: pixels (the renderer gives the cone's corner directions).

use octree_core::{CellBox, Child, Tree};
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
        Some(Cone { eye, normals })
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

    /// Distance from the eye to the closed box `[lo, hi]` (0 inside),
    /// lowered by [`MARGIN`].
    #[inline]
    pub fn distance(&self, lo: [f64; 3], hi: [f64; 3]) -> f64 {
        let mut d2 = 0.0;
        for a in 0..3 {
            let e = self.eye[a];
            let g = if e < lo[a] {
                lo[a] - e
            } else if e > hi[a] {
                e - hi[a]
            } else {
                0.0
            };
            d2 += g * g;
        }
        (d2.sqrt() - MARGIN).max(0.0)
    }
}

fn bounds(cell: &CellBox) -> ([f64; 3], [f64; 3]) {
    let o = cell.origin().map(f64::from);
    let e = cell.edge() as f64;
    (o, [o[0] + e, o[1] + e, o[2] + e])
}

/// A lower bound of the distance from the cone's eye to every occupied leaf
/// that meets `cone` and does not lie inside `skip`, or `cap` when there is
/// none nearer than `cap`. Integer units. Front-to-back with pruning: boxes
/// farther than the best bound so far are not opened. `stats.nodes_visited`
/// counts the nodes opened.
pub fn clearance(tree: &Tree, cone: &Cone, skip: Option<CellBox>, cap: f64, stats: &mut Stats) -> f64 {
    let mut best = cap;
    let (lo, hi) = bounds(&CellBox::ROOT);
    if !cone.meets(lo, hi) || cone.distance(lo, hi) >= best {
        return best;
    }
    match tree.root_child() {
        Child::Empty => best,
        Child::Leaf { .. } => {
            if skip == Some(CellBox::ROOT) {
                best
            } else {
                cone.distance(lo, hi).min(best)
            }
        }
        Child::Node(i) => {
            if skip != Some(CellBox::ROOT) {
                visit(tree, cone, skip, i, CellBox::ROOT, &mut best, stats);
            }
            best
        }
    }
}

fn visit(tree: &Tree, cone: &Cone, skip: Option<CellBox>, node: u32, cell: CellBox, best: &mut f64, stats: &mut Stats) {
    stats.nodes_visited += 1;
    let n = tree.node(node);
    // Children that may matter, nearest first.
    let mut kids: [(f64, u8); 8] = [(0.0, 0); 8];
    let mut k = 0;
    for c in 0..8u8 {
        if n.child_mask() & (1 << c) == 0 {
            continue;
        }
        let child = cell.child(c);
        if Some(child) == skip {
            continue;
        }
        let (lo, hi) = bounds(&child);
        if !cone.meets(lo, hi) {
            continue;
        }
        let d = cone.distance(lo, hi);
        if d < *best {
            kids[k] = (d, c);
            k += 1;
        }
    }
    let kids = &mut kids[..k];
    kids.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for &(d, c) in kids.iter() {
        if d >= *best {
            break;
        }
        match n.child(c) {
            Child::Empty => {}
            Child::Leaf { .. } => *best = best.min(d),
            Child::Node(j) => visit(tree, cone, skip, j, cell.child(c), best, stats),
        }
    }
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
    fn clearance_is_a_lower_bound_and_skip_hides_the_box() {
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
        let d = clearance(&tree, &cone, None, f64::INFINITY, &mut st);
        // The front face is at z = 6000: distance 11000 from the eye, less the
        // voxel the boundary layer starts in.
        assert!(d <= 11000.0 && d > 11000.0 - 300.0, "clearance {d}");
        // A cone pointing away sees nothing.
        let away = cone_towards(eye, [8000.0, 8000.0, -9000.0], 0.01);
        assert_eq!(clearance(&tree, &away, None, 1e9, &mut st), 1e9);
        // Skipping the root hides everything.
        assert_eq!(clearance(&tree, &cone, Some(CellBox::ROOT), 1e9, &mut st), 1e9);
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
