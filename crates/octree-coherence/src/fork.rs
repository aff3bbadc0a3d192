//! Trajectories, common paths and the restart at a fork node.
//!
//! Not here: which pixels are references (see `plan`), certificates (see
//! `beam`).

use octree_core::Tree;
use octree_trace::{Hit, IndexRay, Path, Query, Start, Stats};

/// A ray's octree trajectory: its first hit and the branch from the root to
/// it (empty for a miss or a root-leaf hit).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// The first hit, if any.
    pub hit: Option<Hit>,
    /// The branch to the hit.
    pub path: Path,
}

impl Trajectory {
    /// Trace `ray` from the root; with `surface`, hits on the tree's
    /// surface planes (`octree_trace::surface`) where it has them.
    pub fn trace(tree: &Tree, ray: &IndexRay, surface: bool, stats: &mut Stats) -> Trajectory {
        let mut t = Trajectory::default();
        t.hit = Query::new().surface(surface).record(&mut t.path).run(tree, ray, stats);
        t
    }
}

/// The depth of the fork node of two trajectories: the deepest node both
/// paths share (the smallest box holding both hits). `None` when either
/// misses or they share no node.
pub fn fork_depth(a: &Trajectory, b: &Trajectory) -> Option<usize> {
    if a.hit.is_none() || b.hit.is_none() {
        return None;
    }
    let n = a.path.common_len(&b.path);
    (n > 0).then(|| n - 1)
}

/// How an intermediate ray was traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Restart {
    /// From the root: the references share no fork node below the root (or
    /// one of them missed).
    Root,
    /// From the fork node at this depth, which held a hit.
    Fork {
        /// Depth of the fork node.
        depth: u8,
    },
    /// From the fork node at this depth, which held no hit; then traced
    /// again from the root.
    Fallback {
        /// Depth of the fork node.
        depth: u8,
    },
}

/// The paper's intermediate ray: descend the common path of `a` and `b`,
/// start at their fork node, fall back to a full trace when that subtree
/// holds no hit. The trajectory goes to `out` (so later pixels can use it).
///
/// Not exact: a leaf outside the fork subtree may lie in front of the hit
/// found inside it (HARD-CASES 23). `octree render --verify` measures it.
/// With `surface`, hits are on the surface planes (as [`Trajectory::trace`]).
pub fn trace_between(
    tree: &Tree,
    ray: &IndexRay,
    a: &Trajectory,
    b: &Trajectory,
    surface: bool,
    out: &mut Trajectory,
    stats: &mut Stats,
) -> Restart {
    match fork_depth(a, b) {
        Some(d) if d > 0 => {
            out.hit = Query::new()
                .start(Start::Fork {
                    path: &a.path,
                    depth: d,
                })
                .surface(surface)
                .record(&mut out.path)
                .run(tree, ray, stats);
            if out.hit.is_some() {
                Restart::Fork { depth: d as u8 }
            } else {
                *out = Trajectory::trace(tree, ray, surface, stats);
                Restart::Fallback { depth: d as u8 }
            }
        }
        _ => {
            *out = Trajectory::trace(tree, ray, surface, stats);
            Restart::Root
        }
    }
}
