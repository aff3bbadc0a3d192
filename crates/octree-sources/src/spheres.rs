//! A union of balls with a bounding-volume hierarchy: the solid behind
//! molecules and explicit sphere lists.
//!
//! Classification is exact for single balls and conservative for the union:
//! `Inside` when one ball holds the whole box, `Outside` when no ball meets
//! its interior. A box covered only by several balls together stays
//! `Boundary` (at the build depth that is at most a thin seam deep inside).
//!
//! Not here: reading files (see `pdb`).

use octree_core::{Aabb, Class, Solid, Surface};

use crate::error::{Error, ErrorKind};

/// One ball of a [`SphereSet`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    /// Centre, world units.
    pub centre: [f64; 3],
    /// Radius, world units (> 0).
    pub radius: f64,
    /// Colour of its surface.
    pub colour: [u8; 3],
}

/// A node of the hierarchy: a leaf when `count > 0` (balls
/// `order[first..first + count]`), otherwise an inner node whose children are
/// nodes `first` and `first + 1`.
#[derive(Clone, Copy, Debug)]
struct BvhNode {
    aabb: Aabb,
    first: u32,
    count: u32,
}

/// Pending nodes of a depth-first walk, without allocation. Median splits
/// keep the hierarchy at most `log2(n / LEAF_SIZE) + 2` levels deep, and the
/// walk holds at most one pending node per level plus one.
struct NodeStack {
    items: [u32; 64],
    len: usize,
}

impl NodeStack {
    /// A stack holding the root.
    fn root() -> NodeStack {
        NodeStack { items: [0; 64], len: 1 }
    }

    fn push(&mut self, n: u32) {
        debug_assert!(self.len < self.items.len(), "hierarchy deeper than 63 levels");
        self.items[self.len] = n;
        self.len += 1;
    }

    fn pop(&mut self) -> Option<usize> {
        self.len = self.len.checked_sub(1)?;
        Some(self.items[self.len] as usize)
    }
}

/// Most balls in one leaf of the hierarchy.
const LEAF_SIZE: usize = 4;

/// The union of a non-empty set of balls.
///
/// Invariants (enforced by [`SphereSet::new`]): at least one ball; every
/// centre finite and every radius finite and positive; node 0 is the root and
/// every node's box holds all of its balls.
#[derive(Clone, Debug)]
pub struct SphereSet {
    balls: Vec<Ball>,
    order: Vec<u32>,
    nodes: Vec<BvhNode>,
    max_radius: f64,
    min_radius: f64,
}

impl SphereSet {
    /// The union of `balls`, with its hierarchy. O(n log n).
    ///
    /// # Errors
    /// `ErrorKind::Empty` for no balls, `ErrorKind::Options` for a non-finite
    /// centre or a radius that is not finite and positive (naming the ball).
    pub fn new(balls: Vec<Ball>) -> Result<SphereSet, Error> {
        const NAME: &str = "<spheres>";
        if balls.is_empty() {
            return Err(Error::new(NAME, ErrorKind::Empty("no spheres".into())));
        }
        for (i, b) in balls.iter().enumerate() {
            if !(b.centre.iter().all(|c| c.is_finite()) && b.radius.is_finite() && b.radius > 0.0) {
                return Err(Error::new(
                    NAME,
                    ErrorKind::Options(format!("sphere {i}: centre {:?}, radius {}", b.centre, b.radius)),
                ));
            }
        }
        let max_radius = balls.iter().map(|b| b.radius).fold(0.0, f64::max);
        let min_radius = balls.iter().map(|b| b.radius).fold(f64::INFINITY, f64::min);
        let mut set = SphereSet {
            order: (0..balls.len() as u32).collect(),
            balls,
            nodes: Vec::new(),
            max_radius,
            min_radius,
        };
        set.nodes.push(BvhNode {
            aabb: Aabb::new([0.0; 3], [0.0; 3]),
            first: 0,
            count: 0,
        });
        let n = set.balls.len();
        set.split(0, 0, n);
        Ok(set)
    }

    /// The balls, in the order given.
    pub fn balls(&self) -> &[Ball] {
        &self.balls
    }

