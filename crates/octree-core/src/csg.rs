//! Boolean operations on two volume-form trees: union, intersection,
//! difference and symmetric difference, node by node with terms, without
//! re-voxelising either solid.
//!
//! Both trees are walked together from the root. Where both sides of a cell
//! are leaves, one rule (the table below) gives the result leaf; where one
//! side is a node, the other side's leaf is pushed down to the eight
//! children, unless that leaf decides the cell on its own (full in a union,
//! empty in an intersection, an empty minuend or a full subtrahend). The
//! result is written straight into per-level lists in depth-first order,
//! which within one level is breadth-first order, as the builder does, and
//! [`Tree::from_bfs`] validates it.
//!
//! Not here: shells (they hold no interior, so they cannot be combined),
//! re-sampling a solid, or anything finer than the voxels the two trees
//! already hold.
//!
//! # What a cell holds
//!
//! Each side of a cell is *empty*, *full* (an interior voxel, an interior
//! term, or a boundary term: a boundary term is a full leaf that happens to
//! lie on the root cube), *surface* (a boundary voxel: partly full, its
//! occupancy below voxel resolution unknown) or a *node*. A leaf above the
//! depth limit stands for the same value in each of its sub-cells, so a
//! surface leaf pushed down becomes eight surface cells with its attributes.
//! With that reading the result is *pointwise*: expand both trees to the
//! deeper of the two depths, apply the table to each cell, and the expanded
//! result is what [`combine`] returns (collapsing eight full children into
//! one term changes no cell).
//!
//! | A \ B       | empty   | full             | surface `sb`              |
//! |-------------|---------|------------------|---------------------------|
//! | **union**   |         |                  |                           |
//! | empty       | empty   | full (B)         | `sb`                      |
//! | full        | full(A) | full (A)         | full (A)                  |
//! | surface `sa`| `sa`    | full (B)         | `sa`                      |
//! | **intersection** |    |                  |                           |
//! | empty       | empty   | empty            | empty                     |
//! | full        | empty   | full (B)         | `sb`                      |
//! | surface `sa`| empty   | `sa`             | `sa`                      |
//! | **A − B**   |         |                  |                           |
//! | empty       | empty   | empty            | empty                     |
//! | full        | full(A) | empty            | cut: −normal(`sb`), colour(A) |
//! | surface `sa`| `sa`    | empty            | `sa`                      |
//! | **xor** = (A − B) ∪ (B − A) | |          |                           |
//! | empty       | empty   | full (B)         | `sb`                      |
//! | full        | full(A) | empty            | cut: −normal(`sb`), colour(A) |
//! | surface `sa`| `sa`    | cut: −normal(`sa`), colour(B) | `sa`         |
//!
//! "(A)" names whose attributes a full result carries: its colour becomes a
//! boundary term's colour and a cut surface's colour. A surviving surface
//! keeps its normal bit for bit and its colour; a surface made by a cut takes
//! the cutting solid's normal, flipped, and the colour of the full leaf it
//! cuts (for a builder's interior leaf that is the tree's fill colour, the
//! colour of its first boundary leaf). Full colours are kept loosely: a
//! deciding full leaf against a node keeps its own colour over the whole
//! cell, and eight full children collapsed into a term keep child 0's; only
//! boundary terms and later cuts show them.
//!
//! A surface leaf above the depth limit (from a local depth limit, or from
//! the shallower tree) against a node is pushed down like any leaf: in a
//! union it stays surface where the other side is empty or surface and
//! yields to full cells; in an intersection it survives where the other side
//! is occupied; as a minuend it survives where the subtrahend is not full;
//! as a subtrahend it cuts the other side's full cells. So the finer tree's
//! detail is kept, and the result grows only by the other side's nodes.
//!
//! # Approximations at voxel resolution
//!
//! Surface against surface is a surface with A's attributes in every
//! operation: below voxel resolution neither side knows which part of the
//! cell it fills, so the result keeps the cell (it may be full, or empty,
//! in the true solid). In particular `A − A` and `A xor A` are A's surface
//! layer, not empty. This is exactly what a direct build gives with the
//! conservative rule "inside when the members' classes decide it, outside
//! when they decide it, boundary otherwise" (which [`crate::Union`] uses).
//! Against the true combined solid, cell by cell (with exact input trees):
//! - union: the occupied cells are exact; a cell inside the union but inside
//!   neither operand stays a surface, and it is a surface in both;
//! - intersection: the full cells are exact; an extra occupied cell is a
//!   surface in both operands;
//! - difference: the occupied cells cover the solid, extra ones lie in B's
//!   surface layer; the full cells cover its inside, extra ones only touch
//!   B's surface on their boundary.
//!
//! Keeping those cells is what keeps the result closed. In a volume tree
//! built from a solid, a full cell is never adjacent (by face, edge or
//! corner) to an empty one: a full cell's closed box lies strictly inside,
//! so every neighbour meets the interior. After `A − B` a full cell is (A
//! full, B empty); each neighbour is (A full or surface, B empty or surface),
//! and the table maps all four pairs to full or surface. So cells of A that
//! were interior stay behind the cut layer (B's surface voxels become cut
//! surfaces) and no interior leaf is exposed, which is why no interior leaf
//! has to become a boundary leaf. The same check holds for the other three
//! operations. Dropping surface − surface cells instead would make `A − A`
//! empty but would open holes where the two surfaces cross.
//!
//! # Result
//!
//! Depth: the larger of the two. Kinds: a full leaf with a face on the root
//! cube is a boundary term with that face's outward normal (the first in the
//! order −X, +X, −Y, +Y, −Z, +Z, as the builder picks it); other full leaves
//! are interior voxels at the depth limit and interior terms above it,
//! except that an input's interior voxel that survives whole (made at a
//! local depth limit, see [`crate::Solid::depth_limit`]) stays a voxel; a
//! surface is a boundary voxel at whatever depth it has. Channels: the
//! common spec; normals of surviving surfaces are copied as stored (an
//! octahedral decode and re-encode is not the identity on every code), cut
//! and face normals encoded afresh; interior leaves carry a zero normal and
//! the fill colour, as the builder's do; a precomputed diffuse channel is
//! reset to zero, since the lighting it held no longer matches.

