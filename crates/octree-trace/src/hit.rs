//! What a traversal reports: the first leaf hit and the path to it.

use octree_core::{CellBox, MAX_DEPTH, NodeKind};

/// The first occupied leaf along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Leaf index (into every attribute channel).
    pub leaf: u32,
    /// Kind of the leaf.
    pub kind: NodeKind,
    /// The leaf's cell: depth and integer cell coordinates.
    pub cell: CellBox,
    /// Ray parameter where the ray enters the leaf (the ray's start when it
    /// starts inside: 0 for a ray made from an origin);
    /// world distance for a unit-length world direction.
    pub t: f64,
}

/// The branch from the root to a hit: the node and cell at each depth.
///
/// `nodes[k]` is the intermediate node at depth `k` (node 0 is the root) and
/// `cells[k]` its cell, for `k < len`. The hit leaf is a child of
/// `nodes[len - 1]`. Fixed size: no allocation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Path {
    /// Node index at each depth.
    pub nodes: [u32; MAX_DEPTH as usize + 1],
    /// Cell at each depth.
    pub cells: [CellBox; MAX_DEPTH as usize + 1],
    /// Number of valid entries.
    pub len: u8,
}

impl Default for Path {
    fn default() -> Self {
        Path {
            nodes: [0; MAX_DEPTH as usize + 1],
            cells: [CellBox::ROOT; MAX_DEPTH as usize + 1],
            len: 0,
        }
    }
}

impl Path {
    /// The number of leading entries two paths share (the fork depth + 1).
    pub fn common_len(&self, other: &Path) -> usize {
        let n = self.len.min(other.len) as usize;
        (0..n).take_while(|&k| self.nodes[k] == other.nodes[k]).count()
    }
}

/// Counters of one traversal (cheap: a couple of adds per node).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Intermediate nodes whose state byte was computed.
    pub nodes_visited: u64,
    /// Leaves tested (occupied or not).
    pub leaves_tested: u64,
}
