//! The octree in its two forms, volume and shell, in one traversal-ready
//! layout.
//!
//! Layout: intermediate nodes in breadth-first order in one `Vec<Node>`
//! (node 0 is the root when the root is not a leaf); leaves are numbered in the
//! same breadth-first order (by parent, then child index) and that number
//! indexes every attribute channel. There is no allocation per node.
//!
//! Not here: building (see `build`), reading and writing bytes (see
//! `storage`).

use crate::channel::{ChannelSpec, Channels};
use crate::error::{Error, ErrorKind};
use crate::frame::{CellBox, Frame, MAX_DEPTH};
use crate::lod::Aggregates;
use crate::node::{Child, Masks, Node, NodeKind};

/// Which nodes a tree holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Form {
    /// Every kind: boolean operations and rendering.
    Volume,
    /// Boundary leaves only (no interior voxels or terms): rendering only.
    Shell,
}

impl Form {
    /// `"volume"` or `"shell"`.
    pub fn name(self) -> &'static str {
        match self {
            Form::Volume => "volume",
            Form::Shell => "shell",
        }
    }
}

/// What the root is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Root {
    /// Nothing at all.
    Empty,
    /// The whole cube is one leaf of this kind (leaf index 0).
    Leaf(NodeKind),
    /// Node 0.
    Node,
}

/// A volume or shell octree with its attribute channels.
///
/// Invariants (enforced by [`Tree::from_bfs`], the only constructor): the
/// masks nest; the breadth-first child offsets are consistent; no node is
/// deeper than `depth - 1` and no leaf deeper than `depth <= MAX_DEPTH`; a
/// shell holds boundary leaves only; no node has eight full children (they
/// would have been one term); every channel has one entry per leaf; the
/// optional node aggregates (see `lod`) have one entry per node and mirror
/// the leaf channels.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    form: Form,
    depth: u8,
    frame: Frame,
    root: Root,
    nodes: Vec<Node>,
    n_leaves: u32,
    channels: Channels,
    aggregates: Option<Aggregates>,
}

/// Counts per node kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KindCounts {
    /// Intermediate nodes.
    pub intermediate: u64,
    /// Interior voxels.
    pub interior_voxel: u64,
    /// Interior terms.
    pub interior_term: u64,
    /// Boundary voxels.
    pub boundary_voxel: u64,
    /// Boundary terms.
    pub boundary_term: u64,
}

impl KindCounts {
    fn add(&mut self, kind: NodeKind) {
        match kind {
            NodeKind::Intermediate => self.intermediate += 1,
            NodeKind::InteriorVoxel => self.interior_voxel += 1,
            NodeKind::InteriorTerm => self.interior_term += 1,
            NodeKind::BoundaryVoxel => self.boundary_voxel += 1,
            NodeKind::BoundaryTerm => self.boundary_term += 1,
        }
    }

    /// All leaves.
    pub fn leaves(&self) -> u64 {
        self.interior_voxel + self.interior_term + self.boundary_voxel + self.boundary_term
    }
}

/// Bytes held in memory, per part.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Memory {
    /// The node array.
    pub nodes: usize,
    /// The normal channel.
    pub normal: usize,
    /// The colour channel.
    pub colour: usize,
    /// The diffuse channel.
    pub diffuse: usize,
    /// The surface channel.
    pub surface: usize,
}

impl Memory {
    /// Sum of all parts.
    pub fn total(&self) -> usize {
        self.nodes + self.normal + self.colour + self.diffuse + self.surface
    }
}

