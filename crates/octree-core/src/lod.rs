//! Multiresolution: per-node aggregates of a subtree's leaves, and trees
//! truncated to a depth whose deepest nodes become leaves carrying them.
//!
//! Aggregates are a channel family indexed by *node* index (the leaf
//! channels are indexed by leaf index). They exist only when asked for
//! ([`Tree::with_aggregates`]) and mirror the leaf channels: a tree with
//! normals gets a mean normal per node (in the same encoding), a tree with
//! colours a colour per node; every node gets a coverage.
//!
//! Filters (all computed bottom-up in one reverse breadth-first pass, exact
//! up to `f64` summation order):
//! - **weight** of a boundary leaf at depth `d`: the area of one face of its
//!   cell, `4^(14 - d)` unit faces, so that a big boundary term counts as
//!   much surface as the voxels it stands for. Interior leaves (volume
//!   form) have no surface and weight 0 for normal and colour.
//! - **normal**: the weighted mean of the boundary leaves' decoded unit
//!   normals, normalised; a node whose normals cancel (or that has no
//!   boundary leaf) gets `+Z`.
//! - **colour**: [`ColourFilter::Mean`], the weighted mean of the boundary
//!   leaves' colours rounded per component (a node without boundary leaves
//!   gets black); or [`ColourFilter::Dominant`], the colour of the heaviest
//!   child (leaf, or node by its subtree's weight), recursively: a cheap
//!   composable stand-in for the true mode, which would need a histogram per
//!   node (the heaviest child's colour is not always the most frequent
//!   colour of the subtree).
//! - **coverage**: the fraction of the node's *volume* covered by leaves of
//!   its subtree (each leaf counts its whole cell), as `round(255 * f)`. In a
//!   shell only boundary leaves count, so it measures how much of the box the
//!   surface's voxels fill.
//!
//! Not here: traversal that stops at a node (`octree_trace::integer::trace_lod`),
//! shading (`octree-render`), bytes (`storage`).

use crate::channel::{ColourEncoding, Colours, NormalEncoding, Normals};
use crate::error::{Error, ErrorKind};
use crate::frame::ROOT_LOG2;
use crate::node::{Child, Masks, NodeKind};
use crate::tree::{Root, Tree};

/// How the aggregate colour of a node is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColourFilter {
    /// Weighted mean of the subtree's boundary leaves.
    #[default]
    Mean,
    /// The colour of the heaviest child, recursively.
    Dominant,
}

impl ColourFilter {
    /// The byte stored in the `.oct` aggregates section.
    pub fn code(self) -> u8 {
        match self {
            ColourFilter::Mean => 0,
            ColourFilter::Dominant => 1,
        }
    }

    /// Inverse of [`ColourFilter::code`]; `None` for unknown codes.
    pub fn from_code(c: u8) -> Option<ColourFilter> {
        match c {
            0 => Some(ColourFilter::Mean),
            1 => Some(ColourFilter::Dominant),
            _ => None,
        }
    }
}

/// Aggregated attributes of every intermediate node, indexed by node index.
///
/// Invariants (checked by [`Aggregates::check`] whenever they are attached to
/// a tree): every present array has one entry per node; `normal` is present
/// exactly when the tree has a normal channel, in the same encoding;
/// `colour` exactly when it has a colour channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Aggregates {
    filter: ColourFilter,
    coverage: Vec<u8>,
    normal: Option<Normals>,
    colour: Option<Vec<[u8; 3]>>,
}

impl Aggregates {
    /// From parts (what the loader reads); check with [`Aggregates::check`].
    pub(crate) fn from_parts(
        filter: ColourFilter,
        coverage: Vec<u8>,
        normal: Option<Normals>,
        colour: Option<Vec<[u8; 3]>>,
    ) -> Aggregates {
        Aggregates {
            filter,
            coverage,
            normal,
            colour,
        }
    }

    /// The colour filter used.
    pub fn filter(&self) -> ColourFilter {
        self.filter
    }

    /// Number of nodes covered.
    pub fn len(&self) -> usize {
        self.coverage.len()
    }

    /// Whether there are none (a tree whose root is not a node).
    pub fn is_empty(&self) -> bool {
        self.coverage.is_empty()
    }

    /// Coverage of node `i`, `0..=255` for `0..=1` of its volume. O(1).
    ///
    /// # Panics
    /// If `i >= len()`.
    #[inline]
    pub fn coverage(&self, i: u32) -> u8 {
        self.coverage[i as usize]
    }

