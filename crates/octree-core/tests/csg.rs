//! Boolean operations (`combine`): against a pointwise reference on random
//! trees, algebraic identities, direct builds of the combined solid, the
//! exact integer geometry of sphere/box combinations, and the typed errors.
//!
//! Every tree lives in `Frame::UNIT` with integer solids, so the builder's
//! class of each cell is exact, and so are the brute-force classifiers here.
//! The reference expands both inputs to the deeper depth (a leaf stands for
//! its value in each sub-cell) and applies the table of `csg`'s docs, written
//! out again independently below. Not here: the builder itself (see
//! `tests/build.rs`).

use std::collections::HashSet;

use octree_core::{
    Aabb, BoxSolid, BuildOptions, CellBox, ChannelSpec, Class, ColourEncoding, ErrorKind, Form, Frame, NodeKind,
    NormalEncoding, Op, Solid, Sphere, Surface, Tree, Union, build, combine,
};
use proptest::prelude::*;

// ---------------------------------------------------------------------------
// Expanded trees.

/// What one finest-depth cell holds: empty, full (with the colour its leaf
/// stores) or surface (normal and colour).
#[derive(Clone, Copy, Debug, PartialEq)]
enum G {
    E,
    F([u8; 3]),
    S([f32; 3], [u8; 3]),
}

impl G {
    fn occupied(self) -> bool {
        self != G::E
    }

    fn full(self) -> bool {
        matches!(self, G::F(_))
    }

    fn surface(self) -> bool {
        matches!(self, G::S(..))
    }

    /// 0 empty, 1 full, 2 surface: the occupancy class without attributes.
    fn class(self) -> u8 {
        match self {
            G::E => 0,
            G::F(_) => 1,
            G::S(..) => 2,
        }
    }
}

/// A tree expanded to every cell at depth `d` (index `x << 2d | y << d | z`).
struct Grid {
    d: u8,
    cells: Vec<G>,
}

impl Grid {
    /// Asserts that leaves are disjoint and no deeper than `d`.
    fn of(tree: &Tree, d: u8) -> Grid {
        let n = 1usize << d;
        let mut cells = vec![None; n * n * n];
        let ch = tree.channels();
        tree.for_each_leaf(|cell, kind, leaf| {
            assert!(cell.depth() <= d, "leaf {cell:?} is deeper than {d}");
            let i = leaf as usize;
            let normal = ch.normal.as_ref().map_or([0.0; 3], |nm| nm.get(i));
            let colour = ch.colour.as_ref().map_or([0; 3], |c| c.get(i));
            let g = if kind == NodeKind::BoundaryVoxel {
                G::S(normal, colour)
            } else {
                G::F(colour)
            };
            let s = 1u32 << (d - cell.depth());
            let c = cell.cell().map(|v| v * s);
            for x in c[0]..c[0] + s {
                for y in c[1]..c[1] + s {
                    for z in c[2]..c[2] + s {
                        let j = ((x as usize) << (2 * d)) | ((y as usize) << d) | z as usize;
                        assert!(cells[j].is_none(), "leaves overlap at {:?}", [x, y, z]);
                        cells[j] = Some(g);
                    }
                }
            }
        });
        Grid {
            d,
            cells: cells.into_iter().map(|g| g.unwrap_or(G::E)).collect(),
        }
    }

    fn coords(&self, j: usize) -> [u32; 3] {
        let (d, m) = (self.d as usize, (1usize << self.d) - 1);
        [(j >> (2 * d)) as u32, ((j >> d) & m) as u32, (j & m) as u32]
    }

    fn cell(&self, j: usize) -> CellBox {
        CellBox::from_cell(self.coords(j), self.d).unwrap()
    }

    /// Whether no full cell has an empty neighbour (by face, edge or corner)
    /// inside the root: the interior is closed behind a surface layer.
    fn assert_closed(&self, what: &str) {
        let n = 1i64 << self.d;
        for (j, g) in self.cells.iter().enumerate() {
            if !g.full() {
                continue;
            }
            let c = self.coords(j).map(i64::from);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let q = [c[0] + dx, c[1] + dy, c[2] + dz];
                        if q.iter().any(|&v| v < 0 || v >= n) {
                            continue;
                        }
                        let k = ((q[0] as usize) << (2 * self.d)) | ((q[1] as usize) << self.d) | q[2] as usize;
                        assert!(
                            self.cells[k].occupied(),
                            "{what}: full cell {c:?} has the empty neighbour {q:?} at depth {}",
                            self.d
                        );
                    }
                }
            }
        }
    }
}

