//! Test trees: from a list of leaves, every depth-1 mask, and random trees
//! of any depth, density and form (valid by construction).
use std::collections::VecDeque;

use octree_core::{CellBox, Form, Frame, MAX_DEPTH, Masks, NodeKind, Root, Tree, child_index_at};

use super::*;

/// One child slot of the nested tree that [`tree_from_leaves`] lays out.
enum Slot {
    Empty,
    Leaf(NodeKind),
    Node(Box<[Slot; 8]>),
}

impl Slot {
    fn empty_node() -> Slot {
        Slot::Node(Box::new(std::array::from_fn(|_| Slot::Empty)))
    }
}

/// A shell or volume tree holding exactly the given leaves (cells and kinds),
/// laid out breadth-first through `Tree::from_bfs`. No channels.
///
/// # Panics
/// If two leaves overlap, a leaf is deeper than `depth`, a kind is
/// `Intermediate`, or `Tree::from_bfs` rejects the result (for example a node
/// whose eight children are all full leaves, or an interior leaf in a shell).
pub fn tree_from_leaves(depth: u8, form: Form, leaves: &[(CellBox, NodeKind)]) -> Tree {
    let mut root = Slot::Empty;
    for &(cell, kind) in leaves {
        assert!(kind.is_leaf(), "a leaf cannot be intermediate");
        assert!(
            cell.depth() <= depth,
            "leaf {cell:?} is deeper than the tree depth {depth}"
        );
        let mut slot = &mut root;
        for level in 0..cell.depth() {
            if let Slot::Empty = slot {
                *slot = Slot::empty_node();
            }
            slot = match slot {
                Slot::Node(children) => &mut children[child_index_at(cell.origin(), level) as usize],
                _ => panic!("leaf {cell:?} lies inside another leaf"),
            };
        }
        assert!(
            matches!(slot, Slot::Empty),
            "leaf {cell:?} overlaps another leaf or node"
        );
        *slot = Slot::Leaf(kind);
    }
    let (root_kind, masks) = match &root {
        Slot::Empty => (Root::Empty, Vec::new()),
        Slot::Leaf(kind) => (Root::Leaf(*kind), Vec::new()),
        Slot::Node(children) => {
            let mut masks = Vec::new();
            let mut queue: VecDeque<&[Slot; 8]> = VecDeque::from([&**children]);
            while let Some(children) = queue.pop_front() {
                let mut m = Masks::default();
                for (c, slot) in children.iter().enumerate() {
                    let bit = 1u8 << c;
                    match slot {
                        Slot::Empty => {}
                        Slot::Leaf(kind) => {
                            m.child |= bit;
                            m.leaf |= bit;
                            if kind.is_boundary() {
                                m.boundary |= bit;
                            }
                            if matches!(kind, NodeKind::InteriorTerm | NodeKind::BoundaryTerm) {
                                m.term |= bit;
                            }
                        }
                        Slot::Node(grand) => {
                            m.child |= bit;
                            queue.push_back(grand);
                        }
                    }
                }
                masks.push(m);
            }
            (Root::Node, masks)
        }
    };
    Tree::from_bfs(form, depth, Frame::UNIT, root_kind, &masks, Default::default())
        .unwrap_or_else(|e| panic!("tree_from_leaves: {e}"))
}

/// Every leaf of `tree` with its cell and kind, in leaf-index order.
pub fn leaves(tree: &Tree) -> Vec<(CellBox, NodeKind)> {
    let mut res = Vec::with_capacity(tree.n_leaves() as usize);
    tree.for_each_leaf(|cell, kind, _| res.push((cell, kind)));
    res
}

/// The depth-1 tree whose root has exactly the children in `mask` (bit `i`:
/// child `i`), each a boundary voxel. `mask == 0` gives the empty tree.
pub fn all_masks_depth1(mask: u8) -> Tree {
    let leaves: Vec<_> = (0..8u8)
        .filter(|c| mask & (1 << c) != 0)
        .map(|c| (CellBox::ROOT.child(c), NodeKind::BoundaryVoxel))
        .collect();
    tree_from_leaves(1, Form::Shell, &leaves)
}

