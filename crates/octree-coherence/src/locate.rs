//! Point location with a cached branch: the deepest node whose box holds a
//! point, found by descending from the deepest node the previous point
//! shared. The exact schedule's per-pixel restart node.
//!
//! Consecutive pixels of a block ask for nearby points, so most queries
//! start a level or two above the answer: the common depth of two points is
//! read off the leading zeros of their coordinates' XOR.
//!
//! Not here: rays (the caller picks the point), certificates (`beam`).

use octree_core::{CellBox, Child, MAX_DEPTH, ROOT_EDGE, Tree, child_index_at};
use octree_trace::Resume;

/// Depths that can hold a node, `0..MAX_DEPTH` (a node at `MAX_DEPTH - 1`
/// has unit voxels for children): the entries of the located branch. (The
/// traversal's own branch, `octree_trace`'s `BRANCH`, has one entry more.)
const NODE_DEPTHS: usize = MAX_DEPTH as usize;

/// The branch of nodes holding the last point located.
#[derive(Clone, Debug)]
pub struct Locator<'a> {
    tree: &'a Tree,
    nodes: [u32; NODE_DEPTHS],
    cells: [CellBox; NODE_DEPTHS],
    /// Valid entries of `nodes` / `cells` (0: the root is not a node).
    len: usize,
    /// The last point, integer units (each below `ROOT_EDGE`).
    last: [u32; 3],
    /// Node loads made so far (descent steps), for the statistics.
    steps: u64,
}

impl<'a> Locator<'a> {
    /// A locator for `tree`, with an empty cache.
    pub fn new(tree: &'a Tree) -> Locator<'a> {
        let mut l = Locator {
            tree,
            nodes: [0; NODE_DEPTHS],
            cells: [CellBox::ROOT; NODE_DEPTHS],
            len: 0,
            last: [0; 3],
            steps: 0,
        };
        if let Child::Node(i) = tree.root_child() {
            l.nodes[0] = i;
            l.len = 1;
            l.descend(0);
        }
        l
    }

    /// Locate the integer point `q` (coordinates `< ROOT_EDGE`): afterwards
    /// [`Locator::depth`] is the depth of the deepest node whose box holds
    /// `q` and [`Locator::node`] gives the nodes on the way.
    /// O(levels below the depth shared with the previous point).
    pub fn locate(&mut self, q: [u32; 3]) {
        debug_assert!(q.iter().all(|&c| c < ROOT_EDGE));
        if self.len == 0 {
            return;
        }
        // Depth down to which q's cells equal the last point's.
        let diff = (q[0] ^ self.last[0]) | (q[1] ^ self.last[1]) | (q[2] ^ self.last[2]);
        let common = if diff == 0 {
            MAX_DEPTH as usize
        } else {
            (diff.leading_zeros() as usize).saturating_sub(32 - MAX_DEPTH as usize)
        };
        self.last = q;
        let from = common.min(self.len - 1);
        self.descend(from);
    }

    /// Descend from the node at depth `from` towards `self.last`.
    fn descend(&mut self, from: usize) {
        let q = self.last;
        let mut d = from;
        loop {
            self.steps += 1;
            let n = self.tree.node(self.nodes[d]);
            let c = child_index_at(q, d as u8);
            match n.child(c) {
                Child::Node(j) if d + 1 < NODE_DEPTHS => {
                    self.nodes[d + 1] = j;
                    self.cells[d + 1] = self.cells[d].child(c);
                    d += 1;
                }
                _ => break,
            }
        }
        self.len = d + 1;
    }

    /// Depth of the deepest node holding the last point; `None` when the
    /// root is not a node (an empty tree or a single leaf).
    pub fn depth(&self) -> Option<usize> {
        self.len.checked_sub(1)
    }

    /// The node at depth `d` (at most [`Locator::depth`]) of the branch to
    /// the last point, and its box.
    pub fn node(&self, d: usize) -> (u32, CellBox) {
        assert!(d < self.len, "depth {d} is below the located branch");
        (self.nodes[d], self.cells[d])
    }

    /// Locate `p` (integer units) when it lies inside the root cube by more
    /// than `inset` and the root is a node; its integer cell.
    fn locate_inside(&mut self, p: [f64; 3], inset: f64) -> Option<[u32; 3]> {
        let edge = ROOT_EDGE as f64;
        if self.len == 0 || !p.iter().all(|&x| x > inset && x < edge - inset) {
            return None;
        }
        let q = p.map(|x| x as u32);
        self.locate(q);
        Some(q)
    }

    /// Locate the point `p` (integer units) and describe it for
    /// `octree_trace::Start::Resume`: the branch of nodes holding it, and the
    /// depth from which on `p` lies within `margin` of a split plane (so
    /// that the child holding it is not certain). `None` when `p` is not
    /// inside the root cube by more than `margin`, or the root is not a node.
    pub fn resume_at(&mut self, p: [f64; 3], margin: f64) -> Option<Resume<'_>> {
        let q = self.locate_inside(p, margin)?;
        // The split planes of the boxes at depths 0..=k are the multiples of
        // 2^(13 - k) inside the cube: a coordinate within the margin of the
        // integer n is uncertain from depth 13 - trailing_zeros(n) on.
        let mut robust = MAX_DEPTH as usize;
        for &x in &p {
            // The nearest integer (x > 0, so truncation after adding a half;
            // no libm call on the per-pixel path).
            let n = (x + 0.5) as u32;
            if (x - n as f64).abs() <= margin {
                let tz = n.trailing_zeros().min(MAX_DEPTH as u32 - 1) as usize;
                robust = robust.min(MAX_DEPTH as usize - 1 - tz);
            }
        }
        Some(Resume {
            nodes: &self.nodes[..self.len],
            cells: &self.cells[..self.len],
            point: q,
            robust,
        })
    }

