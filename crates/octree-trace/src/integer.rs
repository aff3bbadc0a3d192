//! The paper's integer traversal (in progress).

use crate::{Hit, IndexRay, Path, Stats};
use octree_core::Tree;

/// First leaf hit by `ray` (placeholder until the traversal lands).
pub fn trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    let mut p = Path::default();
    trace_path(tree, ray, &mut p, stats)
}

/// As [`trace`], also filling `path` with the branch to the hit.
pub fn trace_path(_tree: &Tree, _ray: &IndexRay, _path: &mut Path, _stats: &mut Stats) -> Option<Hit> {
    None
}