use crate::channel::{ChannelSpec, Channels, ColourEncoding, Colours, NormalEncoding, Normals, oct_decode, oct_encode};
use crate::error::{Error, ErrorKind};
use crate::frame::CellBox;
use crate::node::{Child, Masks, NodeKind};
use crate::tree::{Form, Root, Tree};

/// A boolean operation on two solids A and B.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    /// A ∪ B.
    Union,
    /// A ∩ B.
    Intersection,
    /// A − B: A with B cut away.
    Difference,
    /// (A − B) ∪ (B − A).
    Xor,
}

impl Op {
    /// Every operation, in declaration order.
    pub const ALL: [Op; 4] = [Op::Union, Op::Intersection, Op::Difference, Op::Xor];

    /// The name used by `octree csg`: `"union"`, `"intersection"`,
    /// `"difference"` or `"xor"`.
    pub fn name(self) -> &'static str {
        match self {
            Op::Union => "union",
            Op::Intersection => "intersection",
            Op::Difference => "difference",
            Op::Xor => "xor",
        }
    }
}

/// Combine two volume-form trees cell by cell (see the module docs for the
/// rules). O(nodes of A + nodes of B + nodes of the result); no allocation
/// per node beyond the result's own lists.
///
/// # Errors
/// `ErrorKind::Invalid` when either tree is a shell, the frames differ, or
/// the channel specs differ (a palette against RGB colours is accepted: a
/// palette falls back to RGB past 256 colours, so the two can come from the
/// same scene; the result then asks for a palette, which falls back in turn).
///
/// # Examples
/// ```
/// use octree_core::{BuildOptions, Form, Frame, Op, Sphere, build, combine};
///
/// let opts = BuildOptions { depth: 5, form: Form::Volume, frame: Some(Frame::UNIT), ..Default::default() };
/// let ball = |x: f64| Sphere { centre: [x, 8192.0, 8192.0], radius: 4000.0, colour: [200, 30, 30] };
/// let a = build(&ball(6000.0), &opts, &|_| {}).unwrap();
/// let b = build(&ball(10000.0), &opts, &|_| {}).unwrap();
/// let lens = combine(&a, &b, Op::Intersection).unwrap();
/// assert!(lens.kind_counts().boundary_voxel > 0);
/// ```
pub fn combine(a: &Tree, b: &Tree, op: Op) -> Result<Tree, Error> {
    let bad = |msg: String| Err(Error::new(ErrorKind::Invalid(msg)));
    for (name, t) in [("A", a), ("B", b)] {
        if t.form() != Form::Volume {
            return bad(format!(
                "{} of {name} needs the volume form, not the {} form",
                op.name(),
                t.form().name()
            ));
        }
    }
    if a.frame() != b.frame() {
        return bad(format!(
            "{} of trees in different frames: {:?} and {:?}",
            op.name(),
            a.frame(),
            b.frame()
        ));
    }
    let spec = common_spec(a.channel_spec(), b.channel_spec()).ok_or_else(|| {
        Error::new(ErrorKind::Invalid(format!(
            "{} of trees with different channels: {:?} and {:?}",
            op.name(),
            a.channel_spec(),
            b.channel_spec()
        )))
    })?;
    let c = Combiner {
        a: Input { tree: a },
        b: Input { tree: b },
        op,
        depth: a.depth().max(b.depth()),
        spec,
    };
    let mut levels = Levels::default();
    let res = c.rec(
        CellBox::ROOT,
        c.a.side(a.root_child()),
        c.b.side(b.root_child()),
        &mut levels,
        0,
    );
    c.finish_tree(res, levels)
}