impl Tree {
    /// A tree from breadth-first node masks, validating every invariant.
    ///
    /// `masks[i]` are the masks of node `i` in breadth-first order; child
    /// offsets are derived from them (they are never trusted from input).
    ///
    /// # Errors
    /// `ErrorKind::Invalid` naming the first broken invariant.
    pub fn from_bfs(
        form: Form,
        depth: u8,
        frame: Frame,
        root: Root,
        masks: &[Masks],
        channels: Channels,
    ) -> Result<Tree, Error> {
        let bad = |msg: String| Err(Error::new(ErrorKind::Invalid(msg)));
        if depth > MAX_DEPTH {
            return bad(format!("depth {depth} exceeds the maximum {MAX_DEPTH}"));
        }
        let n_nodes = masks.len();
        if n_nodes > u32::MAX as usize / 2 {
            return bad(format!("{n_nodes} nodes is more than the format supports"));
        }
        match root {
            Root::Node if n_nodes == 0 => return bad("root is a node but there are no nodes".into()),
            Root::Node if depth == 0 => return bad("a tree of depth 0 cannot have an intermediate root".into()),
            Root::Empty | Root::Leaf(_) if n_nodes != 0 => {
                return bad(format!("root is a leaf or empty but {n_nodes} nodes follow"));
            }
            Root::Leaf(NodeKind::Intermediate) => return bad("root leaf kind is intermediate".into()),
            Root::Leaf(k) if form == Form::Shell && !k.is_boundary() => {
                return bad(format!("shell root leaf is {}", k.name()));
            }
            _ => {}
        }
        let mut nodes = Vec::with_capacity(n_nodes);
        let mut levels = vec![0u8; n_nodes];
        let mut next_node: u64 = 1;
        let mut next_leaf: u64 = 0;
        for (i, m) in masks.iter().enumerate() {
            if !m.is_consistent() {
                return bad(format!("node {i}: masks {m:?} do not nest or the node is empty"));
            }
            if i > 0 && next_node <= i as u64 {
                return bad(format!("node {i} has no parent before it in breadth-first order"));
            }
            if form == Form::Shell && m.boundary != m.leaf {
                return bad(format!("node {i}: a shell holds an interior leaf"));
            }
            let full = m.leaf & !(m.boundary & !m.term);
            if full == 0xFF {
                return bad(format!("node {i}: eight full children should be one term"));
            }
            let level = levels[i];
            if level as u32 + 1 > depth as u32 {
                return bad(format!(
                    "node {i} at level {level} has children below the tree depth {depth}"
                ));
            }
            let n_child_nodes = (m.child & !m.leaf).count_ones() as u64;
            for k in 0..n_child_nodes {
                let c = next_node + k;
                if c < n_nodes as u64 {
                    levels[c as usize] = level + 1;
                }
            }
            nodes.push(Node::new(*m, next_node as u32, next_leaf as u32));
            next_node += n_child_nodes;
            next_leaf += m.leaf.count_ones() as u64;
        }
        if n_nodes > 0 && next_node != n_nodes as u64 {
            return bad(format!(
                "the masks name {} child nodes but {} follow",
                next_node - 1,
                n_nodes - 1
            ));
        }
        let n_leaves = match root {
            Root::Empty => 0,
            Root::Leaf(_) => 1,
            Root::Node => next_leaf,
        };
        if n_leaves > u32::MAX as u64 {
            return bad(format!("{n_leaves} leaves is more than the format supports"));
        }
        let n_leaves = n_leaves as u32;
        check_channels(&channels, n_leaves)?;
        Ok(Tree {
            form,
            depth,
            frame,
            root,
            nodes,
            n_leaves,
            channels,
            aggregates: None,
        })
    }

    /// The form.
    pub fn form(&self) -> Form {
        self.form
    }

    /// The depth limit: no leaf is deeper.
    pub fn depth(&self) -> u8 {
        self.depth
    }

    /// The world <-> integer transform.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// What the root is.
    pub fn root(&self) -> Root {
        self.root
    }

    /// The root as a child slot: empty, leaf 0, or node 0.
    #[inline]
    pub fn root_child(&self) -> Child {
        match self.root {
            Root::Empty => Child::Empty,
            Root::Leaf(kind) => Child::Leaf { leaf: 0, kind },
            Root::Node => Child::Node(0),
        }
    }

    /// All intermediate nodes in breadth-first order.
    #[inline]
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Node `i`.
    ///
    /// # Panics
    /// If `i` is not a node of this tree.
    #[inline]
    pub fn node(&self, i: u32) -> &Node {
        &self.nodes[i as usize]
    }

    /// Number of leaves (the length of every channel).
    pub fn n_leaves(&self) -> u32 {
        self.n_leaves
    }

    /// The attribute channels.
    pub fn channels(&self) -> &Channels {
        &self.channels
    }

    /// The per-node aggregates (mean normal, colour, coverage), if built
    /// (see [`Tree::with_aggregates`]).
    #[inline]
    pub fn aggregates(&self) -> Option<&Aggregates> {
        self.aggregates.as_ref()
    }

    /// Attach aggregates; `lod` and `storage` check them against the tree
    /// first (`Aggregates::check`).
    pub(crate) fn set_aggregates(&mut self, a: Option<Aggregates>) {
        self.aggregates = a;
    }