fn neg(n: [f32; 3]) -> [f32; 3] {
    n.map(|v| -v)
}

/// The table of `csg`'s module docs, written out again on expanded cells.
fn want(op: Op, a: G, b: G) -> G {
    use G::{E, F, S};
    match op {
        Op::Union => match (a, b) {
            (F(_), _) => a,
            (_, F(_)) => b,
            (S(..), _) => a,
            (E, _) => b,
        },
        Op::Intersection => match (a, b) {
            (E, _) | (_, E) => E,
            (F(_), _) => b,
            (S(..), _) => a,
        },
        Op::Difference => match (a, b) {
            (E, _) | (_, F(_)) => E,
            (_, E) => a,
            (F(ca), S(nb, _)) => S(neg(nb), ca),
            (S(..), S(..)) => a,
        },
        Op::Xor => match (a, b) {
            (E, E) | (F(_), F(_)) => E,
            (_, E) => a,
            (E, _) => b,
            (F(ca), S(nb, _)) => S(neg(nb), ca),
            (S(na, _), F(cb)) => S(neg(na), cb),
            (S(..), S(..)) => a,
        },
    }
}

/// Equal as the reference compares: full cells by class only (a full
/// cell's colour shows only on a boundary term or through a cut), surfaces
/// with their attributes.
fn same(got: G, want: G) -> bool {
    match (got, want) {
        (G::F(_), G::F(_)) => true,
        _ => got == want,
    }
}

/// Cells that are interior voxels in some input: the only full leaves above
/// the result's depth that may be voxels.
fn voxel_cells(trees: &[&Tree]) -> HashSet<CellBox> {
    let mut s = HashSet::new();
    for t in trees {
        t.for_each_leaf(|cell, kind, _| {
            if kind == NodeKind::InteriorVoxel {
                s.insert(cell);
            }
        });
    }
    s
}

/// The result's kinds: full leaves on the root cube are boundary terms with
/// that face's normal, other full leaves interior voxels at the depth limit
/// (or where an input had a voxel) and interior terms above it; interior
/// leaves carry the fill colour (the first boundary leaf's).
fn check_kinds(r: &Tree, inputs: &[&Tree]) {
    let voxels = voxel_cells(inputs);
    let ch = r.channels();
    let f32_normals = r.channel_spec().normal == Some(NormalEncoding::F32x3);
    let mut fill = None;
    let mut interior_colours = Vec::new();
    r.for_each_leaf(|cell, kind, leaf| {
        let i = leaf as usize;
        let colour = ch.colour.as_ref().map(|c| c.get(i));
        match kind {
            NodeKind::BoundaryVoxel | NodeKind::BoundaryTerm => {
                fill = fill.or(colour);
            }
            _ => interior_colours.push(colour),
        }
        match kind {
            NodeKind::Intermediate => unreachable!("leaves only"),
            NodeKind::BoundaryVoxel => {}
            NodeKind::BoundaryTerm => {
                let face = cell.root_face_normal();
                assert!(face.is_some(), "boundary term {cell:?} is not on the root cube");
                if f32_normals {
                    assert_eq!(ch.normal.as_ref().map(|n| n.get(i)), face, "{cell:?}");
                }
            }
            NodeKind::InteriorVoxel | NodeKind::InteriorTerm => {
                assert!(!cell.touches_root_face(), "{} {cell:?} on the root cube", kind.name());
                let at_limit = cell.depth() == r.depth();
                match kind {
                    NodeKind::InteriorVoxel => assert!(at_limit || voxels.contains(&cell), "voxel {cell:?}"),
                    _ => assert!(!at_limit, "term {cell:?} at the depth limit"),
                }
            }
        }
    });
    if let Some(fill) = fill {
        assert!(
            interior_colours.iter().all(|&c| c == Some(fill)),
            "interior leaves repeat {fill:?}"
        );
    }
}

/// `combine(a, b, op)` is the table applied cell by cell, with the right
/// kinds, closed if both inputs are.
fn check(a: &Tree, b: &Tree, op: Op) -> Tree {
    let r = combine(a, b, op).expect("combine succeeds");
    let d = a.depth().max(b.depth());
    assert_eq!(r.depth(), d);
    assert_eq!(r.form(), Form::Volume);
    assert_eq!(r.channel_spec(), a.channel_spec());
    let (ga, gb, gr) = (Grid::of(a, d), Grid::of(b, d), Grid::of(&r, d));
    for j in 0..gr.cells.len() {
        let w = want(op, ga.cells[j], gb.cells[j]);
        assert!(
            same(gr.cells[j], w),
            "{op:?} at {:?}: A {:?}, B {:?}: got {:?}, want {w:?}",
            gr.coords(j),
            ga.cells[j],
            gb.cells[j],
            gr.cells[j]
        );
    }
    check_kinds(&r, &[a, b]);
    ga.assert_closed("A");
    gb.assert_closed("B");
    gr.assert_closed(op.name());
    r
}