/// Most intermediate nodes [`random_tree`] makes.
const MAX_RANDOM_NODES: usize = 1536;

/// A random tree of the given depth limit (0..=MAX_DEPTH), leaves at mixed depths
/// and of mixed kinds: boundary voxels at every depth, boundary terms on the
/// cube's faces and, for the volume form, interior voxels at the limit and
/// interior terms above it.
///
/// `density` (clamped to `[0, 1]`) is the probability that a child slot at
/// the depth limit holds a leaf. Shallow trees (depth <= 4) make most
/// occupied slots above the limit intermediate nodes. Deeper trees make
/// about 1.4 child nodes per node, put fewer leaves near the root (a slot
/// at depth `k` holds a leaf with probability `density * (0.15 + 0.85 *
/// (k / depth)^2)`, so that rays reach the deep levels), follow four random
/// "spine" points down to the limit so that the deepest level is always
/// present, and stop subdividing after 1536 nodes, so the O(leaves)
/// reference stays cheap.
///
/// Every node has at least one child and never eight full leaves, so
/// `Tree::from_bfs` accepts the result.
///
/// # Panics
/// If `depth > MAX_DEPTH`.
pub fn random_tree(seed: u64, depth: u8, density: f64, form: Form) -> Tree {
    assert!(depth <= MAX_DEPTH, "depth {depth} exceeds {MAX_DEPTH}");
    let mut rng = SplitMix64::new(seed ^ 0x6F63_7472_6565);
    let density = density.clamp(0.0, 1.0);
    if depth == 0 {
        if !rng.chance(density) {
            return tree_from_leaves(0, form, &[]);
        }
        let kind = random_kind(&mut rng, CellBox::ROOT, true, form);
        return tree_from_leaves(0, form, &[(CellBox::ROOT, kind)]);
    }
    let p_node = if depth <= 4 { 0.7 * density } else { 1.4 / 8.0 };
    let spines: Vec<[u32; 3]> = (0..4).map(|_| [0; 3].map(|_| rng.range(0, N - 1) as u32)).collect();
    let mut builder = TreeGen {
        rng,
        depth,
        density,
        p_node,
        form,
        spines,
        n_nodes: 1,
        leaves: Vec::new(),
    };
    builder.node(CellBox::ROOT);
    tree_from_leaves(depth, form, &builder.leaves)
}

/// The state of one [`random_tree`] generation.
struct TreeGen {
    rng: SplitMix64,
    depth: u8,
    density: f64,
    p_node: f64,
    form: Form,
    spines: Vec<[u32; 3]>,
    n_nodes: usize,
    leaves: Vec<(CellBox, NodeKind)>,
}

#[derive(Clone, Copy, PartialEq)]
enum Choice {
    Empty,
    Node,
    Leaf(NodeKind),
}

impl TreeGen {
    /// The probability that a slot at `depth` that is not a node holds a leaf.
    fn leaf_chance(&self, depth: u8) -> f64 {
        if self.depth <= 4 {
            return self.density;
        }
        let k = depth as f64 / self.depth as f64;
        self.density * (0.15 + 0.85 * k * k)
    }

