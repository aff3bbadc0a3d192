//! A bounding-volume hierarchy over the members of a [`crate::Union`], so
//! that a box is classified against the members whose bounds meet it, not
//! every member (issue 14: 4,700 balls as `Spheres([...])` took 596 s at
//! depth 9).
//!
//! The answer is the same as testing every member, given the [`Solid`]
//! contract's reading that a member's bounds hold it: a member whose closed
//! bounds do not meet a closed box answers `Outside` for it. Candidates come
//! back in member order, so "the first member that ..." rules are kept.
//!
//! Not here: any test of a member's shape (only its bounds).

use crate::frame::Aabb;
use crate::solid::Solid;

/// Members per leaf of the hierarchy.
const LEAF: usize = 4;

enum Node {
    Leaf { bounds: Aabb, members: Vec<u32> },
    Split { bounds: Aabb, kids: Box<[Node; 2]> },
}

/// Whether closed boxes meet (true when a bound is NaN: never drop a member
/// on a comparison that cannot be made).
fn meets(a: &Aabb, b: &Aabb) -> bool {
    (0..3).all(|k| !(a.min[k] > b.max[k] || b.min[k] > a.max[k]))
}

fn union_of(boxes: &[Aabb], ids: &[u32]) -> Aabb {
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for &i in ids {
        let b = &boxes[i as usize];
        for k in 0..3 {
            min[k] = min[k].min(b.min[k]);
            max[k] = max[k].max(b.max[k]);
        }
    }
    Aabb::new(min, max)
}

fn build(boxes: &[Aabb], mut ids: Vec<u32>) -> Node {
    let bounds = union_of(boxes, &ids);
    if ids.len() <= LEAF {
        return Node::Leaf { bounds, members: ids };
    }
    let axis = (0..3)
        .max_by(|&a, &b| {
            (bounds.max[a] - bounds.min[a])
                .partial_cmp(&(bounds.max[b] - bounds.min[b]))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .unwrap_or(0);
    let centre = |i: &u32| {
        let b = &boxes[*i as usize];
        b.min[axis] + b.max[axis]
    };
    ids.sort_by(|a, b| centre(a).partial_cmp(&centre(b)).unwrap_or(std::cmp::Ordering::Equal));
    let right = ids.split_off(ids.len() / 2);
    Node::Split {
        bounds,
        kids: Box::new([build(boxes, ids), build(boxes, right)]),
    }
}

/// The hierarchy.
pub(crate) struct MemberIndex {
    root: Node,
}

impl MemberIndex {
    /// Index `members` by their bounds.
    pub(crate) fn new(members: &[Box<dyn Solid + Send>]) -> MemberIndex {
        let boxes: Vec<Aabb> = members.iter().map(|m| m.bounds()).collect();
        MemberIndex {
            root: build(&boxes, (0..members.len() as u32).collect()),
        }
    }

    /// Indices of the members whose bounds meet `b`, ascending, into `out`
    /// (cleared first).
    pub(crate) fn candidates(&self, b: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        let mut stack = vec![&self.root];
        while let Some(n) = stack.pop() {
            match n {
                Node::Leaf { bounds, members } => {
                    if meets(bounds, b) {
                        out.extend_from_slice(members);
                    }
                }
                Node::Split { bounds, kids } => {
                    if meets(bounds, b) {
                        stack.push(&kids[0]);
                        stack.push(&kids[1]);
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// The members of a union to test for a box: all of them, or the listed.
pub(crate) enum Near {
    All(std::ops::Range<usize>),
    Listed(std::vec::IntoIter<u32>),
}

impl Iterator for Near {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        match self {
            Near::All(r) => r.next(),
            Near::Listed(it) => it.next().map(|i| i as usize),
        }
    }
}