    /// Locate `p` for a ray that enters the cube just before it: the
    /// caller guarantees that every point of the (fixed-point) ray inside
    /// the root cube before `p` lies within `spread[a]` of `p` on each axis
    /// `a` (`spread` covers the fixed-point rounding too). No certificate is
    /// needed then: at the depths whose split planes stay clear of that box
    /// around `p`, every such point lies in the child holding `p`, so no
    /// earlier child is crossed at all, and the branch is cut at the first
    /// depth with a split plane inside it, where the resume walks every
    /// crossed child (its box holds all of those points). `None` when `p` is
    /// not inside the root cube by more than `inset`, or the root is not a
    /// node.
    pub fn resume_near_entry(&mut self, p: [f64; 3], spread: [f64; 3], inset: f64) -> Option<Resume<'_>> {
        let q = self.locate_inside(p, inset)?;
        let edge = ROOT_EDGE as f64;
        // The coarsest split plane in [x - s, x + s]: the highest bit in
        // which the integer cells of the two ends differ (an end on a plane
        // counts as crossing it: the cells are taken after flooring).
        let mut robust = MAX_DEPTH as usize;
        for a in 0..3 {
            let lo = (p[a] - spread[a]).max(0.0) as u32;
            let hi = ((p[a] + spread[a]).min(edge - 1.0)) as u32;
            let diff = lo ^ hi;
            if diff != 0 {
                let bit = 31 - diff.leading_zeros() as usize;
                robust = robust.min(MAX_DEPTH as usize - 1 - bit.min(MAX_DEPTH as usize - 1));
            }
        }
        let len = self.len.min(robust + 1);
        Some(Resume {
            nodes: &self.nodes[..len],
            cells: &self.cells[..len],
            point: q,
            robust,
        })
    }

    /// Node loads so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