/// Every leaf as (cell, occupancy class), in leaf order.
fn leaf_classes(t: &Tree) -> Vec<(CellBox, bool)> {
    let mut v = Vec::new();
    t.for_each_leaf(|cell, kind, _| v.push((cell, kind == NodeKind::BoundaryVoxel)));
    v
}

/// Every leaf with its decoded channels, in leaf order.
type LeafView = (CellBox, NodeKind, Option<[f32; 3]>, Option<[u8; 3]>);

fn leaf_views(t: &Tree) -> Vec<LeafView> {
    let ch = t.channels();
    let mut v = Vec::new();
    t.for_each_leaf(|cell, kind, leaf| {
        let i = leaf as usize;
        v.push((
            cell,
            kind,
            ch.normal.as_ref().map(|n| n.get(i)),
            ch.colour.as_ref().map(|c| c.get(i)),
        ))
    });
    v
}

// ---------------------------------------------------------------------------
// Scenes.

const RED: [u8; 3] = [200, 30, 30];
const GREEN: [u8; 3] = [30, 200, 30];
const BLUE: [u8; 3] = [30, 30, 200];
const GREY: [u8; 3] = [128, 128, 128];
const COLOURS: [[u8; 3]; 4] = [RED, GREEN, BLUE, GREY];

/// An integer shape in `Frame::UNIT`.
#[derive(Clone, Copy, Debug)]
enum Shape {
    Ball {
        c: [i64; 3],
        r: i64,
        colour: [u8; 3],
    },
    Cuboid {
        min: [i64; 3],
        max: [i64; 3],
        colour: [u8; 3],
    },
}

impl Shape {
    fn solid(self) -> Box<dyn Solid + Send> {
        match self {
            Shape::Ball { c, r, colour } => Box::new(Sphere {
                centre: c.map(|v| v as f64),
                radius: r as f64,
                colour,
            }),
            Shape::Cuboid { min, max, colour } => Box::new(BoxSolid {
                aabb: Aabb::new(min.map(|v| v as f64), max.map(|v| v as f64)),
                colour,
            }),
        }
    }
}

/// A union of shapes at a depth; `coarse` gives the cells with `x` below
/// 8192 their own, shallower depth limit (as terrain does), which makes
/// boundary voxels and interior voxels above the tree depth.
#[derive(Clone, Debug)]
struct Scene {
    shapes: Vec<Shape>,
    depth: u8,
    coarse: Option<u8>,
}

/// A solid whose low-X half stops at a shallower depth.
struct Coarse {
    inner: Union,
    limit: u8,
}

impl Solid for Coarse {
    fn bounds(&self) -> Aabb {
        self.inner.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.inner.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        self.inner.surface(b)
    }
    fn depth_limit(&self, b: &Aabb) -> Option<u8> {
        (b.max[0] <= 8192.0).then_some(self.limit)
    }
}

fn f32_rgb() -> ChannelSpec {
    ChannelSpec {
        normal: Some(NormalEncoding::F32x3),
        colour: Some(ColourEncoding::Rgb8),
        diffuse: false,
        surface: None,
    }
}

fn opts(depth: u8, channels: ChannelSpec) -> BuildOptions {
    BuildOptions {
        depth,
        form: Form::Volume,
        channels,
        frame: Some(Frame::UNIT),
        ..BuildOptions::default()
    }
}

fn build_solid(solid: &dyn Solid, depth: u8, channels: ChannelSpec) -> Tree {
    build(solid, &opts(depth, channels), &|_| {}).expect("build succeeds")
}

impl Scene {
    fn tree(&self, channels: ChannelSpec) -> Tree {
        let u = Union::new(self.shapes.iter().map(|s| s.solid()).collect()).expect("at least one shape");
        match self.coarse {
            Some(limit) => build_solid(&Coarse { inner: u, limit }, self.depth, channels),
            None => build_solid(&u, self.depth, channels),
        }
    }
}