    /// All coverages.
    pub fn coverages(&self) -> &[u8] {
        &self.coverage
    }

    /// The mean normals, in the tree's normal encoding.
    pub fn normals(&self) -> Option<&Normals> {
        self.normal.as_ref()
    }

    /// The decoded mean normal of node `i`, if the tree has normals. O(1).
    #[inline]
    pub fn normal(&self, i: u32) -> Option<[f32; 3]> {
        self.normal.as_ref().map(|n| n.get(i as usize))
    }

    /// The colours.
    pub fn colours(&self) -> Option<&[[u8; 3]]> {
        self.colour.as_deref()
    }

    /// The aggregate colour of node `i`, if the tree has colours. O(1).
    #[inline]
    pub fn colour(&self, i: u32) -> Option<[u8; 3]> {
        self.colour.as_ref().map(|c| c[i as usize])
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.coverage.len()
            + self.normal.as_ref().map_or(0, Normals::bytes)
            + self.colour.as_ref().map_or(0, |c| c.len() * 3)
    }

    /// The first `n` nodes' aggregates (a breadth-first prefix: every node
    /// above some depth).
    fn prefix(&self, n: usize) -> Aggregates {
        Aggregates {
            filter: self.filter,
            coverage: self.coverage[..n].to_vec(),
            normal: self.normal.as_ref().map(|nm| match nm {
                Normals::F32x3(v) => Normals::F32x3(v[..n].to_vec()),
                Normals::Oct32(v) => Normals::Oct32(v[..n].to_vec()),
                Normals::Oct16(v) => Normals::Oct16(v[..n].to_vec()),
            }),
            colour: self.colour.as_ref().map(|c| c[..n].to_vec()),
        }
    }

    /// Check these aggregates against `tree` (lengths and presence).
    ///
    /// # Errors
    /// `ErrorKind::Invalid` naming the first mismatch.
    pub fn check(&self, tree: &Tree) -> Result<(), Error> {
        let bad = |msg: String| Err(Error::new(ErrorKind::Invalid(msg)));
        let n = tree.nodes().len();
        if self.coverage.len() != n {
            return bad(format!("aggregates cover {} nodes of {n}", self.coverage.len()));
        }
        let spec = tree.channel_spec();
        match (&self.normal, spec.normal) {
            (None, None) => {}
            (Some(nm), Some(enc)) if nm.encoding() == enc && nm.len() == n => {
                if let Normals::F32x3(v) = nm
                    && let Some(i) = v.iter().position(|x| x.iter().any(|c| !c.is_finite()))
                {
                    return bad(format!("aggregate normal of node {i} is not finite"));
                }
            }
            _ => return bad("aggregate normals do not mirror the normal channel".into()),
        }
        match (&self.colour, spec.colour) {
            (None, None) => {}
            (Some(c), Some(_)) if c.len() == n => {}
            _ => return bad("aggregate colours do not mirror the colour channel".into()),
        }
        Ok(())
    }
}

/// One node's sums while aggregating.
#[derive(Clone, Copy, Default)]
struct Acc {
    /// Surface weight.
    w: f64,
    normal: [f64; 3],
    colour: [f64; 3],
    /// Covered volume in unit voxels (exact in `f64`: below `2^42`).
    volume: f64,
    /// Dominant filter: the heaviest child's weight and colour.
    dom_w: f64,
    dom: [u8; 3],
}

/// Face area (unit faces) of a cell at depth `d`.
#[inline]
fn area(d: u32) -> f64 {
    (1u64 << (2 * (ROOT_LOG2 - d))) as f64
}

/// Volume (unit voxels) of a cell at depth `d`.
#[inline]
fn volume(d: u32) -> f64 {
    (1u64 << (3 * (ROOT_LOG2 - d))) as f64
}

/// Depth of every node, from the masks in breadth-first order. O(nodes).
pub(crate) fn node_depths(tree: &Tree) -> Vec<u8> {
    let nodes = tree.nodes();
    let mut depth = vec![0u8; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        let d = depth[i] + 1;
        let first = n.first_node() as usize;
        for k in 0..n.node_mask().count_ones() as usize {
            depth[first + k] = d;
        }
    }
    depth
}

impl Tree {
    /// This tree with aggregates under `filter` (see the module docs),
    /// replacing any it had. O(nodes + leaves) time, one reverse
    /// breadth-first pass; about 90 bytes per node of scratch.
    pub fn with_aggregates(mut self, filter: ColourFilter) -> Tree {
        let a = compute(&self, filter);
        self.set_aggregates(Some(a));
        self
    }