    /// Replace the precomputed diffuse channel (one value per leaf).
    ///
    /// # Errors
    /// `ErrorKind::Invalid` if the length is not the number of leaves.
    pub fn set_diffuse(&mut self, diffuse: Option<Vec<u8>>) -> Result<(), Error> {
        if let Some(d) = &diffuse
            && d.len() != self.n_leaves as usize
        {
            return Err(Error::new(ErrorKind::Invalid(format!(
                "diffuse channel has {} entries for {} leaves",
                d.len(),
                self.n_leaves
            ))));
        }
        self.channels.diffuse = diffuse;
        Ok(())
    }

    /// Replace the surface channel (one offset per leaf; needs the normal
    /// channel, whose normals the planes use).
    ///
    /// # Errors
    /// `ErrorKind::Invalid` if the length is not the number of leaves or the
    /// tree has no normal channel.
    pub fn set_surface(&mut self, surface: Option<crate::Surfaces>) -> Result<(), Error> {
        if let Some(s) = &surface {
            if s.len() != self.n_leaves as usize {
                return Err(Error::new(ErrorKind::Invalid(format!(
                    "surface channel has {} entries for {} leaves",
                    s.len(),
                    self.n_leaves
                ))));
            }
            if self.channels.normal.is_none() {
                return Err(Error::new(ErrorKind::Invalid(
                    "a surface channel without the normal channel its planes use".into(),
                )));
            }
        }
        self.channels.surface = surface;
        Ok(())
    }

    /// The masks of every node in breadth-first order (what storage writes).
    pub fn masks(&self) -> Vec<Masks> {
        self.nodes.iter().map(Node::masks).collect()
    }

    /// Visit every leaf with its cell, kind and leaf index, in leaf-index
    /// order. O(nodes), no allocation beyond one queue.
    pub fn for_each_leaf(&self, mut f: impl FnMut(CellBox, NodeKind, u32)) {
        match self.root {
            Root::Empty => {}
            Root::Leaf(kind) => f(CellBox::ROOT, kind, 0),
            Root::Node => {
                // Breadth-first order is leaf order, so walk with a queue of
                // node boxes indexed like `nodes`.
                let mut boxes = Vec::with_capacity(self.nodes.len());
                boxes.push(CellBox::ROOT);
                for (i, node) in self.nodes.iter().enumerate() {
                    let b = boxes[i];
                    for c in 0..8u8 {
                        if node.node_mask() & (1 << c) != 0 {
                            boxes.push(b.child(c));
                        }
                    }
                    for c in 0..8u8 {
                        if let Child::Leaf { leaf, kind } = node.child(c) {
                            f(b.child(c), kind, leaf);
                        }
                    }
                }
            }
        }
    }

    /// Counts per kind.
    pub fn kind_counts(&self) -> KindCounts {
        let mut k = KindCounts {
            intermediate: self.nodes.len() as u64,
            ..Default::default()
        };
        match self.root {
            Root::Empty => {}
            Root::Leaf(kind) => k.add(kind),
            Root::Node => {
                for node in &self.nodes {
                    for c in 0..8u8 {
                        if let Child::Leaf { kind, .. } = node.child(c) {
                            k.add(kind);
                        }
                    }
                }
            }
        }
        k
    }

    /// Bytes in memory per part.
    pub fn memory(&self) -> Memory {
        let (normal, colour, diffuse, surface) = self.channels.bytes();
        Memory {
            nodes: self.nodes.len() * std::mem::size_of::<Node>(),
            normal,
            colour,
            diffuse,
            surface,
        }
    }

    /// The channel spec this tree carries.
    pub fn channel_spec(&self) -> ChannelSpec {
        self.channels.spec()
    }

    /// The shell form of this tree: boundary leaves only, empty subtrees
    /// pruned, channels kept for the surviving leaves. A shell returns a copy.
    pub fn to_shell(&self) -> Tree {
        if self.form == Form::Shell {
            return self.clone();
        }
        self.prune(Form::Shell, |_, kind, _| kind.is_boundary()).0
    }

    /// This tree with only the leaves `keep` accepts (called once per leaf
    /// with its cell, kind and index, in leaf-index order), intermediate
    /// nodes left without leaves pruned, and the channels kept for the
    /// surviving leaves; with, for each leaf of the result in its leaf
    /// order, its index in `self`. Form, depth and frame stay; aggregates
    /// are dropped; the surface fit's statistics stay the whole tree's, its
    /// plane count capped at the leaves kept. Pruning keeps the breadth-first order of what remains,
    /// so the kept leaves keep their relative order. O(nodes + leaves).
    pub fn retain_leaves(&self, keep: impl FnMut(CellBox, NodeKind, u32) -> bool) -> (Tree, Vec<u32>) {
        self.prune(self.form, keep)
    }