/// For the ray `eye + t u` (integer frame, `u` unit), a point `P` just
/// inside the root cube after the ray enters it, and the spread around `P`
/// (per axis) that holds every point of the fixed-point ray inside the cube
/// before `P` ([`Locator::resume_near_entry`]'s premise). `None` when the
/// ray misses the cube. The entry face is the axis whose slab the ray
/// enters last; `P` lies `4 * MARGIN` inside it along that axis, so every
/// earlier point inside the cube lies within that depth of the face, and
/// along the line within it times the slope on each other axis; the
/// fixed-point line's offset (half a tick, far below `MARGIN`) is covered
/// by two margins more.
pub fn entry_point(eye: [f64; 3], u: [f64; 3]) -> Option<([f64; 3], [f64; 3])> {
    let margin = crate::beam::MARGIN;
    let n = octree_core::ROOT_EDGE as f64;
    let (mut t_in, mut t_out, mut face) = (0.0f64, f64::INFINITY, None);
    for a in 0..3 {
        if u[a] == 0.0 {
            if !(eye[a] > 0.0 && eye[a] < n) {
                return None;
            }
            continue;
        }
        let (x, y) = ((0.0 - eye[a]) / u[a], (n - eye[a]) / u[a]);
        let (x, y) = if x <= y { (x, y) } else { (y, x) };
        if x > t_in {
            t_in = x;
            face = Some(a);
        }
        t_out = t_out.min(y);
    }
    // The eye inside the cube (no entry face) is the certificate's case.
    let a0 = face?;
    let depth = 4.0 * margin;
    let t = t_in + depth / u[a0].abs();
    if t >= t_out {
        return None;
    }
    let p = [0, 1, 2].map(|a| eye[a] + t * u[a]);
    let along = depth + 2.0 * margin;
    let spread = [0, 1, 2].map(|a| along * u[a].abs() / u[a0].abs() + 2.0 * margin);
    Some((p, spread))
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::{BuildOptions, Form, Frame, NodeKind, Sphere, build};
    use octree_trace::testing::tree_from_leaves;
    use octree_trace::{IndexRay, Query, Start, Stats, trace};

    /// A ray that enters the cube a hair before a split plane, crosses it
    /// before its point `P` (4 margins in) and has its first hit in the
    /// voxel it clips before the plane: the resume at the entry finds that
    /// voxel, because the spread around `P` cuts the branch above the
    /// plane's depth. Without the spread the voxel is skipped (the test
    /// shows the spread is needed), and the ray's later hit is returned.
    #[test]
    fn resume_near_entry_walks_the_cells_between_entry_and_p() {
        let n = ROOT_EDGE;
        let depth = 9;
        let v = n >> depth; // voxel edge, 32 units
        let mid = n / 2;
        let z = 5000 / v * v;
        // A: the voxel at the +x face just below y = mid; B: one further
        // along the ray, past the plane.
        let a = CellBox::from_cell([n / v - 1, mid / v - 1, z / v], depth).expect("cell");
        let b = CellBox::from_cell([n / v - 40, mid / v + 12, z / v], depth).expect("cell");
        let tree = tree_from_leaves(
            depth,
            Form::Shell,
            &[(a, NodeKind::BoundaryVoxel), (b, NodeKind::BoundaryVoxel)],
        );
        for (eps, slope) in [(0.0005, 0.3), (0.002, 0.9), (0.0001, 0.05)] {
            let y0 = mid as f64 - eps;
            let zc = z as f64 + v as f64 / 2.0;
            // Enter the face x = n at (y0, zc), travelling -x and +y.
            let len = (1.0f64 + slope * slope).sqrt();
            let u = [-1.0 / len, slope / len, 0.0];
            let eye = [n as f64 + 50.0, y0 - 50.0 * slope, zc];
            let ray = IndexRay::from_float(eye, u).expect("ray");
            let want = trace(&tree, &ray, &mut Stats::default()).expect("hits A");
            assert_eq!(want.cell, a, "the fixed-point ray clips A first");
            let (p, spread) = entry_point(eye, u).expect("enters the cube");
            assert!(p[1] > mid as f64, "P lies past the plane");
            let mut loc = Locator::new(&tree);
            let at = loc
                .resume_near_entry(p, spread, crate::beam::MARGIN)
                .expect("P is inside");
            let got = Query::new()
                .start(Start::Resume(at))
                .run(&tree, &ray, &mut Stats::default());
            assert_eq!(got, Some(want), "eps {eps} slope {slope}");
            // Without the spread the branch is not cut: A is skipped.
            let at0 = loc
                .resume_near_entry(p, [0.0; 3], crate::beam::MARGIN)
                .expect("P is inside");
            let wrong = Query::new()
                .start(Start::Resume(at0))
                .run(&tree, &ray, &mut Stats::default());
            assert_ne!(wrong.map(|h| h.cell), Some(a), "eps {eps}: the spread is what finds A");
        }
    }

    /// Brute force: the deepest node whose box holds `q`.
    fn brute(tree: &Tree, q: [u32; 3]) -> usize {
        let Child::Node(mut i) = tree.root_child() else {
            return usize::MAX;
        };
        let mut cell = CellBox::ROOT;
        let mut d = 0;
        loop {
            let e = cell.edge() / 2;
            let o = cell.origin();
            let c = (0..3).fold(0u8, |acc, a| acc << 1 | (q[a] >= o[a] + e) as u8);
            match tree.node(i).child(c) {
                Child::Node(j) => {
                    i = j;
                    cell = cell.child(c);
                    d += 1;
                }
                _ => return d,
            }
        }
    }

    #[test]
    fn cached_location_equals_brute_force() {
        let s = Sphere {
            centre: [8192.0; 3],
            radius: 5000.0,
            colour: [1; 3],
        };
        let opts = BuildOptions {
            depth: 8,
            form: Form::Shell,
            frame: Some(Frame::UNIT),
            ..Default::default()
        };
        let tree = build(&s, &opts, &|_| {}).expect("builds");
        let mut loc = Locator::new(&tree);
        let mut x = 12345u64;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut q = [3000u32, 8192, 8000];
        for k in 0..20_000 {
            // Mostly small steps (as pixels make), sometimes a jump.
            if k % 97 == 0 {
                q = [0, 1, 2].map(|_| (rnd() % ROOT_EDGE as u64) as u32);
            } else {
                let a = (rnd() % 3) as usize;
                q[a] = (q[a] as i64 + (rnd() % 129) as i64 - 64).clamp(0, ROOT_EDGE as i64 - 1) as u32;
            }
            loc.locate(q);
            let d = loc.depth().expect("the root is a node");
            assert_eq!(d, brute(&tree, q), "at {q:?}");
            let (_, cell) = loc.node(d);
            let (o, e) = (cell.origin(), cell.edge());
            assert!((0..3).all(|a| q[a] >= o[a] && q[a] < o[a] + e));
        }
        assert!(loc.steps() < 20_000 * 4, "the cache works: {} steps", loc.steps());
    }
}