/// The spec of the result, or `None` when the two cannot be combined.
fn common_spec(a: ChannelSpec, b: ChannelSpec) -> Option<ChannelSpec> {
    if a.normal != b.normal || a.diffuse != b.diffuse || a.colour.is_some() != b.colour.is_some() {
        return None;
    }
    let colour = match (a.colour, b.colour) {
        (Some(x), Some(y)) if x != y => Some(ColourEncoding::Palette),
        (x, _) => x,
    };
    // A cut leaf's plane would be the input's, not the result's surface: the
    // result has no surface channel (build the combination from its sources
    // for one).
    Some(ChannelSpec {
        colour,
        surface: None,
        ..a
    })
}

/// A normal as stored in the (common) normal encoding, so that a surviving
/// surface keeps its stored value bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
enum StoredNormal {
    /// `F32x3`, or no normal channel at all (then always zero).
    Vector([f32; 3]),
    /// An octahedral code, `Oct32` or `Oct16`.
    Code(u32),
}

/// Bits per octahedral component of an encoding; `None` for `F32x3`.
fn oct_bits(enc: NormalEncoding) -> Option<u32> {
    match enc {
        NormalEncoding::F32x3 => None,
        NormalEncoding::Oct32 => Some(16),
        NormalEncoding::Oct16 => Some(8),
    }
}

/// Surface attributes of one leaf.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Attr {
    normal: StoredNormal,
    colour: [u8; 3],
}

/// What a cell holds on one side, or in the result, when it is uniform.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Cell {
    Empty,
    /// Full; the attributes are the leaf's own (its colour is what a cut
    /// surface or a boundary term made from it takes). The flag is set when
    /// this is an input's interior voxel at that voxel's own cell: a voxel
    /// made at a local depth limit above the tree depth stays a voxel.
    Full(Attr, bool),
    /// A boundary voxel.
    Surface(Attr),
}

/// One side of a cell during the descent.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Side {
    Leaf(Cell),
    /// Node index in that side's tree.
    Node(u32),
}

/// The outcome of combining one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Res {
    Leaf(Cell),
    /// An intermediate node, already written to the level lists.
    Node,
}

/// The table of the module docs, for two uniform cells. `flip` turns a
/// surface normal into a cut surface's normal.
fn apply(op: Op, a: Cell, b: Cell, flip: &impl Fn(StoredNormal) -> StoredNormal) -> Cell {
    use Cell::{Empty, Full, Surface};
    match op {
        Op::Union => match (a, b) {
            (Full(..), _) => a,
            (_, Full(..)) | (Empty, _) => b,
            (Surface(_), _) => a,
        },
        Op::Intersection => match (a, b) {
            (Empty, _) | (_, Empty) => Empty,
            (Full(..), _) => b,
            (Surface(_), _) => a,
        },
        Op::Difference => match (a, b) {
            (Empty, _) | (_, Full(..)) => Empty,
            (_, Empty) | (Surface(_), Surface(_)) => a,
            (Full(fa, _), Surface(sb)) => Surface(Attr {
                normal: flip(sb.normal),
                colour: fa.colour,
            }),
        },
        Op::Xor => apply(
            Op::Union,
            apply(Op::Difference, a, b, flip),
            apply(Op::Difference, b, a, flip),
            flip,
        ),
    }
}