    /// Fill the intermediate node `cell` (depth < limit) with children.
    fn node(&mut self, cell: CellBox) {
        let child_depth = cell.depth() + 1;
        let at_limit = child_depth == self.depth;
        let mut choice = [Choice::Empty; 8];
        for (c, ch) in choice.iter_mut().enumerate() {
            let child = cell.child(c as u8);
            let on_spine = self.spines.iter().any(|&p| contains(child, p));
            let node = !at_limit && (on_spine || self.n_nodes < MAX_RANDOM_NODES && self.rng.chance(self.p_node));
            *ch = if node {
                Choice::Node
            } else if self.rng.chance(self.leaf_chance(child_depth)) {
                Choice::Leaf(random_kind(&mut self.rng, child, at_limit, self.form))
            } else {
                Choice::Empty
            };
            if *ch == Choice::Node {
                self.n_nodes += 1;
            }
        }
        if choice.iter().all(|&c| c == Choice::Empty) {
            let c = self.rng.range(0, 7) as usize;
            choice[c] = Choice::Leaf(random_kind(&mut self.rng, cell.child(c as u8), at_limit, self.form));
        }
        let full = |c: &Choice| matches!(c, Choice::Leaf(k) if *k != NodeKind::BoundaryVoxel);
        if choice.iter().all(full) {
            // Eight full children would be one term; break the pattern.
            choice[self.rng.range(0, 7) as usize] = Choice::Leaf(NodeKind::BoundaryVoxel);
        }
        for (c, ch) in choice.into_iter().enumerate() {
            let child = cell.child(c as u8);
            match ch {
                Choice::Empty => {}
                Choice::Leaf(kind) => self.leaves.push((child, kind)),
                Choice::Node => self.node(child),
            }
        }
    }
}

fn contains(cell: CellBox, p: [u32; 3]) -> bool {
    (0..3).all(|a| cell.origin()[a] <= p[a] && p[a] < cell.origin()[a] + cell.edge())
}

fn random_kind(rng: &mut SplitMix64, cell: CellBox, at_limit: bool, form: Form) -> NodeKind {
    let face = cell.touches_root_face();
    let r = rng.unit();
    match form {
        Form::Shell => {
            if face && r < 0.3 {
                NodeKind::BoundaryTerm
            } else {
                NodeKind::BoundaryVoxel
            }
        }
        Form::Volume => {
            if r < 0.5 {
                NodeKind::BoundaryVoxel
            } else if face && r < 0.7 {
                NodeKind::BoundaryTerm
            } else if at_limit {
                NodeKind::InteriorVoxel
            } else {
                NodeKind::InteriorTerm
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn child_index_of(c: CellBox) -> u8 {
        use octree_core::child_index;
        let b = c.cell();
        child_index(b[0] == 1, b[1] == 1, b[2] == 1)
    }

    #[test]
    fn random_trees_are_valid_and_mixed() {
        for depth in 0..=MAX_DEPTH {
            for seed in 0..6 {
                for form in [Form::Shell, Form::Volume] {
                    let density = [0.05, 0.3, 0.9][seed as usize % 3];
                    let tree = random_tree(seed, depth, density, form);
                    assert_eq!(tree.depth(), depth);
                    assert!(tree.n_leaves() > 0 || depth == 0);
                    if depth >= 5 {
                        let ls = leaves(&tree);
                        let max = ls.iter().map(|(c, _)| c.depth()).max().unwrap();
                        let min = ls.iter().map(|(c, _)| c.depth()).min().unwrap();
                        assert_eq!(max, depth, "the spine reaches the depth limit");
                        if density > 0.1 {
                            assert!(min < depth, "mixed depths");
                        }
                        assert!(
                            tree.nodes().len() <= MAX_RANDOM_NODES + 4 * MAX_DEPTH as usize,
                            "spine nodes ignore the cap"
                        );
                    }
                }
            }
        }
        let counts = random_tree(3, 9, 0.5, Form::Volume).kind_counts();
        assert!(
            counts.boundary_voxel > 0 && counts.interior_term + counts.interior_voxel > 0,
            "{counts:?}"
        );
    }

    #[test]
    fn tree_from_leaves_round_trips() {
        let tree = random_tree(11, 6, 0.4, Form::Volume);
        let again = tree_from_leaves(6, Form::Volume, &leaves(&tree));
        assert_eq!(tree, again);
    }

    #[test]
    fn depth1_masks() {
        for mask in 0..=255u8 {
            let t = all_masks_depth1(mask);
            assert_eq!(t.n_leaves(), mask.count_ones());
            let mut got = 0u8;
            t.for_each_leaf(|c, _, _| got |= 1 << child_index_of(c));
            assert_eq!(got, mask);
        }
    }
}