    /// The first point where the ray `o + t d` (`d` of unit length, `t >= 0`)
    /// meets the union: the distance `t` and the outward unit normal of the
    /// ball hit there. A ray starting inside a ball hits at `t = 0`. O(log n)
    /// typical, no allocation.
    pub fn first_hit(&self, o: [f64; 3], d: [f64; 3]) -> Option<(f64, [f64; 3])> {
        let inv = d.map(|c| 1.0 / c);
        let mut best_t = f64::INFINITY;
        let mut best_i = usize::MAX;
        let mut stack = NodeStack::root();
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            match slab_entry(&node.aabb, o, inv) {
                Some(t) if t < best_t => {}
                _ => continue,
            }
            if node.count > 0 {
                for &i in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    if let Some(t) = ball_hit(&self.balls[i as usize], o, d)
                        && t < best_t
                    {
                        best_t = t;
                        best_i = i as usize;
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
        (best_i != usize::MAX).then(|| {
            let c = self.balls[best_i].centre;
            let p = [0, 1, 2].map(|a| o[a] + best_t * d[a] - c[a]);
            let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt().max(1e-300);
            (best_t, p.map(|x| x / l))
        })
    }

    /// The smallest signed distance `|p - c| - r` over the balls, and the
    /// outward unit normal at `p` of the ball that gives it (the normal the
    /// builder stores for a boundary cell centred at `p`).
    pub fn nearest_surface(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let (i, sd) = self.nearest(p);
        let c = self.balls[i].centre;
        let v = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        (sd, if l > 0.0 { v.map(|x| x / l) } else { [0.0, 0.0, 1.0] })
    }

    /// Call `f` on every ball in a leaf of the hierarchy whose box meets
    /// `b`, until it returns `Some`; that value, or `None` after the last.
    fn each_leaf_ball<T>(&self, b: &Aabb, mut f: impl FnMut(&Ball) -> Option<T>) -> Option<T> {
        let mut stack = NodeStack::root();
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            if !boxes_overlap(&node.aabb, b) {
                continue;
            }
            if node.count == 0 {
                stack.push(node.first);
                stack.push(node.first + 1);
                continue;
            }
            for &i in &self.order[node.first as usize..(node.first + node.count) as usize] {
                if let Some(t) = f(&self.balls[i as usize]) {
                    return Some(t);
                }
            }
        }
        None
    }

    fn ball_box(b: &Ball) -> Aabb {
        let r = b.radius;
        let c = b.centre;
        Aabb::new([c[0] - r, c[1] - r, c[2] - r], [c[0] + r, c[1] + r, c[2] + r])
    }

    /// Fill node `node` with balls `order[lo..hi]`, splitting at the median
    /// of the longest axis of their centres.
    fn split(&mut self, node: usize, lo: usize, hi: usize) {
        let mut aabb = Self::ball_box(&self.balls[self.order[lo] as usize]);
        let mut cmin = [f64::INFINITY; 3];
        let mut cmax = [f64::NEG_INFINITY; 3];
        for &i in &self.order[lo..hi] {
            let b = &self.balls[i as usize];
            let bb = Self::ball_box(b);
            for a in 0..3 {
                aabb.min[a] = aabb.min[a].min(bb.min[a]);
                aabb.max[a] = aabb.max[a].max(bb.max[a]);
                cmin[a] = cmin[a].min(b.centre[a]);
                cmax[a] = cmax[a].max(b.centre[a]);
            }
        }
        self.nodes[node].aabb = aabb;
        if hi - lo <= LEAF_SIZE {
            self.nodes[node].first = lo as u32;
            self.nodes[node].count = (hi - lo) as u32;
            return;
        }
        let axis = (0..3)
            .max_by(|&a, &b| (cmax[a] - cmin[a]).total_cmp(&(cmax[b] - cmin[b])))
            .unwrap_or(0);
        let mid = (lo + hi) / 2;
        let balls = &self.balls;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&i, &j| {
            balls[i as usize].centre[axis].total_cmp(&balls[j as usize].centre[axis])
        });
        let left = self.nodes.len();
        let blank = self.nodes[node];
        self.nodes.push(blank);
        self.nodes.push(blank);
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        self.split(left, lo, mid);
        self.split(left + 1, mid, hi);
    }