    /// The tree truncated to `depth`: every node at `depth` becomes a
    /// boundary voxel carrying its aggregates (normal, colour; diffuse 0, to
    /// be recomputed) and everything below is dropped. Nodes above `depth`
    /// keep their (full-tree) aggregates. Aggregates are computed first with
    /// [`ColourFilter::Mean`] when the tree has none. A depth at or past the
    /// tree's returns a copy. O(nodes + leaves).
    pub fn truncated(&self, depth: u8) -> Tree {
        if depth >= self.depth() {
            return self.clone();
        }
        if self.root() != Root::Node {
            // An empty or one-leaf tree is the same tree at any depth, but it
            // must say the depth asked for (a progressive level is checked
            // against its index's depth).
            let mut t = Tree::from_bfs(
                self.form(),
                depth,
                *self.frame(),
                self.root(),
                &[],
                self.channels().clone(),
            )
            .expect("an empty or leaf root is valid at every depth");
            t.set_aggregates(self.aggregates().cloned());
            return t;
        }
        let owned;
        let agg = match self.aggregates() {
            Some(a) => a,
            None => {
                owned = compute(self, ColourFilter::Mean);
                &owned
            }
        };
        let depths = node_depths(self);
        // Breadth-first order is by depth, so the kept nodes are a prefix.
        let n_keep = depths.iter().take_while(|&&d| d < depth).count();
        if n_keep == 0 {
            // depth 0: the root node becomes one leaf.
            let mut t = self.tree_from_picks(0, Root::Leaf(NodeKind::BoundaryVoxel), &[], &[Pick::Node(0)], agg);
            t.set_aggregates(Some(agg.prefix(0)));
            return t;
        }
        let mut masks = Vec::with_capacity(n_keep);
        let mut picks = Vec::new();
        for (i, n) in self.nodes()[..n_keep].iter().enumerate() {
            let mut m = n.masks();
            if depths[i] + 1 == depth {
                let nm = n.node_mask();
                m.leaf |= nm;
                m.boundary |= nm;
            }
            for c in 0..8u8 {
                match n.child(c) {
                    Child::Leaf { leaf, .. } => picks.push(Pick::Leaf(leaf)),
                    Child::Node(j) if depths[i] + 1 == depth => picks.push(Pick::Node(j)),
                    _ => {}
                }
            }
            masks.push(m);
        }
        let mut t = self.tree_from_picks(depth, Root::Node, &masks, &picks, agg);
        t.set_aggregates(Some(agg.prefix(n_keep)));
        t
    }

    fn tree_from_picks(&self, depth: u8, root: Root, masks: &[Masks], picks: &[Pick], agg: &Aggregates) -> Tree {
        let ch = self.channels();
        let normal = ch.normal.as_ref().map(|leaf_n| {
            let agg_n = agg.normal.as_ref().expect("aggregates mirror the normal channel");
            match (leaf_n, agg_n) {
                (Normals::F32x3(l), Normals::F32x3(a)) => Normals::F32x3(gather(l, a, picks)),
                (Normals::Oct32(l), Normals::Oct32(a)) => Normals::Oct32(gather(l, a, picks)),
                (Normals::Oct16(l), Normals::Oct16(a)) => Normals::Oct16(gather(l, a, picks)),
                _ => unreachable!("aggregates mirror the normal encoding"),
            }
        });
        let colour = ch.colour.as_ref().map(|c| {
            let a = agg.colour.as_ref().expect("aggregates mirror the colour channel");
            let v: Vec<[u8; 3]> = picks
                .iter()
                .map(|p| match *p {
                    Pick::Leaf(l) => c.get(l as usize),
                    Pick::Node(j) => a[j as usize],
                })
                .collect();
            let enc = match c {
                Colours::Rgb8(_) => ColourEncoding::Rgb8,
                Colours::Palette { .. } => ColourEncoding::Palette,
            };
            Colours::encode(enc, &v)
        });
        let diffuse = ch.diffuse.as_ref().map(|d| {
            picks
                .iter()
                .map(|p| match *p {
                    Pick::Leaf(l) => d[l as usize],
                    Pick::Node(_) => 0,
                })
                .collect()
        });
        // A node that becomes a leaf has no plane of its own (its cell's
        // entry is the hit); leaves kept keep theirs.
        let surface = ch.surface.as_ref().map(|sf| crate::channel::Surfaces {
            offsets: picks
                .iter()
                .map(|p| match *p {
                    Pick::Leaf(l) => sf.offsets[l as usize],
                    Pick::Node(_) => crate::surface::NO_PLANE,
                })
                .collect(),
            fit: sf.fit,
        });
        let channels = crate::channel::Channels {
            normal,
            colour,
            diffuse,
            surface,
        };
        Tree::from_bfs(self.form(), depth, *self.frame(), root, masks, channels)
            .expect("truncating a valid tree gives a valid tree")
    }
}