/// The result when one side is the leaf `leaf` (A's when `on_a`) and the
/// other a node, if `leaf` decides the cell whatever the node holds.
fn absorb(op: Op, leaf: Cell, on_a: bool) -> Option<Cell> {
    match (op, leaf, on_a) {
        (Op::Union, Cell::Full(..), _) => Some(leaf),
        (Op::Intersection, Cell::Empty, _) => Some(Cell::Empty),
        (Op::Difference, Cell::Empty, true) | (Op::Difference, Cell::Full(..), false) => Some(Cell::Empty),
        _ => None,
    }
}

/// One input tree.
struct Input<'t> {
    tree: &'t Tree,
}

impl Input<'_> {
    fn attr(&self, leaf: u32) -> Attr {
        let ch = self.tree.channels();
        let i = leaf as usize;
        let normal = match &ch.normal {
            None => StoredNormal::Vector([0.0; 3]),
            Some(Normals::F32x3(v)) => StoredNormal::Vector(v[i]),
            Some(Normals::Oct32(v)) => StoredNormal::Code(v[i]),
            Some(Normals::Oct16(v)) => StoredNormal::Code(u32::from(v[i])),
        };
        Attr {
            normal,
            colour: ch.colour.as_ref().map_or([0; 3], |c| c.get(i)),
        }
    }

    fn side(&self, child: Child) -> Side {
        match child {
            Child::Empty => Side::Leaf(Cell::Empty),
            Child::Node(i) => Side::Node(i),
            Child::Leaf {
                leaf,
                kind: NodeKind::BoundaryVoxel,
            } => Side::Leaf(Cell::Surface(self.attr(leaf))),
            Child::Leaf { leaf, kind } => Side::Leaf(Cell::Full(self.attr(leaf), kind == NodeKind::InteriorVoxel)),
        }
    }

    /// The eight children of a side: a node's own, or a leaf pushed down
    /// (a pushed-down voxel's parts are no longer that voxel).
    fn children(&self, side: Side) -> [Side; 8] {
        match side {
            Side::Node(i) => {
                let node = self.tree.node(i);
                std::array::from_fn(|c| self.side(node.child(c as u8)))
            }
            Side::Leaf(Cell::Full(f, _)) => [Side::Leaf(Cell::Full(f, false)); 8],
            leaf => [leaf; 8],
        }
    }
}

/// Attributes gathered for one result leaf.
#[derive(Clone, Copy, Debug)]
struct LeafRec {
    normal: StoredNormal,
    colour: [u8; 3],
    /// An interior voxel or term: its colour becomes the fill colour.
    interior: bool,
}

/// Per relative level: the masks of its nodes and the leaf records of the
/// leaf children of its nodes, both in depth-first (= breadth-first) order.
#[derive(Default)]
struct Levels {
    masks: Vec<Vec<Masks>>,
    leaves: Vec<Vec<LeafRec>>,
}

struct Combiner<'t> {
    a: Input<'t>,
    b: Input<'t>,
    op: Op,
    depth: u8,
    spec: ChannelSpec,
}