    /// The ball whose surface is nearest to `p` in the signed sense
    /// (`|p - c| - r` smallest), with that signed distance.
    fn nearest(&self, p: [f64; 3]) -> (usize, f64) {
        let mut best = (self.order[0] as usize, f64::INFINITY);
        let mut stack = NodeStack::root();
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            if self.lower_bound(&node, p) >= best.1 {
                continue;
            }
            if node.count > 0 {
                for &i in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    let b = &self.balls[i as usize];
                    let sd = dist(p, b.centre) - b.radius;
                    if sd < best.1 {
                        best = (i as usize, sd);
                    }
                }
            } else {
                // The nearer child goes on top, so it is searched first and
                // tightens `best` before the other is tested.
                let (a, b) = (node.first, node.first + 1);
                let (la, lb) = (
                    self.lower_bound(&self.nodes[a as usize], p),
                    self.lower_bound(&self.nodes[b as usize], p),
                );
                if la <= lb {
                    stack.push(b);
                    stack.push(a);
                } else {
                    stack.push(a);
                    stack.push(b);
                }
            }
        }
        best
    }

    /// A lower bound on `|p - c| - r` over the balls of `node`: every ball
    /// lies in the node's box, and every centre in that box shrunk by the
    /// smallest radius.
    fn lower_bound(&self, node: &BvhNode, p: [f64; 3]) -> f64 {
        // Outside the box p is outside every ball, at least this far from each;
        // inside it, p may be inside a ball and that bound says nothing.
        let d = box_dist(&node.aabb, p);
        let outside = if d > 0.0 { d } else { f64::NEG_INFINITY };
        let r = self.min_radius;
        let centres = Aabb::new(node.aabb.min.map(|v| v + r), node.aabb.max.map(|v| v - r));
        outside.max(box_dist(&centres, p) - self.max_radius)
    }
}

fn dist(p: [f64; 3], q: [f64; 3]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// Euclidean distance from `p` to a closed box (0 inside).
fn box_dist(b: &Aabb, p: [f64; 3]) -> f64 {
    let mut s = 0.0;
    for a in 0..3 {
        let d = (b.min[a] - p[a]).max(p[a] - b.max[a]).max(0.0);
        s += d * d;
    }
    s.sqrt()
}

/// Squared distances from `c` to the nearest and farthest points of `b`.
fn dist2_range(c: [f64; 3], b: &Aabb) -> (f64, f64) {
    let mut near = 0.0;
    let mut far = 0.0;
    for a in 0..3 {
        let dn = (b.min[a] - c[a]).max(c[a] - b.max[a]).max(0.0);
        let df = (c[a] - b.min[a]).abs().max((b.max[a] - c[a]).abs());
        near += dn * dn;
        far += df * df;
    }
    (near, far)
}

fn boxes_overlap(a: &Aabb, b: &Aabb) -> bool {
    (0..3).all(|k| a.min[k] <= b.max[k] && b.min[k] <= a.max[k])
}

impl Solid for SphereSet {
    fn bounds(&self) -> Aabb {
        self.nodes[0].aabb
    }

    /// O(log n + k) for a box that meets k leaves; a box too big to fit in
    /// any ball stops at the first ball that meets it.
    fn classify(&self, b: &Aabb) -> Class {
        let diag2: f64 = (0..3).map(|a| (b.max[a] - b.min[a]).powi(2)).sum();
        // A box whose diagonal exceeds every diameter cannot be inside a ball.
        let can_be_inside = diag2 < 4.0 * self.max_radius * self.max_radius;
        let mut hit = false;
        let stop = self.each_leaf_ball(b, |ball| {
            let (near, far) = dist2_range(ball.centre, b);
            let r2 = ball.radius * ball.radius;
            if far < r2 {
                return Some(Class::Inside);
            }
            if near < r2 {
                if !can_be_inside {
                    return Some(Class::Boundary);
                }
                hit = true;
            }
            None
        });
        if let Some(c) = stop {
            return c;
        }
        if hit { Class::Boundary } else { Class::Outside }
    }

    /// The exact normal of the ball whose surface passes nearest to the box
    /// centre, and that ball's colour.
    fn surface(&self, b: &Aabb) -> Surface {
        let p = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
        let (i, _) = self.nearest(p);
        let ball = &self.balls[i];
        Surface {
            normal: octree_core::solid::normalise([0, 1, 2].map(|a| p[a] - ball.centre[a])),
            colour: ball.colour,
        }
    }

    /// The points of the union's surface on the sample lines: each ball's
    /// crossings that lie in no other ball meeting the box.
    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        let mut near = Vec::new();
        self.each_leaf_ball(b, |ball| {
            if dist2_range(ball.centre, b).0 <= ball.radius * ball.radius {
                near.push(*ball);
            }
            None::<()>
        });
        for (i, ball) in near.iter().enumerate() {
            let outside_others = |p: [f64; 3]| {
                near.iter()
                    .enumerate()
                    .all(|(j, o)| j == i || dist(p, o.centre) >= o.radius)
            };
            octree_core::surface::sphere_points(b, lines, ball.centre, ball.radius, outside_others, out);
        }
    }
}