fn shape() -> impl Strategy<Value = Shape> {
    let colour = (0..COLOURS.len()).prop_map(|i| COLOURS[i]);
    let ball = (
        [0i64..=16384, 0i64..=16384, 0i64..=16384],
        800i64..=6000,
        colour.clone(),
    )
        .prop_map(|(c, r, colour)| Shape::Ball { c, r, colour });
    // Boxes may reach past the root cube (boundary terms) and often have
    // faces on cell planes (multiples of 512).
    let coord = prop_oneof![-2000i64..=15000, (-2i64..=30).prop_map(|k| k * 512)];
    let cuboid = (
        [coord.clone(), coord.clone(), coord],
        [1000i64..=9000, 1000i64..=9000, 1000i64..=9000],
        colour,
    )
        .prop_map(|(min, ext, colour)| Shape::Cuboid {
            min,
            max: [min[0] + ext[0], min[1] + ext[1], min[2] + ext[2]],
            colour,
        });
    prop_oneof![ball, cuboid]
}

fn scene() -> impl Strategy<Value = Scene> {
    (
        proptest::collection::vec(shape(), 1..=3),
        4u8..=6,
        proptest::option::weighted(0.25, 2u8..=3),
    )
        .prop_map(|(shapes, depth, coarse)| Scene { shapes, depth, coarse })
}

// ---------------------------------------------------------------------------
// Random trees.

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    /// Every operation on random pairs (depths 4-6, mixed, some with local
    /// depth limits) is the table applied to the expanded inputs, with the
    /// right kinds and depth, and leaves no interior cell exposed.
    #[test]
    fn combine_is_the_pointwise_table(sa in scene(), sb in scene()) {
        let (a, b) = (sa.tree(f32_rgb()), sb.tree(f32_rgb()));
        for op in Op::ALL {
            check(&a, &b, op);
        }
    }

    /// Identities: commutativity of union, intersection and xor (same leaf
    /// cells and classes; the attributes follow A); (A − B) ∪ (A ∩ B) = A
    /// as occupied cells; xor = (A − B) ∪ (B − A) as trees.
    #[test]
    fn identities(sa in scene(), sb in scene()) {
        let (a, b) = (sa.tree(f32_rgb()), sb.tree(f32_rgb()));
        let d = a.depth().max(b.depth());
        let c = |x: &Tree, y: &Tree, op| combine(x, y, op).unwrap();
        for op in [Op::Union, Op::Intersection, Op::Xor] {
            let (ab, ba) = (c(&a, &b, op), c(&b, &a, op));
            prop_assert_eq!(leaf_classes(&ab), leaf_classes(&ba), "{:?} commutes", op);
        }
        let diff = c(&a, &b, Op::Difference);
        let rec = c(&diff, &c(&a, &b, Op::Intersection), Op::Union);
        let (ga, gb, gr) = (Grid::of(&a, d), Grid::of(&b, d), Grid::of(&rec, d));
        for j in 0..ga.cells.len() {
            let (x, y, z) = (ga.cells[j], gb.cells[j], gr.cells[j]);
            prop_assert_eq!(z.occupied(), x.occupied(), "occupied at {:?}", ga.coords(j));
            // Only a full cell of A under B's surface changes class: A − B
            // cuts it into a surface there.
            let want = if x.full() && y.surface() { 2 } else { x.class() };
            prop_assert_eq!(z.class(), want, "class at {:?}: A {:?} B {:?}", ga.coords(j), x, y);
        }
        let xor = c(&a, &b, Op::Xor);
        prop_assert_eq!(xor, c(&diff, &c(&b, &a, Op::Difference), Op::Union));
    }

    /// A ∪ A and A ∩ A are A itself, bit for bit; A − A and A xor A are A's
    /// surface layer: exactly its boundary voxels, attributes and all, and
    /// nothing full (surface − surface is kept, see `csg`'s docs).
    #[test]
    fn a_with_itself(sa in scene()) {
        let a = sa.tree(f32_rgb());
        prop_assert_eq!(&combine(&a, &a, Op::Union).unwrap(), &a);
        prop_assert_eq!(&combine(&a, &a, Op::Intersection).unwrap(), &a);
        let layer: Vec<LeafView> =
            leaf_views(&a).into_iter().filter(|l| l.1 == NodeKind::BoundaryVoxel).collect();
        for op in [Op::Difference, Op::Xor] {
            let r = combine(&a, &a, op).unwrap();
            prop_assert_eq!(&leaf_views(&r), &layer, "{:?}", op);
        }
    }
}