    /// [`Tree::retain_leaves`] into a tree of `form` (`to_shell` keeps the
    /// boundary leaves of a volume tree as a shell).
    fn prune(&self, form: Form, mut keep: impl FnMut(CellBox, NodeKind, u32) -> bool) -> (Tree, Vec<u32>) {
        let mut kept_leaf = vec![false; self.n_leaves as usize];
        let mut kept = Vec::new();
        self.for_each_leaf(|cell, kind, leaf| {
            if keep(cell, kind, leaf) {
                kept_leaf[leaf as usize] = true;
                kept.push(leaf);
            }
        });
        let bare = |root: Root| {
            Tree::from_bfs(form, self.depth, self.frame, root, &[], self.select_capped(&kept))
                .expect("an empty or one-leaf root is valid")
        };
        match self.root {
            Root::Empty => return (bare(Root::Empty), kept),
            Root::Leaf(_) if kept.is_empty() => return (bare(Root::Empty), kept),
            Root::Leaf(k) => return (bare(Root::Leaf(k)), kept),
            Root::Node => {}
        }
        // Bottom-up: a node is kept when it holds a kept leaf or a kept
        // child node. Children come after parents in breadth-first order.
        let n = self.nodes.len();
        let mut new_masks = vec![Masks::default(); n];
        for i in (0..n).rev() {
            let node = &self.nodes[i];
            let old = node.masks();
            let mut m = Masks::default();
            for c in 0..8u8 {
                let bit = 1u8 << c;
                match node.child(c) {
                    Child::Empty => {}
                    Child::Leaf { leaf, .. } => {
                        if kept_leaf[leaf as usize] {
                            m.child |= bit;
                            m.leaf |= bit;
                            m.boundary |= old.boundary & bit;
                            m.term |= old.term & bit;
                        }
                    }
                    Child::Node(j) => {
                        if new_masks[j as usize].child != 0 {
                            m.child |= bit;
                        }
                    }
                }
            }
            new_masks[i] = m;
        }
        let masks: Vec<Masks> = new_masks.into_iter().filter(|m| m.child != 0).collect();
        if masks.is_empty() {
            return (bare(Root::Empty), kept);
        }
        let channels = self.select_capped(&kept);
        let tree = Tree::from_bfs(form, self.depth, self.frame, Root::Node, &masks, channels)
            .expect("pruning leaves of a valid tree gives a valid tree");
        (tree, kept)
    }

    /// The channels of the leaves `kept`; the surface fit's statistics stay
    /// the whole tree's (upper bounds), its plane count capped at the
    /// leaves kept.
    fn select_capped(&self, kept: &[u32]) -> Channels {
        let mut ch = self.channels.select(kept);
        if let Some(s) = &mut ch.surface {
            s.fit.planes = s.fit.planes.min(kept.len() as u64);
        }
        ch
    }
}

fn check_channels(ch: &Channels, n_leaves: u32) -> Result<(), Error> {
    use crate::channel::{Colours, Normals};
    let n = n_leaves as usize;
    let bad = |msg: String| Err(Error::new(ErrorKind::Invalid(msg)));
    if let Some(nm) = &ch.normal {
        if nm.len() != n {
            return bad(format!("normal channel has {} entries for {n} leaves", nm.len()));
        }
        if let Normals::F32x3(v) = nm
            && let Some(i) = v.iter().position(|x| x.iter().any(|c| !c.is_finite()))
        {
            return bad(format!("normal of leaf {i} is not finite"));
        }
    }
    if let Some(c) = &ch.colour {
        if c.len() != n {
            return bad(format!("colour channel has {} entries for {n} leaves", c.len()));
        }
        if let Colours::Palette { palette, index } = c {
            if palette.is_empty() && n > 0 || palette.len() > 256 {
                return bad(format!("palette has {} colours (1..=256 allowed)", palette.len()));
            }
            if let Some(i) = index.iter().position(|&x| x as usize >= palette.len()) {
                return bad(format!("colour of leaf {i} indexes past the palette"));
            }
        }
    }
    if let Some(d) = &ch.diffuse
        && d.len() != n
    {
        return bad(format!("diffuse channel has {} entries for {n} leaves", d.len()));
    }
    if let Some(sf) = &ch.surface {
        if sf.len() != n {
            return bad(format!("surface channel has {} entries for {n} leaves", sf.len()));
        }
        if ch.normal.is_none() {
            return bad("a surface channel without the normal channel its planes use".to_string());
        }
    }
    Ok(())
}