/// Entry parameter of the ray into a box (clamped to 0), if it meets the box
/// at some `t >= 0`. NaN (an origin on a plane of a parallel ray) keeps the
/// other bound.
fn slab_entry(b: &Aabb, o: [f64; 3], inv: [f64; 3]) -> Option<f64> {
    let mut t0 = 0.0f64;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        let (mut ta, mut tb) = ((b.min[a] - o[a]) * inv[a], (b.max[a] - o[a]) * inv[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        if ta > t0 {
            t0 = ta;
        }
        if tb < t1 {
            t1 = tb;
        }
    }
    (t0 <= t1).then_some(t0)
}

/// First `t >= 0` where the unit ray meets the ball (0 from inside).
fn ball_hit(b: &Ball, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    let oc = [o[0] - b.centre[0], o[1] - b.centre[1], o[2] - b.centre[2]];
    let bb = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    let c = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - b.radius * b.radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let disc = bb * bb - c;
    if disc < 0.0 || bb > 0.0 {
        return None;
    }
    let t = -bb - disc.sqrt();
    (t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(s: &mut u64) -> f64 {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_set(n: usize, seed: u64) -> SphereSet {
        let mut s = seed;
        let balls = (0..n)
            .map(|_| Ball {
                centre: [lcg(&mut s) * 10.0, lcg(&mut s) * 10.0, lcg(&mut s) * 10.0],
                radius: 0.5 + lcg(&mut s),
                colour: [1, 2, 3],
            })
            .collect();
        SphereSet::new(balls).unwrap()
    }

    fn inside(set: &SphereSet, p: [f64; 3]) -> bool {
        set.balls().iter().any(|b| dist(p, b.centre) < b.radius)
    }

    #[test]
    fn classify_is_conservative() {
        let set = random_set(60, 7);
        crate::testing::check_conservative(&set, |p| inside(&set, p), 5, 3);
    }

    #[test]
    fn nearest_matches_brute_force() {
        let set = random_set(200, 3);
        let mut s = 99;
        for _ in 0..200 {
            let p = [
                lcg(&mut s) * 12.0 - 1.0,
                lcg(&mut s) * 12.0 - 1.0,
                lcg(&mut s) * 12.0 - 1.0,
            ];
            let (_, d) = set.nearest(p);
            let want = set
                .balls()
                .iter()
                .map(|b| dist(p, b.centre) - b.radius)
                .fold(f64::INFINITY, f64::min);
            assert!((d - want).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_balls() {
        assert!(matches!(
            SphereSet::new(vec![]).unwrap_err().kind(),
            ErrorKind::Empty(_)
        ));
        let bad = Ball {
            centre: [0.0, f64::NAN, 0.0],
            radius: 1.0,
            colour: [0; 3],
        };
        assert!(matches!(
            SphereSet::new(vec![bad]).unwrap_err().kind(),
            ErrorKind::Options(_)
        ));
    }
}