#[test]
fn a_with_itself_in_every_encoding() {
    let s = Scene {
        shapes: vec![
            Shape::Ball {
                c: [6000, 7000, 8000],
                r: 4000,
                colour: RED,
            },
            Shape::Cuboid {
                min: [8000, -100, 3000],
                max: [15000, 9000, 16500],
                colour: BLUE,
            },
        ],
        depth: 6,
        coarse: None,
    };
    for normal in [None, Some(NormalEncoding::Oct16), Some(NormalEncoding::Oct32)] {
        for colour in [None, Some(ColourEncoding::Palette), Some(ColourEncoding::Rgb8)] {
            for diffuse in [false, true] {
                let spec = ChannelSpec {
                    normal,
                    colour,
                    diffuse,
                    surface: None,
                };
                let a = s.tree(spec);
                assert_eq!(combine(&a, &a, Op::Union).unwrap(), a, "{spec:?}");
                assert_eq!(combine(&a, &a, Op::Intersection).unwrap(), a, "{spec:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Direct builds of the combined solid.

/// The combined solid with the conservative class rule (inside or outside
/// when the members' classes decide it, boundary otherwise) and the table's
/// attributes; for a union this is what `Union` does.
struct Combined<'s> {
    a: &'s dyn Solid,
    b: &'s dyn Solid,
    op: Op,
}

fn to_g(c: Class) -> G {
    match c {
        Class::Outside => G::E,
        Class::Inside => G::F([0; 3]),
        Class::Boundary => G::S([0.0; 3], [0; 3]),
    }
}

impl Solid for Combined<'_> {
    fn bounds(&self) -> Aabb {
        self.a.bounds()
    }

    fn classify(&self, b: &Aabb) -> Class {
        match want(self.op, to_g(self.a.classify(b)), to_g(self.b.classify(b))) {
            G::E => Class::Outside,
            G::F(_) => Class::Inside,
            G::S(..) => Class::Boundary,
        }
    }

    fn surface(&self, bx: &Aabb) -> Surface {
        use Class::{Boundary, Inside, Outside};
        let (ca, cb) = (self.a.classify(bx), self.b.classify(bx));
        let (a, b) = (|| self.a.surface(bx), || self.b.surface(bx));
        let cut = |s: Surface, colour: [u8; 3]| Surface {
            normal: neg(s.normal),
            colour,
        };
        match (self.op, ca, cb) {
            (Op::Union, Inside, _) => a(),
            (Op::Union, _, Inside) => b(),
            (Op::Union, Boundary, _) => a(),
            (Op::Union, _, _) => b(),
            (Op::Intersection, Inside, _) => b(),
            (Op::Intersection, _, _) => a(),
            (Op::Difference, _, Outside) => a(),
            (Op::Difference, Inside, _) => cut(b(), a().colour),
            (Op::Difference, _, _) => a(),
            (Op::Xor, _, Outside) => a(),
            (Op::Xor, Outside, _) => b(),
            (Op::Xor, Inside, _) => cut(b(), a().colour),
            (Op::Xor, _, Inside) => cut(a(), b().colour),
            (Op::Xor, _, _) => a(),
        }
    }
}

fn ball(c: [i64; 3], r: i64, colour: [u8; 3]) -> Shape {
    Shape::Ball { c, r, colour }
}

fn cuboid(min: [i64; 3], max: [i64; 3], colour: [u8; 3]) -> Shape {
    Shape::Cuboid { min, max, colour }
}

/// Pairs of single shapes: overlapping, disjoint, nested, on cell planes,
/// and cut by the root cube (the last two share a colour: a term collapsed
/// from mixed full cells takes one child's colour, a build the solid's).
fn pairs() -> Vec<(Shape, Shape)> {
    vec![
        (
            ball([6000, 7000, 8000], 4000, RED),
            ball([9500, 8000, 7000], 3500, GREEN),
        ),
        (
            ball([6000, 7000, 8000], 4000, RED),
            cuboid([7000, 3000, 5000], [13000, 9000, 11000], BLUE),
        ),
        (
            cuboid([2048, 2048, 2048], [9216, 8192, 12288], GREY),
            ball([8000, 8000, 8000], 3000, RED),
        ),
        (
            ball([3000, 3000, 3000], 2500, RED),
            ball([12000, 12000, 12000], 3000, GREEN),
        ),
        (
            cuboid([1000, 1000, 1000], [15000, 15000, 15000], BLUE),
            ball([8000, 8000, 8000], 3000, RED),
        ),
        (
            ball([8000, 8000, 8000], 9000, GREY),
            cuboid([-500, 4000, 9000], [7000, 17000, 20000], GREY),
        ),
    ]
}

/// For single shapes at one depth, `combine` of the two builds is the
/// direct build of the combined solid, bit for bit (masks, kinds, leaf
/// order, normals and colours): the union against `Union`, every operation
/// against `Combined`.
#[test]
fn combine_equals_direct_build() {
    for (i, (x, y)) in pairs().into_iter().enumerate() {
        let (sx, sy) = (x.solid(), y.solid());
        for depth in [5, 7] {
            if depth == 7 && i > 2 {
                continue;
            }
            let spec = ChannelSpec {
                colour: Some(if i % 2 == 0 {
                    ColourEncoding::Palette
                } else {
                    ColourEncoding::Rgb8
                }),
                ..f32_rgb()
            };
            let a = build_solid(sx.as_ref(), depth, spec);
            let b = build_solid(sy.as_ref(), depth, spec);
            let u = Union::new(vec![x.solid(), y.solid()]).unwrap();
            assert_eq!(
                combine(&a, &b, Op::Union).unwrap(),
                build_solid(&u, depth, spec),
                "pair {i} depth {depth}: union against Union"
            );
            for op in Op::ALL {
                let direct = Combined {
                    a: sx.as_ref(),
                    b: sy.as_ref(),
                    op,
                };
                let got = combine(&a, &b, op).unwrap();
                assert_eq!(got, build_solid(&direct, depth, spec), "pair {i} depth {depth}: {op:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Exact geometry.

/// An exact class of a closed cell against an open solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cls {
    /// The cell misses the open solid.
    Out,
    /// The closed cell lies in the open solid.
    In,
    /// Anything else.
    Bnd,
}

type Lo = [i64; 3];

/// Squared distances from `c` to the nearest and farthest points of the
/// closed box `[lo, hi]`.
fn dist2(c: Lo, lo: Lo, hi: Lo) -> (i64, i64) {
    let (mut near, mut far) = (0, 0);
    for a in 0..3 {
        let d = c[a].clamp(lo[a], hi[a]) - c[a];
        near += d * d;
        far += (lo[a] - c[a]).pow(2).max((hi[a] - c[a]).pow(2));
    }
    (near, far)
}

fn ball_cls(c: Lo, r: i64, lo: Lo, hi: Lo) -> Cls {
    let (near, far) = dist2(c, lo, hi);
    if near >= r * r {
        Cls::Out
    } else if far < r * r {
        Cls::In
    } else {
        Cls::Bnd
    }
}

fn box_cls(m: Lo, mx: Lo, lo: Lo, hi: Lo) -> Cls {
    if (0..3).any(|a| hi[a].min(mx[a]) <= lo[a].max(m[a])) {
        Cls::Out
    } else if (0..3).all(|a| m[a] < lo[a] && hi[a] < mx[a]) {
        Cls::In
    } else {
        Cls::Bnd
    }
}

/// The exact class of a cell against ball `op` box (`flip`: box `op` ball),
/// for the open solids: A ∪ B, A ∩ B, A minus closed B.
fn exact(op: Op, (c, r): (Lo, i64), (m, mx): (Lo, Lo), flip: bool, lo: Lo, hi: Lo) -> Cls {
    let r2 = r * r;
    let clip = |lo: Lo, hi: Lo| -> Option<(Lo, Lo)> {
        let (l, h) = ([0, 1, 2].map(|a| lo[a].max(m[a])), [0, 1, 2].map(|a| hi[a].min(mx[a])));
        (0..3).all(|a| l[a] < h[a]).then_some((l, h))
    };
    // The parts of the cell outside the closed box: one slab per side.
    let slabs = || {
        let mut v = [(lo, hi); 6];
        for a in 0..3 {
            v[2 * a].1[a] = hi[a].min(m[a]);
            v[2 * a + 1].0[a] = lo[a].max(mx[a]);
        }
        v
    };
    match (op, flip) {
        (Op::Union, _) => {
            let (x, y) = (ball_cls(c, r, lo, hi), box_cls(m, mx, lo, hi));
            if x == Cls::Out && y == Cls::Out {
                Cls::Out
            } else if slabs()
                .into_iter()
                .all(|(l, h)| (0..3).any(|a| l[a] > h[a]) || dist2(c, l, h).1 < r2)
            {
                // Every closed slab (faces included) outside the open box
                // lies in the open ball.
                Cls::In
            } else {
                Cls::Bnd
            }
        }
        (Op::Intersection, _) => match clip(lo, hi) {
            Some((l, h)) if dist2(c, l, h).0 < r2 => {
                if ball_cls(c, r, lo, hi) == Cls::In && box_cls(m, mx, lo, hi) == Cls::In {
                    Cls::In
                } else {
                    Cls::Bnd
                }
            }
            _ => Cls::Out,
        },
        (Op::Difference, false) => {
            let meets = slabs()
                .into_iter()
                .any(|(l, h)| (0..3).all(|a| l[a] < h[a]) && dist2(c, l, h).0 < r2);
            if !meets {
                Cls::Out
            } else if ball_cls(c, r, lo, hi) == Cls::In && (0..3).any(|a| hi[a] < m[a] || lo[a] > mx[a]) {
                Cls::In
            } else {
                Cls::Bnd
            }
        }
        (Op::Difference, true) => match clip(lo, hi) {
            Some((l, h)) if dist2(c, l, h).1 > r2 => {
                if box_cls(m, mx, lo, hi) == Cls::In && dist2(c, lo, hi).0 > r2 {
                    Cls::In
                } else {
                    Cls::Bnd
                }
            }
            _ => Cls::Out,
        },
        (Op::Xor, _) => unreachable!("not checked against exact geometry"),
    }
}

/// Against the true solid, cell by cell at the tree depth: what the table
/// gets exactly and what only up to the surface layer.
/// - union: occupied cells exactly; full cells are inside, and an inside
///   cell that is not full is surface in both inputs;
/// - intersection: full cells exactly (= inside); occupied cells cover the
///   solid, extra ones only where both inputs are surface;
/// - difference: occupied cells cover the solid, extra ones only in the
///   subtrahend's surface layer; full cells cover the inside and are never
///   outside (a full cell that is not inside touches B's surface on its
///   boundary only).
#[test]
fn combine_against_exact_geometry() {
    let d = 6u8;
    let cases = [
        ([6000, 7000, 8000], 4000, [7000, 3000, 5000], [13000, 9000, 11000]),
        ([8192, 8192, 8192], 5000, [2048, 4096, 6144], [10240, 12288, 16384]),
        ([5000, 9000, 7000], 3500, [1000, 1000, 1000], [15000, 15000, 15000]),
        ([3000, 3000, 3000], 2500, [9000, 9000, 9000], [14000, 14000, 14000]),
    ];
    let mut loose = [0u64; 3];
    for (c, r, m, mx) in cases {
        let sb = ball(c, r, RED);
        let sx = cuboid(m, mx, BLUE);
        let tb = build_solid(sb.solid().as_ref(), d, f32_rgb());
        let tx = build_solid(sx.solid().as_ref(), d, f32_rgb());
        let (gb, gx) = (Grid::of(&tb, d), Grid::of(&tx, d));
        for j in 0..gb.cells.len() {
            let cell = gb.cell(j);
            let lo = cell.origin().map(i64::from);
            let hi = lo.map(|v| v + i64::from(cell.edge()));
            let as_cls = |g: G| [Cls::Out, Cls::In, Cls::Bnd][g.class() as usize];
            assert_eq!(as_cls(gb.cells[j]), ball_cls(c, r, lo, hi), "ball at {cell:?}");
            assert_eq!(as_cls(gx.cells[j]), box_cls(m, mx, lo, hi), "box at {cell:?}");
        }
        for (op, flip) in [
            (Op::Union, false),
            (Op::Intersection, false),
            (Op::Difference, false),
            (Op::Difference, true),
        ] {
            let (ta, tb2, ga, gb2) = if flip {
                (&tx, &tb, &gx, &gb)
            } else {
                (&tb, &tx, &gb, &gx)
            };
            let g = Grid::of(&combine(ta, tb2, op).unwrap(), d);
            for j in 0..g.cells.len() {
                let cell = g.cell(j);
                let lo = cell.origin().map(i64::from);
                let hi = lo.map(|v| v + i64::from(cell.edge()));
                let e = exact(op, (c, r), (m, mx), flip, lo, hi);
                let (got, x, y) = (g.cells[j], ga.cells[j], gb2.cells[j]);
                let both = x.surface() && y.surface();
                let (inside, outside) = (e == Cls::In, e == Cls::Out);
                let ok = match op {
                    Op::Union => {
                        loose[0] += u64::from(inside && !got.full());
                        got.occupied() != outside && (!got.full() || inside) && (got.full() || !inside || both)
                    }
                    Op::Intersection => {
                        loose[1] += u64::from(outside && got.occupied());
                        got.full() == inside && (got.occupied() || outside) && (!got.occupied() || !outside || both)
                    }
                    _ => {
                        loose[2] += u64::from(outside && got.occupied());
                        (got.occupied() || outside)
                            && (!got.occupied() || !outside || y.surface())
                            && (got.full() || !inside)
                            && (!got.full() || !outside)
                    }
                };
                assert!(
                    ok,
                    "{op:?} flip {flip} at {cell:?}: exact {e:?}, got {got:?}, A {x:?}, B {y:?}"
                );
            }
        }
    }
    // The surface-layer slack is real: each kind of over-coverage occurs.
    assert!(loose.iter().all(|&n| n > 0), "slack per operation {loose:?}");
}

// ---------------------------------------------------------------------------
// Operands and errors.

/// The empty tree and the full cube as operands.
#[test]
fn empty_and_full_operands() {
    let a = Scene {
        shapes: vec![
            ball([6000, 7000, 8000], 4000, RED),
            cuboid([8000, -100, 3000], [15000, 9000, 16500], BLUE),
        ],
        depth: 5,
        coarse: None,
    }
    .tree(f32_rgb());
    let empty = build_solid(cuboid([20000; 3], [21000; 3], GREY).solid().as_ref(), 3, f32_rgb());
    let full = build_solid(cuboid([-1; 3], [16385; 3], GREY).solid().as_ref(), 3, f32_rgb());
    assert_eq!(empty.n_leaves(), 0);
    assert_eq!(full.kind_counts().boundary_term, 1);
    let c = |x: &Tree, y: &Tree, op| check(x, y, op);
    assert_eq!(c(&empty, &a, Op::Union), a);
    assert_eq!(c(&a, &empty, Op::Union), a);
    assert_eq!(c(&a, &empty, Op::Difference), a);
    assert_eq!(c(&a, &empty, Op::Xor), a);
    assert_eq!(c(&full, &a, Op::Intersection), a);
    assert_eq!(c(&empty, &a, Op::Intersection).n_leaves(), 0);
    assert_eq!(c(&empty, &a, Op::Difference).n_leaves(), 0);
    assert_eq!(c(&a, &full, Op::Difference).n_leaves(), 0);
    // The complement: A's surface voxels become cut surfaces facing inward,
    // in the full cube's colour; everything A left empty is full.
    let not_a = c(&full, &a, Op::Difference);
    assert_eq!(not_a.kind_counts().boundary_voxel, a.kind_counts().boundary_voxel);
    assert!(not_a.kind_counts().boundary_term > 0);
    let u = c(&full, &a, Op::Union);
    assert_eq!((u.depth(), u.n_leaves()), (5, 1));
}

#[test]
fn shells_frames_and_channels_are_checked() {
    let s = ball([6000, 7000, 8000], 4000, RED).solid();
    let a = build_solid(s.as_ref(), 4, f32_rgb());
    let invalid = |x: &Tree, y: &Tree| {
        let e = combine(x, y, Op::Union).expect_err("combine refuses");
        assert!(matches!(e.kind(), ErrorKind::Invalid(_)), "{e}");
        e.to_string()
    };
    assert!(invalid(&a.to_shell(), &a).contains("volume form"));
    assert!(invalid(&a, &a.to_shell()).contains("volume form"));
    let moved = build(
        s.as_ref(),
        &BuildOptions {
            frame: Frame::new(1.0, [1.0, 0.0, 0.0]),
            ..opts(4, f32_rgb())
        },
        &|_| {},
    )
    .unwrap();
    assert!(invalid(&a, &moved).contains("different frames"));
    for spec in [
        ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            ..f32_rgb()
        },
        ChannelSpec {
            colour: None,
            ..f32_rgb()
        },
        ChannelSpec {
            diffuse: true,
            ..f32_rgb()
        },
    ] {
        let other = build_solid(s.as_ref(), 4, spec);
        assert!(invalid(&a, &other).contains("different channels"), "{spec:?}");
    }
    // A palette and RGB colours combine (a palette falls back to RGB past
    // 256 colours); the result asks for a palette.
    let pal = build_solid(
        s.as_ref(),
        4,
        ChannelSpec {
            colour: Some(ColourEncoding::Palette),
            ..f32_rgb()
        },
    );
    let r = combine(&a, &pal, Op::Union).unwrap();
    assert_eq!(r.channel_spec().colour, Some(ColourEncoding::Palette));
    assert_eq!(leaf_views(&r), leaf_views(&a));
}