/// Where a truncated tree's leaf takes its channel values from.
#[derive(Clone, Copy)]
enum Pick {
    Leaf(u32),
    Node(u32),
}

fn gather<T: Copy>(leaf: &[T], agg: &[T], picks: &[Pick]) -> Vec<T> {
    picks
        .iter()
        .map(|p| match *p {
            Pick::Leaf(l) => leaf[l as usize],
            Pick::Node(j) => agg[j as usize],
        })
        .collect()
}

/// The aggregates of `tree` under `filter`.
fn compute(tree: &Tree, filter: ColourFilter) -> Aggregates {
    let nodes = tree.nodes();
    let n = nodes.len();
    let depths = node_depths(tree);
    let ch = tree.channels();
    let mut acc = vec![Acc::default(); n];
    for i in (0..n).rev() {
        let node = &nodes[i];
        let child_depth = depths[i] as u32 + 1;
        let mut a = Acc::default();
        for c in 0..8u8 {
            let (w, normal, colour, vol) = match node.child(c) {
                Child::Empty => continue,
                Child::Node(j) => {
                    let s = &acc[j as usize];
                    let nm = s.normal;
                    (s.w, nm, ChildColour::Node(s.colour, s.dom), s.volume)
                }
                Child::Leaf { leaf, kind } => {
                    let vol = volume(child_depth);
                    if !kind.is_boundary() {
                        a.volume += vol;
                        continue;
                    }
                    let w = area(child_depth);
                    let nm = ch
                        .normal
                        .as_ref()
                        .map_or([0.0; 3], |x| x.get(leaf as usize).map(f64::from));
                    let col = ch.colour.as_ref().map_or([0; 3], |x| x.get(leaf as usize));
                    (w, nm.map(|x| x * w), ChildColour::Leaf(col), vol)
                }
            };
            a.w += w;
            a.volume += vol;
            for (acc, v) in a.normal.iter_mut().zip(normal) {
                *acc += v;
            }
            let (sum, dom) = match colour {
                ChildColour::Leaf(col) => (col.map(|x| x as f64 * w), col),
                ChildColour::Node(sum, dom) => (sum, dom),
            };
            for (acc, v) in a.colour.iter_mut().zip(sum) {
                *acc += v;
            }
            if w > a.dom_w {
                a.dom_w = w;
                a.dom = dom;
            }
        }
        // The mean colour is what a parent's dominant filter sees of a node.
        if filter == ColourFilter::Mean {
            a.dom = mean_colour(&a);
        }
        acc[i] = a;
    }
    let coverage = acc
        .iter()
        .zip(&depths)
        .map(|(a, &d)| (a.volume / volume(d as u32) * 255.0).round().clamp(0.0, 255.0) as u8)
        .collect();
    let normal = ch.normal.as_ref().map(|leaf_n| {
        let enc: NormalEncoding = leaf_n.encoding();
        let mut out = Normals::with_capacity(enc, n);
        for a in &acc {
            out.push(mean_normal(a));
        }
        out
    });
    let colour = ch.colour.as_ref().map(|_| {
        acc.iter()
            .map(|a| match filter {
                ColourFilter::Mean => mean_colour(a),
                ColourFilter::Dominant => a.dom,
            })
            .collect()
    });
    Aggregates {
        filter,
        coverage,
        normal,
        colour,
    }
}

enum ChildColour {
    Leaf([u8; 3]),
    /// A node's weighted colour sum and its dominant colour.
    Node([f64; 3], [u8; 3]),
}

fn mean_normal(a: &Acc) -> [f32; 3] {
    let l = (a.normal[0] * a.normal[0] + a.normal[1] * a.normal[1] + a.normal[2] * a.normal[2]).sqrt();
    if l > 1e-12 * a.w.max(1.0) && l.is_finite() {
        a.normal.map(|c| (c / l) as f32)
    } else {
        [0.0, 0.0, 1.0]
    }
}

fn mean_colour(a: &Acc) -> [u8; 3] {
    if a.w <= 0.0 {
        return [0; 3];
    }
    a.colour.map(|c| (c / a.w).round().clamp(0.0, 255.0) as u8)
}