impl Combiner<'_> {
    /// A normal in the result's encoding from a unit vector.
    fn encode(&self, v: [f32; 3]) -> StoredNormal {
        match self.spec.normal.and_then(oct_bits) {
            Some(bits) => StoredNormal::Code(oct_encode(v, bits)),
            None => StoredNormal::Vector(v),
        }
    }

    /// The cut surface's normal: the stored normal decoded, negated and
    /// encoded again.
    fn flip(&self, n: StoredNormal) -> StoredNormal {
        let v = match (n, self.spec.normal.and_then(oct_bits)) {
            (StoredNormal::Vector(v), _) => v,
            (StoredNormal::Code(c), Some(bits)) => oct_decode(c, bits),
            (StoredNormal::Code(_), None) => unreachable!("octahedral codes come only from an octahedral channel"),
        };
        self.encode(v.map(|x| -x))
    }

    /// Combine `cell`, whose sides are `a` and `b`, at relative level `rel`.
    fn rec(&self, cell: CellBox, a: Side, b: Side, out: &mut Levels, rel: usize) -> Res {
        let flip = |n| self.flip(n);
        match (a, b) {
            (Side::Leaf(la), Side::Leaf(lb)) => return Res::Leaf(apply(self.op, la, lb, &flip)),
            (Side::Leaf(la), Side::Node(_)) => {
                if let Some(r) = absorb(self.op, la, true) {
                    return Res::Leaf(r);
                }
            }
            (Side::Node(_), Side::Leaf(lb)) => {
                if let Some(r) = absorb(self.op, lb, false) {
                    return Res::Leaf(r);
                }
            }
            (Side::Node(_), Side::Node(_)) => {}
        }
        debug_assert!(cell.depth() < self.depth, "a node at the depth limit");
        let ka = self.a.children(a);
        let kb = self.b.children(b);
        let mut kids = [Res::Node; 8];
        for (c, k) in kids.iter_mut().enumerate() {
            *k = self.rec(cell.child(c as u8), ka[c], kb[c], out, rel + 1);
        }
        self.finish_node(cell, kids, out, rel)
    }

    /// Turn the results of a cell's eight children into a node (written to
    /// `out` at `rel`), or collapse them: eight full children are one term,
    /// eight empty ones are nothing. Eight surfaces stay eight voxels, as a
    /// build would leave them.
    fn finish_node(&self, cell: CellBox, kids: [Res; 8], out: &mut Levels, rel: usize) -> Res {
        if let Res::Leaf(Cell::Full(first, _)) = kids[0]
            && kids.iter().all(|k| matches!(k, Res::Leaf(Cell::Full(..))))
        {
            // The term takes child 0's colour, which only a boundary term
            // shows.
            return Res::Leaf(Cell::Full(first, false));
        }
        let mut m = Masks::default();
        let mut recs = [None; 8];
        for (c, k) in kids.iter().enumerate() {
            let bit = 1u8 << c;
            let (kind, rec) = match *k {
                Res::Leaf(Cell::Empty) => continue,
                Res::Node => {
                    m.child |= bit;
                    continue;
                }
                Res::Leaf(Cell::Surface(s)) => (
                    NodeKind::BoundaryVoxel,
                    LeafRec {
                        normal: s.normal,
                        colour: s.colour,
                        interior: false,
                    },
                ),
                Res::Leaf(Cell::Full(f, voxel)) => self.full_leaf(cell.child(c as u8), f, voxel),
            };
            m.child |= bit;
            m.leaf |= bit;
            if kind.is_boundary() {
                m.boundary |= bit;
            }
            if matches!(kind, NodeKind::InteriorTerm | NodeKind::BoundaryTerm) {
                m.term |= bit;
            }
            recs[c] = Some(rec);
        }
        if m.child == 0 {
            return Res::Leaf(Cell::Empty);
        }
        while out.masks.len() <= rel {
            out.masks.push(Vec::new());
            out.leaves.push(Vec::new());
        }
        out.masks[rel].push(m);
        out.leaves[rel].extend(recs.iter().flatten());
        Res::Node
    }

    /// The kind and record of a full result leaf at `cell`; `voxel` keeps an
    /// input's interior voxel a voxel above the tree depth.
    fn full_leaf(&self, cell: CellBox, f: Attr, voxel: bool) -> (NodeKind, LeafRec) {
        if let Some(n) = cell.root_face_normal() {
            let rec = LeafRec {
                normal: self.encode(n),
                colour: f.colour,
                interior: false,
            };
            return (NodeKind::BoundaryTerm, rec);
        }
        let kind = if voxel || cell.depth() >= self.depth {
            NodeKind::InteriorVoxel
        } else {
            NodeKind::InteriorTerm
        };
        let rec = LeafRec {
            normal: self.encode([0.0; 3]),
            colour: f.colour,
            interior: true,
        };
        (kind, rec)
    }

    fn finish_tree(&self, res: Res, levels: Levels) -> Result<Tree, Error> {
        let (root, leaves): (Root, Vec<LeafRec>) = match res {
            Res::Leaf(Cell::Empty) => (Root::Empty, Vec::new()),
            Res::Leaf(Cell::Surface(s)) => (
                Root::Leaf(NodeKind::BoundaryVoxel),
                vec![LeafRec {
                    normal: s.normal,
                    colour: s.colour,
                    interior: false,
                }],
            ),
            Res::Leaf(Cell::Full(f, voxel)) => {
                let (kind, rec) = self.full_leaf(CellBox::ROOT, f, voxel);
                (Root::Leaf(kind), vec![rec])
            }
            Res::Node => (Root::Node, levels.leaves.into_iter().flatten().collect()),
        };
        let masks: Vec<Masks> = levels.masks.into_iter().flatten().collect();
        // As in the builder: interior leaves repeat the first boundary leaf's
        // colour, so that they add no palette entry.
        let fill = leaves.iter().find(|r| !r.interior).map_or([0; 3], |r| r.colour);
        let colours: Vec<[u8; 3]> = leaves
            .iter()
            .map(|r| if r.interior { fill } else { r.colour })
            .collect();
        let normal = self.spec.normal.map(|enc| match enc {
            NormalEncoding::F32x3 => Normals::F32x3(
                leaves
                    .iter()
                    .map(|r| match r.normal {
                        StoredNormal::Vector(v) => v,
                        StoredNormal::Code(_) => unreachable!("F32x3 normals are vectors"),
                    })
                    .collect(),
            ),
            NormalEncoding::Oct32 | NormalEncoding::Oct16 => {
                let codes = leaves.iter().map(|r| match r.normal {
                    StoredNormal::Code(c) => c,
                    StoredNormal::Vector(_) => unreachable!("octahedral normals are codes"),
                });
                if enc == NormalEncoding::Oct32 {
                    Normals::Oct32(codes.collect())
                } else {
                    Normals::Oct16(codes.map(|c| c as u16).collect())
                }
            }
        });
        let channels = Channels {
            normal,
            colour: self.spec.colour.map(|e| Colours::encode(e, &colours)),
            diffuse: self.spec.diffuse.then(|| vec![0; leaves.len()]),
            surface: None,
        };
        Tree::from_bfs(Form::Volume, self.depth, *self.a.tree.frame(), root, &masks, channels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attr(n: f32, c: u8) -> Attr {
        Attr {
            normal: StoredNormal::Vector([n, 0.0, 0.0]),
            colour: [c; 3],
        }
    }

    fn flip(n: StoredNormal) -> StoredNormal {
        match n {
            StoredNormal::Vector(v) => StoredNormal::Vector(v.map(|x| -x)),
            c => c,
        }
    }

    fn cells() -> [Cell; 6] {
        [
            Cell::Empty,
            Cell::Full(attr(0.0, 1), false),
            Cell::Surface(attr(1.0, 2)),
            Cell::Empty,
            Cell::Full(attr(0.0, 3), true),
            Cell::Surface(attr(0.5, 4)),
        ]
    }

    /// A shortcut taken against a node must be what the table gives for
    /// every cell the node could hold: the same cell, except that a full
    /// result may carry the other side's colour (a full union of mixed
    /// colours keeps one, as a collapse into a term does).
    #[test]
    fn absorbing_leaves_agree_with_the_table() {
        for op in Op::ALL {
            for leaf in cells() {
                for on_a in [true, false] {
                    let Some(r) = absorb(op, leaf, on_a) else { continue };
                    for other in cells() {
                        let (a, b) = if on_a { (leaf, other) } else { (other, leaf) };
                        let want = apply(op, a, b, &flip);
                        let same = match (want, r) {
                            (Cell::Full(..), Cell::Full(..)) => true,
                            _ => want == r,
                        };
                        assert!(same, "{op:?} {a:?} {b:?}: shortcut {r:?}, table {want:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn cut_surfaces_take_the_flipped_normal_and_the_full_colour() {
        let (f, s) = (Cell::Full(attr(0.0, 7), false), Cell::Surface(attr(1.0, 9)));
        let cut = Cell::Surface(Attr {
            normal: StoredNormal::Vector([-1.0, 0.0, 0.0]),
            colour: [7; 3],
        });
        assert_eq!(apply(Op::Difference, f, s, &flip), cut);
        assert_eq!(apply(Op::Xor, f, s, &flip), cut);
        assert_eq!(apply(Op::Xor, s, f, &flip), cut);
        assert_eq!(apply(Op::Difference, s, s, &flip), s);
    }
}
