//! Node kinds and the packed node record that traversal reads.
//!
//! Not here: how nodes are ordered or stored on disk (see `tree` and
//! `storage`).

use bytemuck::{Pod, Zeroable};

/// The five node kinds of the paper (section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum NodeKind {
    /// A node with children.
    Intermediate = 0,
    /// A full leaf at the depth limit, not on the scene box: volume form only.
    InteriorVoxel = 1,
    /// A full octant above the depth limit collapsed into one leaf, not on the
    /// scene box: volume form only.
    InteriorTerm = 2,
    /// A leaf at the depth limit that the surface passes through.
    BoundaryVoxel = 3,
    /// A full leaf with a face on a face of the scene box (visible where the
    /// box cuts the object), of any size.
    BoundaryTerm = 4,
}

impl NodeKind {
    /// Whether this kind is a leaf.
    #[inline]
    pub fn is_leaf(self) -> bool {
        self != NodeKind::Intermediate
    }

    /// Whether a leaf of this kind is kept by the shell form.
    #[inline]
    pub fn is_boundary(self) -> bool {
        matches!(self, NodeKind::BoundaryVoxel | NodeKind::BoundaryTerm)
    }

    /// The name used by `octree trace` and `octree export-leaves`.
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::Intermediate => "intermediate",
            NodeKind::InteriorVoxel => "interior-voxel",
            NodeKind::InteriorTerm => "interior-term",
            NodeKind::BoundaryVoxel => "boundary-voxel",
            NodeKind::BoundaryTerm => "boundary-term",
        }
    }

    /// The leaf kind from the two kind-mask bits of a [`Node`].
    #[inline]
    pub fn from_bits(boundary: bool, term: bool) -> NodeKind {
        match (boundary, term) {
            (false, false) => NodeKind::InteriorVoxel,
            (false, true) => NodeKind::InteriorTerm,
            (true, false) => NodeKind::BoundaryVoxel,
            (true, true) => NodeKind::BoundaryTerm,
        }
    }

    /// The kind from its `u8` code; `None` for unknown codes.
    pub fn from_code(code: u8) -> Option<NodeKind> {
        Some(match code {
            0 => NodeKind::Intermediate,
            1 => NodeKind::InteriorVoxel,
            2 => NodeKind::InteriorTerm,
            3 => NodeKind::BoundaryVoxel,
            4 => NodeKind::BoundaryTerm,
            _ => return None,
        })
    }
}

/// One intermediate node: which children exist, which are leaves and of what
/// kind, and where its children live.
///
/// Byte layout (12 bytes, little-endian in memory as on every supported
/// target; the file format stores only the four masks, see `docs/FORMAT.md`):
///
/// | offset | size | field           | meaning                                            |
/// |--------|------|-----------------|----------------------------------------------------|
/// | 0      | 1    | `child_mask`    | bit i: child i is not empty                        |
/// | 1      | 1    | `leaf_mask`     | bit i: child i is a leaf (subset of `child_mask`)  |
/// | 2      | 1    | `boundary_mask` | bit i: leaf i is a boundary leaf (subset of leaf)  |
/// | 3      | 1    | `term_mask`     | bit i: leaf i is a term (subset of leaf)           |
/// | 4      | 4    | `first_node`    | node index of the first intermediate child         |
/// | 8      | 4    | `first_leaf`    | leaf index of the first leaf child                 |
///
/// Children of one node are stored together: its intermediate children are
/// `first_node ..` in child-index order, its leaf children `first_leaf ..` in
/// child-index order. The rank of child `i` among them is a popcount of the
/// mask below bit `i`, so no pointer per child is stored.
///
/// Invariants (checked by `Tree::validate` and kept private): the masks nest
/// as above, and the indices point inside the tree that holds the node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
#[repr(C)]
pub struct Node {
    child_mask: u8,
    leaf_mask: u8,
    boundary_mask: u8,
    term_mask: u8,
    first_node: u32,
    first_leaf: u32,
}

const _: () = assert!(std::mem::size_of::<Node>() == 12);
const _: () = assert!(std::mem::align_of::<Node>() == 4);

impl Node {
    /// A node from its masks and child offsets. Only the tree module and the
    /// loader build nodes; they validate the result.
    pub(crate) fn new(masks: Masks, first_node: u32, first_leaf: u32) -> Node {
        Node {
            child_mask: masks.child,
            leaf_mask: masks.leaf,
            boundary_mask: masks.boundary,
            term_mask: masks.term,
            first_node,
            first_leaf,
        }
    }

    /// Bit i: child i is not empty.
    #[inline]
    pub fn child_mask(&self) -> u8 {
        self.child_mask
    }

    /// Bit i: child i is a leaf.
    #[inline]
    pub fn leaf_mask(&self) -> u8 {
        self.leaf_mask
    }

    /// Bit i: child i is an intermediate node.
    #[inline]
    pub fn node_mask(&self) -> u8 {
        self.child_mask & !self.leaf_mask
    }

    /// The four masks.
    #[inline]
    pub fn masks(&self) -> Masks {
        Masks {
            child: self.child_mask,
            leaf: self.leaf_mask,
            boundary: self.boundary_mask,
            term: self.term_mask,
        }
    }

    /// What child `idx` is. O(1), no allocation.
    #[inline]
    pub fn child(&self, idx: u8) -> Child {
        let bit = 1u8 << idx;
        if self.child_mask & bit == 0 {
            return Child::Empty;
        }
        let below = bit - 1;
        if self.leaf_mask & bit != 0 {
            let rank = (self.leaf_mask & below).count_ones();
            let kind = NodeKind::from_bits(self.boundary_mask & bit != 0, self.term_mask & bit != 0);
            Child::Leaf {
                leaf: self.first_leaf + rank,
                kind,
            }
        } else {
            let rank = (self.node_mask() & below).count_ones();
            Child::Node(self.first_node + rank)
        }
    }

    /// Index of the first intermediate child.
    #[inline]
    pub fn first_node(&self) -> u32 {
        self.first_node
    }

    /// Index of the first leaf child.
    #[inline]
    pub fn first_leaf(&self) -> u32 {
        self.first_leaf
    }
}

/// The four per-node masks, as stored on disk.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Masks {
    /// Bit i: child i is not empty.
    pub child: u8,
    /// Bit i: child i is a leaf.
    pub leaf: u8,
    /// Bit i: leaf i is a boundary leaf.
    pub boundary: u8,
    /// Bit i: leaf i is a term.
    pub term: u8,
}

impl Masks {
    /// Whether the masks nest (`boundary`, `term` within `leaf` within `child`)
    /// and the node is not empty.
    pub fn is_consistent(&self) -> bool {
        self.child != 0
            && self.leaf & !self.child == 0
            && self.boundary & !self.leaf == 0
            && self.term & !self.leaf == 0
    }
}

/// What one child slot of a node holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Child {
    /// Nothing: empty space.
    Empty,
    /// An intermediate node, by node index.
    Node(u32),
    /// A leaf, by leaf index (the index into every attribute channel).
    Leaf {
        /// Leaf index.
        leaf: u32,
        /// Leaf kind.
        kind: NodeKind,
    },
}
