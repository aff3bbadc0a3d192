//! Builder tests: the trees built from exact solids against an independent
//! brute-force voxelisation, the builder's structural invariants, volume ->
//! shell, parallel == serial, progress, channels and `Tree::from_bfs`.
//!
//! The brute force classifies every cell at the tree depth on its own, with
//! integer arithmetic where the frame makes that exact (`Frame::UNIT` and
//! integer or half-integer solids), so an agreement is an exact one. Not
//! here: storage (see `tests/storage.rs`).

use std::collections::HashSet;
use std::sync::Mutex;

use octree_core::{
    Aabb, BoxSolid, BuildOptions, CellBox, ChannelSpec, Channels, Child, Class, ColourEncoding, Colours, ErrorKind,
    Form, Frame, MAX_DEPTH, Masks, NodeKind, NormalEncoding, Normals, Progress, Root, Solid, Sphere, Surface, Tree,
    Union, build,
};
use proptest::prelude::*;

// ---------------------------------------------------------------------------
// Brute force.

/// The brute-force class of one closed cell box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cls {
    /// Does not meet the open interior.
    Out,
    /// Strictly inside.
    In,
    /// Anything else.
    Bnd,
    /// Within rounding of the Outside/Boundary threshold (fitted frames only):
    /// either answer is accepted.
    OutOrBnd,
    /// Within rounding of the Inside/Boundary threshold (fitted frames only).
    InOrBnd,
}

/// An exact classifier of integer cells: lowest corner and edge in integer
/// units.
trait Brute {
    fn cls(&self, lo: [i64; 3], edge: i64) -> Cls;
}

/// A ball in doubled integer units, so that half-integer centres and radii
/// are exact: centre `c2 / 2`, radius `r2 / 2`.
#[derive(Clone, Copy, Debug)]
struct BallI {
    c2: [i64; 3],
    r2: i64,
}

impl BallI {
    /// The exact integer twin of a sphere given in `Frame::UNIT` units.
    ///
    /// # Panics
    /// If the sphere is not on the half-integer grid.
    fn of(s: &Sphere) -> BallI {
        let twice = |v: f64| {
            assert_eq!((2.0 * v).fract(), 0.0, "{v} is not a half-integer");
            (2.0 * v) as i64
        };
        BallI {
            c2: s.centre.map(twice),
            r2: twice(s.radius),
        }
    }
}

impl Brute for BallI {
    fn cls(&self, lo: [i64; 3], edge: i64) -> Cls {
        // Nearest point by clamping, farthest corner by the larger gap: a
        // different formulation from `Sphere::dist2_range`.
        let (mut near, mut far) = (0i64, 0i64);
        for (&lo, &c) in lo.iter().zip(&self.c2) {
            let (l, h) = (2 * lo, 2 * (lo + edge));
            let d = c.clamp(l, h) - c;
            near += d * d;
            far += (l - c).pow(2).max((h - c).pow(2));
        }
        let rr = self.r2 * self.r2;
        if near >= rr {
            Cls::Out
        } else if far < rr {
            Cls::In
        } else {
            Cls::Bnd
        }
    }
}

/// An integer box `[min, max]` (its open interior is the solid).
#[derive(Clone, Copy, Debug)]
struct BoxI {
    min: [i64; 3],
    max: [i64; 3],
}

impl BoxI {
    fn of(b: &BoxSolid) -> BoxI {
        let int = |v: f64| {
            assert_eq!(v.fract(), 0.0, "{v} is not an integer");
            v as i64
        };
        BoxI {
            min: b.aabb.min.map(int),
            max: b.aabb.max.map(int),
        }
    }
}

impl Brute for BoxI {
    fn cls(&self, lo: [i64; 3], edge: i64) -> Cls {
        // Overlap lengths per axis: the closed cell misses the open box when
        // one overlap is empty or a single plane.
        let mut out = false;
        let mut inside = true;
        for ((&lo, &min), &max) in lo.iter().zip(&self.min).zip(&self.max) {
            let hi = lo + edge;
            let overlap = hi.min(max) - lo.max(min);
            out |= overlap <= 0;
            inside &= min < lo && hi < max;
        }
        if out {
            Cls::Out
        } else if inside {
            Cls::In
        } else {
            Cls::Bnd
        }
    }
}

/// A ball in a fitted (non-integer) frame, in f64 in integer units, with
/// every near-tie reported as ambiguous instead of guessed.
struct BallF {
    c: [f64; 3],
    r: f64,
}

impl BallF {
    fn of(s: &Sphere, frame: &Frame) -> BallF {
        BallF {
            c: frame.to_integer(s.centre),
            r: s.radius * frame.scale(),
        }
    }
}

impl Brute for BallF {
    fn cls(&self, lo: [i64; 3], edge: i64) -> Cls {
        let (mut near, mut far) = (0.0f64, 0.0f64);
        for (&lo, &c) in lo.iter().zip(&self.c) {
            let (l, h) = (lo as f64, (lo + edge) as f64);
            let d = c.clamp(l, h) - c;
            near += d * d;
            far += (l - c).powi(2).max((h - c).powi(2));
        }
        let rr = self.r * self.r;
        let tol = 1e-9 * rr;
        if (near - rr).abs() < tol {
            Cls::OutOrBnd
        } else if near > rr {
            Cls::Out
        } else if (far - rr).abs() < tol {
            Cls::InOrBnd
        } else if far < rr {
            Cls::In
        } else {
            Cls::Bnd
        }
    }
}

/// The union rule on member classes: inside one member, outside all, else
/// boundary (what `Union::classify` promises).
struct UnionI(Vec<Box<dyn Brute>>);

impl Brute for UnionI {
    fn cls(&self, lo: [i64; 3], edge: i64) -> Cls {
        let cls: Vec<Cls> = self.0.iter().map(|m| m.cls(lo, edge)).collect();
        if cls.contains(&Cls::In) {
            Cls::In
        } else if cls.iter().all(|&c| c == Cls::Out) {
            Cls::Out
        } else {
            Cls::Bnd
        }
    }
}

fn cell_lo(cell: CellBox) -> ([i64; 3], i64) {
    (cell.origin().map(i64::from), i64::from(cell.edge()))
}

// ---------------------------------------------------------------------------
// Reading trees.

fn is_full(kind: NodeKind) -> bool {
    matches!(
        kind,
        NodeKind::InteriorVoxel | NodeKind::InteriorTerm | NodeKind::BoundaryTerm
    )
}

/// For every cell at depth `d` (index `(x << 2d) | (y << d) | z`), the leaf
/// that covers it, with the leaf's own cell. Asserts that leaves are
/// disjoint and no deeper than `d`.
fn cover(tree: &Tree, d: u8) -> Vec<Option<(CellBox, NodeKind)>> {
    let n = 1usize << d;
    let mut g = vec![None; n * n * n];
    tree.for_each_leaf(|cell, kind, _| {
        assert!(cell.depth() <= d, "leaf {cell:?} is deeper than {d}");
        let s = 1u32 << (d - cell.depth());
        let c = cell.cell().map(|v| v * s);
        for x in c[0]..c[0] + s {
            for y in c[1]..c[1] + s {
                for z in c[2]..c[2] + s {
                    let i = ((x as usize) << (2 * d)) | ((y as usize) << d) | z as usize;
                    assert!(g[i].is_none(), "leaves overlap at {:?}", [x, y, z]);
                    g[i] = Some((cell, kind));
                }
            }
        }
    });
    g
}

/// What a brute-force comparison saw.
#[derive(Debug, Default)]
struct Tally {
    boundary: u64,
    inside: u64,
    ambiguous: u64,
}

/// Every cell at the tree depth against the brute force. Volume: a boundary
/// cell is exactly a boundary voxel, an inside cell lies in a full leaf of
/// the right kind, an outside cell in no leaf. Shell: the same, except that
/// an inside cell lies in a boundary term or in no leaf.
fn check(tree: &Tree, brute: &dyn Brute) -> Tally {
    let d = tree.depth();
    let g = cover(tree, d);
    let n = 1u32 << d;
    let mut t = Tally::default();
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                let cell = CellBox::from_cell([x, y, z], d).unwrap();
                let (lo, e) = cell_lo(cell);
                let got = g[((x as usize) << (2 * d)) | ((y as usize) << d) | z as usize];
                let is_bv = got == Some((cell, NodeKind::BoundaryVoxel));
                let full_ok = |got: Option<(CellBox, NodeKind)>| match got {
                    Some((c, k)) if is_full(k) => {
                        let want = if c.touches_root_face() {
                            NodeKind::BoundaryTerm
                        } else if c.depth() == d {
                            NodeKind::InteriorVoxel
                        } else {
                            NodeKind::InteriorTerm
                        };
                        k == want && (tree.form() == Form::Volume || k.is_boundary())
                    }
                    None => tree.form() == Form::Shell,
                    _ => false,
                };
                let ok = match brute.cls(lo, e) {
                    Cls::Bnd => {
                        t.boundary += 1;
                        is_bv
                    }
                    Cls::Out => got.is_none(),
                    Cls::In => {
                        t.inside += 1;
                        full_ok(got)
                    }
                    Cls::OutOrBnd => {
                        t.ambiguous += 1;
                        got.is_none() || is_bv
                    }
                    Cls::InOrBnd => {
                        t.ambiguous += 1;
                        is_bv || full_ok(got)
                    }
                };
                assert!(
                    ok,
                    "{} cell {:?} at depth {d}: brute force says {:?}, tree has {got:?}",
                    tree.form().name(),
                    [x, y, z],
                    brute.cls(lo, e)
                );
            }
        }
    }
    // Positions are equal cell by cell above; counts follow unless the tree
    // holds boundary voxels that no cell saw, which `cover` rules out.
    let bv = tree.kind_counts().boundary_voxel;
    assert!(
        bv >= t.boundary && bv <= t.boundary + t.ambiguous,
        "{bv} boundary voxels, brute force {} (+{} ambiguous)",
        t.boundary,
        t.ambiguous
    );
    t
}

/// Walks the tree and asserts the builder's invariants: no node has eight
/// full-leaf children, no intermediate node's subtree is entirely full (it
/// should have been one term), boundary voxels only at the depth limit.
/// Terms are leaves, so "no term is subdivided" is the disjointness that
/// `cover` asserts.
fn check_invariants(tree: &Tree) {
    fn full(tree: &Tree, child: Child, cell: CellBox) -> bool {
        match child {
            Child::Empty => false,
            Child::Leaf { kind, .. } => {
                if matches!(kind, NodeKind::BoundaryVoxel | NodeKind::InteriorVoxel) {
                    assert_eq!(cell.depth(), tree.depth(), "{} above the depth limit", kind.name());
                }
                is_full(kind)
            }
            Child::Node(i) => {
                let node = tree.node(i);
                let mut all = true;
                let mut full_leaves = 0;
                for c in 0..8u8 {
                    let ch = node.child(c);
                    let f = full(tree, ch, cell.child(c));
                    all &= f;
                    full_leaves += u32::from(f && matches!(ch, Child::Leaf { .. }));
                }
                assert!(full_leaves < 8, "node {i} at {cell:?} has eight full-leaf children");
                assert!(!all, "node {i} at {cell:?} is entirely full but not a term");
                false
            }
        }
    }
    full(tree, tree.root_child(), CellBox::ROOT);
}

/// One leaf as the tests compare it: cell, kind and decoded channel values.
#[derive(Clone, Debug, PartialEq)]
struct LeafView {
    cell: CellBox,
    kind: NodeKind,
    normal: Option<[f32; 3]>,
    colour: Option<[u8; 3]>,
    diffuse: Option<u8>,
}

fn leaves(tree: &Tree) -> Vec<LeafView> {
    let ch = tree.channels();
    let mut out = Vec::new();
    tree.for_each_leaf(|cell, kind, leaf| {
        let i = leaf as usize;
        assert_eq!(i, out.len(), "leaves are visited in leaf-index order");
        out.push(LeafView {
            cell,
            kind,
            normal: ch.normal.as_ref().map(|n| n.get(i)),
            colour: ch.colour.as_ref().map(|c| c.get(i)),
            diffuse: ch.diffuse.as_ref().map(|d| d[i]),
        });
    });
    out
}

// ---------------------------------------------------------------------------
// Building.

fn opts(depth: u8, form: Form, frame: Option<Frame>) -> BuildOptions {
    BuildOptions {
        depth,
        form,
        frame,
        ..BuildOptions::default()
    }
}

fn build_with(solid: &dyn Solid, o: &BuildOptions) -> Tree {
    build(solid, o, &|_| {}).expect("build succeeds")
}

fn unit(solid: &dyn Solid, depth: u8, form: Form) -> Tree {
    build_with(solid, &opts(depth, form, Some(Frame::UNIT)))
}

/// Build volume and shell in `Frame::UNIT` and check both against the brute
/// force, the invariants, and volume.to_shell() == shell.
fn check_solid(solid: &dyn Solid, brute: &dyn Brute, depth: u8) -> Tally {
    let vol = unit(solid, depth, Form::Volume);
    check_invariants(&vol);
    let t = check(&vol, brute);
    let shell = unit(solid, depth, Form::Shell);
    check_invariants(&shell);
    check(&shell, brute);
    assert_eq!(vol.to_shell(), shell, "to_shell differs from the direct shell build");
    t
}

fn sphere(centre: [f64; 3], radius: f64, colour: [u8; 3]) -> Sphere {
    Sphere { centre, radius, colour }
}

fn cube(min: [f64; 3], max: [f64; 3], colour: [u8; 3]) -> BoxSolid {
    BoxSolid {
        aabb: Aabb::new(min, max),
        colour,
    }
}

const RED: [u8; 3] = [200, 30, 30];
const GREEN: [u8; 3] = [30, 200, 30];
const BLUE: [u8; 3] = [30, 30, 200];
const GREY: [u8; 3] = [128, 128, 128];

fn all_channels(normal: NormalEncoding, colour: ColourEncoding) -> ChannelSpec {
    ChannelSpec {
        normal: Some(normal),
        colour: Some(colour),
        diffuse: true,
        surface: None,
    }
}

// ---------------------------------------------------------------------------
// Brute-force equality.

#[test]
fn sphere_matches_brute_force_at_every_depth() {
    let cases = [
        sphere([8192.0, 8192.0, 8192.0], 6000.0, RED),
        // Half-integer centre and radius, off every cell plane.
        sphere([5000.5, 9100.5, 7777.0], 4321.5, RED),
        // Radius exactly to cell planes at depth 6 (multiples of 256).
        sphere([8192.0, 8192.0, 8192.0], 4096.0, RED),
    ];
    for s in &cases {
        for depth in 0..=6 {
            let t = check_solid(s, &BallI::of(s), depth);
            if depth >= 4 {
                assert!(t.boundary > 0 && t.inside > 0, "{s:?} at depth {depth}: {t:?}");
            }
        }
    }
}

#[test]
fn sphere_in_fitted_frame_matches_brute_force() {
    let s = sphere([0.3, -1.7, 2.2], 0.9, GREEN);
    for depth in [3, 5, 6] {
        let vol = build_with(&s, &opts(depth, Form::Volume, None));
        let frame = *vol.frame();
        assert_ne!(frame.scale().fract(), 0.0, "the fitted frame is not integral");
        check_invariants(&vol);
        let t = check(&vol, &BallF::of(&s, &frame));
        assert!(t.boundary > 0, "{t:?}");
        // A near-tie needs a cell corner within 1e-9 of the sphere: none for
        // these values.
        assert_eq!(t.ambiguous, 0, "{t:?}");
        let shell = build_with(&s, &opts(depth, Form::Shell, None));
        assert_eq!(shell.frame(), &frame);
        check(&shell, &BallF::of(&s, &frame));
        assert_eq!(vol.to_shell(), shell);
    }
}

#[test]
fn boxes_match_brute_force() {
    let cases = [
        // Faces on depth-6 cell planes (multiples of 256).
        cube([1024.0, 2048.0, 512.0], [9216.0, 6144.0, 15360.0], BLUE),
        // Faces off every cell plane.
        cube([1000.0, 3333.0, 777.0], [12345.0, 7001.0, 9999.0], BLUE),
        // Cut by the root faces: boundary terms.
        cube([-100.0, 3000.0, 1234.0], [9000.0, 20000.0, 7777.0], BLUE),
        // The whole cube and more: the root is one boundary term.
        cube([-1.0, -1.0, -1.0], [16385.0, 16385.0, 16385.0], BLUE),
        // Exactly the root cube: faces on the root faces.
        cube([0.0, 0.0, 0.0], [16384.0, 16384.0, 16384.0], BLUE),
        // Thinner than a cell.
        cube([3000.0, 3000.0, 3000.0], [3001.0, 9000.0, 9000.0], BLUE),
    ];
    for b in &cases {
        for depth in 0..=6 {
            check_solid(b, &BoxI::of(b), depth);
        }
    }
    let cut = unit(&cases[2], 6, Form::Volume);
    assert!(cut.kind_counts().boundary_term > 0);
}

#[test]
fn box_on_cell_planes_has_inner_boundary_layer() {
    // [1024, 3072]^3 is 8 cells of 256 a side at depth 6: the boundary layer
    // is the outer layer of those 8^3 cells, the interior the 6^3 within, and
    // the cells beyond the faces (which touch them) are empty.
    let b = cube([1024.0; 3], [3072.0; 3], GREY);
    let vol = unit(&b, 6, Form::Volume);
    check(&vol, &BoxI::of(&b));
    let counts = vol.kind_counts();
    assert_eq!(counts.boundary_voxel, 8 * 8 * 8 - 6 * 6 * 6);
    let mut inner_cells = 0u64;
    vol.for_each_leaf(|cell, kind, _| {
        let c = cell.cell().map(|v| v << (6 - cell.depth()));
        let span = 1u32 << (6 - cell.depth());
        assert!(
            c.iter().all(|&v| (4..12).contains(&v) && v + span <= 12),
            "{cell:?} is outside the box"
        );
        match kind {
            NodeKind::BoundaryVoxel => {
                assert!(
                    c.iter().any(|&v| v == 4 || v == 11),
                    "{cell:?} is not in the outer layer"
                );
            }
            NodeKind::InteriorVoxel | NodeKind::InteriorTerm => {
                assert!(c.iter().all(|&v| v >= 5 && v + span <= 11), "{cell:?} is not inner");
                inner_cells += u64::from(span).pow(3);
            }
            k => panic!("unexpected {}", k.name()),
        }
    });
    assert_eq!(inner_cells, 6 * 6 * 6);
}

#[test]
fn corner_sphere_makes_boundary_terms() {
    // Centred on the root's corner: the three root faces cut it.
    let s = sphere([0.0, 0.0, 0.0], 12000.0, RED);
    check_solid(&s, &BallI::of(&s), 6);
    let o = BuildOptions {
        channels: all_channels(NormalEncoding::F32x3, ColourEncoding::Rgb8),
        ..opts(6, Form::Shell, Some(Frame::UNIT))
    };
    let shell = build_with(&s, &o);
    let mut n_terms = 0;
    for l in leaves(&shell) {
        assert!(l.kind.is_boundary());
        assert_eq!(l.colour, Some(RED));
        if l.kind == NodeKind::BoundaryTerm {
            n_terms += 1;
            assert_eq!(l.normal, l.cell.root_face_normal());
        }
    }
    assert!(n_terms > 0);
}

#[test]
fn deepest_depth_unit_voxels() {
    // At depth 14 a cell is one unit: compare the boundary voxels of a small
    // sphere with the brute force over its bounding cells.
    let s = sphere([5000.5, 6000.0, 7000.5], 19.5, RED);
    let b = BallI::of(&s);
    let tree = unit(&s, MAX_DEPTH, Form::Shell);
    check_invariants(&tree);
    let mut got = HashSet::new();
    tree.for_each_leaf(|cell, kind, _| {
        assert_eq!(kind, NodeKind::BoundaryVoxel);
        assert_eq!(cell.edge(), 1);
        got.insert(cell.origin());
    });
    let mut want = HashSet::new();
    for x in 4970..5031 {
        for y in 5970..6031 {
            for z in 6970..7031 {
                match b.cls([x, y, z], 1) {
                    Cls::Bnd => {
                        want.insert([x as u32, y as u32, z as u32]);
                    }
                    Cls::Out | Cls::In => {}
                    c => unreachable!("{c:?}"),
                }
            }
        }
    }
    assert!(!want.is_empty());
    assert_eq!(got, want);
}

#[test]
fn union_matches_member_brute_force() {
    let members = || -> Vec<Box<dyn Solid + Send>> {
        vec![
            Box::new(sphere([5000.0, 5000.0, 5000.0], 3000.0, RED)),
            Box::new(sphere([7000.0, 5500.0, 5000.0], 2500.5, GREEN)),
            // Cut by the +Z root face.
            Box::new(sphere([11000.0, 11000.0, 15000.0], 4000.0, BLUE)),
            Box::new(cube([2000.0, 9000.0, 1000.0], [6000.0, 14000.0, 5000.0], GREY)),
        ]
    };
    let brutes = || -> Vec<Box<dyn Brute>> {
        vec![
            Box::new(BallI::of(&sphere([5000.0, 5000.0, 5000.0], 3000.0, RED))),
            Box::new(BallI::of(&sphere([7000.0, 5500.0, 5000.0], 2500.5, GREEN))),
            Box::new(BallI::of(&sphere([11000.0, 11000.0, 15000.0], 4000.0, BLUE))),
            Box::new(BoxI::of(&cube(
                [2000.0, 9000.0, 1000.0],
                [6000.0, 14000.0, 5000.0],
                GREY,
            ))),
        ]
    };
    let colours = [RED, GREEN, BLUE, GREY];
    let u = Union::new(members()).unwrap();
    let brute = UnionI(brutes());
    for depth in [4, 6] {
        check_solid(&u, &brute, depth);
    }
    // Colours: a boundary voxel takes the first member whose surface passes
    // through it; a boundary term the member that holds it.
    let o = BuildOptions {
        channels: all_channels(NormalEncoding::F32x3, ColourEncoding::Rgb8),
        ..opts(6, Form::Volume, Some(Frame::UNIT))
    };
    let vol = build_with(&u, &o);
    let members = brutes();
    let mut n_terms = 0;
    for l in leaves(&vol) {
        let (lo, e) = cell_lo(l.cell);
        let cls: Vec<Cls> = members.iter().map(|m| m.cls(lo, e)).collect();
        match l.kind {
            NodeKind::BoundaryVoxel => {
                let first = cls.iter().position(|&c| c == Cls::Bnd).unwrap();
                assert_eq!(l.colour, Some(colours[first]), "{:?}: {cls:?}", l.cell);
            }
            NodeKind::BoundaryTerm => {
                n_terms += 1;
                if let Some(holder) = cls.iter().position(|&c| c == Cls::In) {
                    assert_eq!(l.colour, Some(colours[holder]), "{:?}: {cls:?}", l.cell);
                }
            }
            _ => {}
        }
    }
    assert!(n_terms > 0);
}

/// A solid with a fixed local depth limit.
struct Limited<S>(S, u8);

impl<S: Solid> Solid for Limited<S> {
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.0.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        self.0.surface(b)
    }
    fn depth_limit(&self, _b: &Aabb) -> Option<u8> {
        Some(self.1)
    }
}

#[test]
fn union_depth_limit_is_local() {
    // X in the low octant at the build depth 6, Y in the high octant with its
    // own limit 3 (as terrain and buildings mix depths). The gap between them
    // is wider than a depth-3 cell, so no cell meets both.
    let x = sphere([4096.0, 4096.0, 4096.0], 3000.0, RED);
    let y = sphere([12288.0, 12288.0, 12288.0], 3000.0, GREEN);
    let u = Union::new(vec![Box::new(x), Box::new(Limited(y, 3))]).unwrap();
    let tree = unit(&u, 6, Form::Volume);
    let (bx, by) = (BallI::of(&x), BallI::of(&y));
    let mut got_x = HashSet::new();
    let mut got_y = HashSet::new();
    tree.for_each_leaf(|cell, kind, _| {
        let high = cell.origin()[0] >= 8192;
        if kind == NodeKind::BoundaryVoxel {
            if high {
                got_y.insert(cell);
            } else {
                got_x.insert(cell);
            }
        }
        if high {
            assert!(cell.depth() <= 3, "{cell:?} is below Y's depth limit");
        }
    });
    let bnd = |b: &BallI, d: u8| -> HashSet<CellBox> {
        let n = 1u32 << d;
        let mut s = HashSet::new();
        for x in 0..n {
            for y in 0..n {
                for z in 0..n {
                    let c = CellBox::from_cell([x, y, z], d).unwrap();
                    let (lo, e) = cell_lo(c);
                    if b.cls(lo, e) == Cls::Bnd {
                        s.insert(c);
                    }
                }
            }
        }
        s
    };
    assert_eq!(got_x, bnd(&bx, 6), "X keeps the build depth");
    assert_eq!(got_y, bnd(&by, 3), "Y stops at its own limit");
}

// ---------------------------------------------------------------------------
// Volume and shell.

/// Solids for the whole-tree comparisons, with their frames.
fn zoo() -> Vec<(Box<dyn Solid + Send>, Option<Frame>)> {
    vec![
        (Box::new(sphere([0.3, -1.7, 2.2], 0.9, RED)), None),
        (Box::new(sphere([0.0, 0.0, 0.0], 12000.0, GREEN)), Some(Frame::UNIT)),
        (
            Box::new(cube([-100.0, 3000.0, 1234.0], [9000.0, 20000.0, 7777.0], BLUE)),
            Some(Frame::UNIT),
        ),
        (
            Box::new(
                Union::new(vec![
                    Box::new(sphere([5000.0, 5000.0, 5000.0], 3000.0, RED)),
                    Box::new(sphere([7000.0, 5500.0, 16000.0], 2500.5, GREEN)),
                    Box::new(cube([2000.0, 9000.0, 1000.0], [6000.0, 14000.0, 5000.0], GREY)),
                ])
                .unwrap(),
            ),
            Some(Frame::UNIT),
        ),
    ]
}

fn specs() -> [ChannelSpec; 4] {
    [
        ChannelSpec::default(),
        all_channels(NormalEncoding::F32x3, ColourEncoding::Rgb8),
        all_channels(NormalEncoding::Oct16, ColourEncoding::Palette),
        ChannelSpec {
            normal: Some(NormalEncoding::Oct32),
            colour: None,
            diffuse: false,
            surface: None,
        },
    ]
}

#[test]
fn to_shell_keeps_boundary_leaves_and_equals_direct_shell() {
    for (solid, frame) in zoo() {
        for spec in specs() {
            let o = BuildOptions {
                channels: spec,
                ..opts(6, Form::Volume, frame)
            };
            let vol = build_with(solid.as_ref(), &o);
            let shell = vol.to_shell();
            assert_eq!(shell.form(), Form::Shell);
            let want: Vec<LeafView> = leaves(&vol).into_iter().filter(|l| l.kind.is_boundary()).collect();
            assert!(!want.is_empty());
            assert_eq!(leaves(&shell), want, "to_shell keeps exactly the boundary leaves");
            let direct = build_with(solid.as_ref(), &BuildOptions { form: Form::Shell, ..o });
            assert_eq!(shell, direct, "to_shell == direct shell build ({spec:?})");
            assert_eq!(shell.to_shell(), shell);
            if vol.kind_counts().interior_term > 0 {
                assert!(shell.memory().total() <= vol.memory().total());
            }
        }
    }
}

/// A sphere whose colour depends on the cell: 16 x 16 colours, none black.
struct Checker(Sphere);

impl Solid for Checker {
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.0.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        let s = self.0.surface(b);
        let cell = |v: f64| ((v / 256.0) as i64).rem_euclid(16) as u8;
        Surface {
            normal: s.normal,
            colour: [16 * cell(b.min[0]), 16 * cell(b.min[1]), 255],
        }
    }
}

#[test]
fn to_shell_palette_with_exactly_256_colours() {
    // The shell's leaves use exactly 256 colours, so its palette fits; the
    // volume's interior leaves must not push its palette past 256 (into the
    // RGB fall-back) or into other indices.
    let solid = Checker(sphere([8192.0; 3], 6000.0, RED));
    let o = BuildOptions {
        channels: all_channels(NormalEncoding::Oct16, ColourEncoding::Palette),
        ..opts(6, Form::Volume, Some(Frame::UNIT))
    };
    let vol = build_with(&solid, &o);
    let direct = build_with(&solid, &BuildOptions { form: Form::Shell, ..o });
    match &direct.channels().colour {
        Some(Colours::Palette { palette, .. }) => assert_eq!(palette.len(), 256),
        c => panic!("expected a palette of 256, got {c:?}"),
    }
    assert!(matches!(vol.channels().colour, Some(Colours::Palette { .. })));
    assert_eq!(vol.to_shell(), direct);
}

#[test]
fn parallel_build_equals_serial() {
    for (solid, frame) in zoo() {
        for form in [Form::Volume, Form::Shell] {
            for spec in [specs()[0], specs()[2]] {
                let o = BuildOptions {
                    channels: spec,
                    ..opts(6, form, frame)
                };
                let serial = build_with(solid.as_ref(), &o);
                for threads in [2, 3, 8] {
                    let par = build_with(solid.as_ref(), &BuildOptions { threads, ..o });
                    assert!(
                        par == serial,
                        "{threads} threads differ from serial ({form:?}, {spec:?})"
                    );
                }
            }
        }
    }
    // More threads than root children, and a deeper tree.
    let s = sphere([0.3, -1.7, 2.2], 0.9, RED);
    let o = BuildOptions {
        channels: all_channels(NormalEncoding::Oct16, ColourEncoding::Rgb8),
        ..opts(8, Form::Volume, None)
    };
    let serial = build_with(&s, &o);
    assert!(build_with(&s, &BuildOptions { threads: 16, ..o }) == serial);
}

#[test]
fn progress_is_monotone_and_complete() {
    let s = sphere([0.3, -1.7, 2.2], 0.9, RED);
    let away = sphere([-1000.0, -1000.0, -1000.0], 10.0, RED);
    let cases: [(&dyn Solid, Option<Frame>, u8); 5] = [
        (&s, None, 0),
        (&s, None, 2),
        (&s, None, 7),
        (&away, Some(Frame::UNIT), 6),
        (&s, Some(Frame::new(4096.0, [-2.0, -2.0, -2.0]).unwrap()), 5),
    ];
    for (solid, frame, depth) in cases {
        for threads in [1, 2, 8] {
            let seen = Mutex::new(Vec::<Progress>::new());
            let o = BuildOptions {
                threads,
                ..opts(depth, Form::Volume, frame)
            };
            build(solid, &o, &|p| seen.lock().unwrap().push(p)).unwrap();
            let seen = seen.into_inner().unwrap();
            let total = 8u64.pow(u32::from(depth.min(3)));
            assert!(!seen.is_empty());
            assert!(seen.iter().all(|p| p.total == total && p.done <= p.total), "{seen:?}");
            assert!(
                seen.windows(2).all(|w| w[0].done <= w[1].done),
                "not monotone: {seen:?}"
            );
            assert_eq!(seen.last().unwrap().done, total);
        }
    }
}

#[test]
fn progress_from_threads_arrives_in_count_order() {
    // Workers that report at nearly the same time, and a callback that does
    // some work before it records: calls made outside the builder's lock
    // would overtake each other (before the fix, about 1 build in 50).
    let s = sphere([0.3, -1.7, 2.2], 0.9, RED);
    for run in 0..60u64 {
        let seen = Mutex::new(Vec::<u64>::new());
        let o = BuildOptions {
            threads: 8,
            ..opts(4, Form::Shell, None)
        };
        build(&s, &o, &|p| {
            let spin = (0..(run * 37) % 500).fold(0u64, |a, i| a.wrapping_add(std::hint::black_box(i)));
            std::hint::black_box(spin);
            seen.lock().unwrap().push(p.done);
        })
        .unwrap();
        let seen = seen.into_inner().unwrap();
        assert!(seen.windows(2).all(|w| w[0] <= w[1]), "run {run}: {seen:?}");
        assert_eq!(seen.last(), Some(&512));
    }
}

// ---------------------------------------------------------------------------
// Channels.

#[test]
fn only_requested_channels_exist() {
    let s = sphere([0.0, 0.0, 0.0], 12000.0, RED);
    let normals = [
        None,
        Some(NormalEncoding::F32x3),
        Some(NormalEncoding::Oct32),
        Some(NormalEncoding::Oct16),
    ];
    let colours = [None, Some(ColourEncoding::Rgb8), Some(ColourEncoding::Palette)];
    for normal in normals {
        for colour in colours {
            for diffuse in [false, true] {
                for form in [Form::Volume, Form::Shell] {
                    let spec = ChannelSpec {
                        normal,
                        colour,
                        diffuse,
                        surface: None,
                    };
                    let t = build_with(
                        &s,
                        &BuildOptions {
                            channels: spec,
                            ..opts(4, form, Some(Frame::UNIT))
                        },
                    );
                    assert_eq!(t.channel_spec(), spec);
                    let ch = t.channels();
                    let n = t.n_leaves() as usize;
                    assert_eq!(ch.normal.as_ref().map(Normals::len), normal.map(|_| n));
                    assert_eq!(ch.colour.as_ref().map(Colours::len), colour.map(|_| n));
                    assert_eq!(ch.diffuse.as_ref().map(Vec::len), diffuse.then_some(n));
                    let m = t.memory();
                    assert_eq!(m.nodes, t.nodes().len() * 12);
                    assert_eq!(m.normal, normal.map_or(0, |e| e.bytes() * n));
                    assert_eq!(m.diffuse, if diffuse { n } else { 0 });
                    if colour == Some(ColourEncoding::Palette) {
                        assert_eq!(m.colour, n + 3, "one index per leaf and a palette of one colour");
                    }
                    // Interior leaves carry no colour of their own but must not
                    // add one either.
                    if let Some(c) = &ch.colour {
                        (0..n).for_each(|i| assert_eq!(c.get(i), RED));
                    }
                }
            }
        }
    }
}

/// A sphere whose colour depends finely on position: thousands of colours.
struct Rainbow(Sphere);

impl Solid for Rainbow {
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.0.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        let s = self.0.surface(b);
        let c = b.min.map(|v| (v / 256.0) as i64 as u8);
        Surface {
            normal: s.normal,
            colour: [c[0].wrapping_mul(4), c[1].wrapping_mul(4), c[2].wrapping_mul(4)],
        }
    }
}

#[test]
fn palette_falls_back_to_rgb_past_256_colours() {
    let o = |colour| BuildOptions {
        channels: ChannelSpec {
            normal: None,
            colour: Some(colour),
            diffuse: false,
            surface: None,
        },
        ..opts(6, Form::Shell, Some(Frame::UNIT))
    };
    // Many colours: the palette request gives exactly the RGB tree.
    let many = Rainbow(sphere([8192.0; 3], 6000.0, RED));
    let rgb = build_with(&many, &o(ColourEncoding::Rgb8));
    let pal = build_with(&many, &o(ColourEncoding::Palette));
    let distinct: HashSet<[u8; 3]> = leaves(&rgb).iter().map(|l| l.colour.unwrap()).collect();
    assert!(distinct.len() > 256);
    assert!(matches!(pal.channels().colour, Some(Colours::Rgb8(_))));
    assert_eq!(pal.channel_spec().colour, Some(ColourEncoding::Rgb8));
    assert!(pal == rgb);
    // Few colours: a palette of exactly those, decoding to the RGB colours.
    let few = Union::new(vec![
        Box::new(sphere([5000.0; 3], 3000.0, RED)),
        Box::new(sphere([11000.0; 3], 3000.0, GREEN)),
        Box::new(cube([9000.0, 1000.0, 1000.0], [15000.0, 5000.0, 5000.0], BLUE)),
    ])
    .unwrap();
    let rgb = build_with(&few, &o(ColourEncoding::Rgb8));
    let pal = build_with(&few, &o(ColourEncoding::Palette));
    match &pal.channels().colour {
        Some(Colours::Palette { palette, index }) => {
            assert_eq!(palette.len(), 3);
            assert_eq!(index.len(), pal.n_leaves() as usize);
        }
        c => panic!("expected a palette, got {c:?}"),
    }
    assert_eq!(leaves(&pal), leaves(&rgb));
    assert!(pal.memory().colour < rgb.memory().colour);
}

/// Angle between two vectors in degrees, in f64 (an f32 `acos` near 1
/// cannot resolve angles below about 0.02 degrees).
fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let (a, b) = (a.map(f64::from), b.map(f64::from));
    let cross = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    let cos = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    sin.atan2(cos).to_degrees()
}

#[test]
fn encoded_normals_within_stated_error() {
    // Stated in `NormalEncoding`: Oct32 below 0.005 degrees, Oct16 below
    // about 1 degree.
    let u = Union::new(vec![
        Box::new(sphere([0.0, 0.0, 0.0], 9000.0, RED)),
        Box::new(sphere([11000.5, 9000.0, 7000.5], 3500.5, GREEN)),
        Box::new(cube([9000.0, 1000.0, 1000.0], [15000.0, 5000.0, 5000.0], BLUE)),
    ])
    .unwrap();
    let with = |normal| {
        let o = BuildOptions {
            channels: ChannelSpec {
                normal: Some(normal),
                colour: None,
                diffuse: false,
                surface: None,
            },
            ..opts(6, Form::Shell, Some(Frame::UNIT))
        };
        build_with(&u, &o)
    };
    let exact = with(NormalEncoding::F32x3);
    for (enc, bound) in [(NormalEncoding::Oct32, 0.005), (NormalEncoding::Oct16, 1.0)] {
        let t = with(enc);
        assert_eq!(t.masks(), exact.masks());
        let (a, b) = (
            exact.channels().normal.as_ref().unwrap(),
            t.channels().normal.as_ref().unwrap(),
        );
        assert_eq!(b.encoding(), enc);
        assert_eq!(b.bytes(), enc.bytes() * b.len());
        let worst = (0..a.len()).map(|i| angle_deg(a.get(i), b.get(i))).fold(0.0, f64::max);
        assert!(worst < bound, "{enc:?}: worst error {worst} degrees, stated {bound}");
        for i in 0..b.len() {
            let n = b.get(i);
            let len = (n.iter().map(|&c| f64::from(c).powi(2)).sum::<f64>()).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "decoded normal {n:?} is not unit");
        }
    }
}

// ---------------------------------------------------------------------------
// Tree::from_bfs.

/// A valid volume tree of depth 2: the root with a node at child 0 and a
/// boundary term at child 1; the node with a boundary voxel at child 0 and
/// an interior voxel at child 7. Three leaves.
fn base_masks() -> Vec<Masks> {
    vec![
        Masks {
            child: 0b0000_0011,
            leaf: 0b0000_0010,
            boundary: 0b0000_0010,
            term: 0b0000_0010,
        },
        Masks {
            child: 0b1000_0001,
            leaf: 0b1000_0001,
            boundary: 0b0000_0001,
            term: 0,
        },
    ]
}

/// One malformed input to `Tree::from_bfs`: what is broken, form, depth,
/// root, masks, channels, and words the error must contain.
type Broken = (&'static str, Form, u8, Root, Vec<Masks>, Channels, &'static str);

fn base_channels(n: usize) -> Channels {
    Channels {
        normal: Some(Normals::F32x3(vec![[0.0, 0.0, 1.0]; n])),
        colour: Some(Colours::Rgb8(vec![RED; n])),
        diffuse: Some(vec![0; n]),
        surface: None,
    }
}

fn from_bfs(form: Form, depth: u8, root: Root, masks: &[Masks], channels: Channels) -> Result<Tree, String> {
    Tree::from_bfs(form, depth, Frame::UNIT, root, masks, channels).map_err(|e| {
        assert!(matches!(e.kind(), ErrorKind::Invalid(_)), "{e}");
        e.to_string()
    })
}

#[test]
fn from_bfs_rejects_each_broken_invariant() {
    let base = base_masks();
    let ok = from_bfs(Form::Volume, 2, Root::Node, &base, base_channels(3)).expect("the base tree is valid");
    assert_eq!(ok.n_leaves(), 3);
    let kinds: Vec<NodeKind> = leaves(&ok).iter().map(|l| l.kind).collect();
    assert_eq!(
        kinds,
        [NodeKind::BoundaryTerm, NodeKind::BoundaryVoxel, NodeKind::InteriorVoxel]
    );
    from_bfs(
        Form::Shell,
        0,
        Root::Leaf(NodeKind::BoundaryTerm),
        &[],
        base_channels(1),
    )
    .expect("a shell root leaf");
    from_bfs(Form::Shell, 3, Root::Empty, &[], base_channels(0)).expect("an empty shell");

    let with = |i: usize, f: &dyn Fn(&mut Masks)| {
        let mut m = base_masks();
        f(&mut m[i]);
        m
    };
    let full8 = |boundary: u8, term: u8| Masks {
        child: 0xFF,
        leaf: 0xFF,
        boundary,
        term,
    };
    let mut too_many_colours = base_channels(3);
    too_many_colours.colour = Some(Colours::Palette {
        palette: (0..257u32).map(|i| [i as u8, (i >> 8) as u8, 0]).collect(),
        index: vec![0; 3],
    });
    // (what is broken, form, depth, root, masks, channels, words in the error)
    let cases: Vec<Broken> = vec![
        (
            "depth past the maximum",
            Form::Volume,
            MAX_DEPTH + 1,
            Root::Node,
            base.clone(),
            base_channels(3),
            "exceeds the maximum",
        ),
        (
            "root node without nodes",
            Form::Volume,
            2,
            Root::Node,
            vec![],
            base_channels(0),
            "no nodes",
        ),
        (
            "root node at depth 0",
            Form::Volume,
            0,
            Root::Node,
            base.clone(),
            base_channels(3),
            "depth 0",
        ),
        (
            "empty root with nodes",
            Form::Volume,
            2,
            Root::Empty,
            base.clone(),
            base_channels(0),
            "nodes follow",
        ),
        (
            "leaf root with nodes",
            Form::Volume,
            2,
            Root::Leaf(NodeKind::BoundaryVoxel),
            base.clone(),
            base_channels(1),
            "nodes follow",
        ),
        (
            "root leaf of kind intermediate",
            Form::Volume,
            2,
            Root::Leaf(NodeKind::Intermediate),
            vec![],
            base_channels(1),
            "intermediate",
        ),
        (
            "shell root leaf interior",
            Form::Shell,
            2,
            Root::Leaf(NodeKind::InteriorTerm),
            vec![],
            base_channels(1),
            "shell root leaf",
        ),
        (
            "leaf outside child",
            Form::Volume,
            2,
            Root::Node,
            with(0, &|m| m.leaf |= 0b0100),
            base_channels(4),
            "do not nest",
        ),
        (
            "boundary outside leaf",
            Form::Volume,
            2,
            Root::Node,
            with(1, &|m| m.boundary |= 0b0000_0010),
            base_channels(3),
            "do not nest",
        ),
        (
            "term outside leaf",
            Form::Volume,
            2,
            Root::Node,
            with(0, &|m| m.term |= 0b0000_0001),
            base_channels(3),
            "do not nest",
        ),
        (
            "empty node",
            Form::Volume,
            2,
            Root::Node,
            with(1, &|m| *m = Masks::default()),
            base_channels(1),
            "node is empty",
        ),
        (
            "node without a parent",
            Form::Volume,
            2,
            Root::Node,
            with(0, &|m| m.child = 0b0000_0010),
            base_channels(3),
            "no parent",
        ),
        (
            "interior leaf in a shell",
            Form::Shell,
            2,
            Root::Node,
            base.clone(),
            base_channels(3),
            "shell holds an interior leaf",
        ),
        (
            "eight interior terms",
            Form::Volume,
            2,
            Root::Node,
            vec![full8(0, 0xFF)],
            base_channels(8),
            "eight full children",
        ),
        (
            "eight interior voxels",
            Form::Volume,
            1,
            Root::Node,
            vec![full8(0, 0)],
            base_channels(8),
            "eight full children",
        ),
        (
            "eight boundary terms",
            Form::Shell,
            1,
            Root::Node,
            vec![full8(0xFF, 0xFF)],
            base_channels(8),
            "eight full children",
        ),
        (
            "children below the depth",
            Form::Volume,
            1,
            Root::Node,
            base.clone(),
            base_channels(3),
            "below the tree depth",
        ),
        (
            "more child nodes named than follow",
            Form::Volume,
            2,
            Root::Node,
            with(0, &|m| m.child |= 0b0000_0100),
            base_channels(3),
            "child nodes but",
        ),
        (
            "normal channel too short",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            Channels {
                normal: Some(Normals::Oct16(vec![0; 2])),
                ..base_channels(3)
            },
            "normal channel",
        ),
        (
            "normal not finite",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            Channels {
                normal: Some(Normals::F32x3(vec![[0.0, 0.0, 1.0], [f32::NAN, 0.0, 0.0], [0.0; 3]])),
                ..base_channels(3)
            },
            "not finite",
        ),
        (
            "colour channel too long",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            Channels {
                colour: Some(Colours::Rgb8(vec![RED; 4])),
                ..base_channels(3)
            },
            "colour channel",
        ),
        (
            "empty palette",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            Channels {
                colour: Some(Colours::Palette {
                    palette: vec![],
                    index: vec![0; 3],
                }),
                ..base_channels(3)
            },
            "palette has 0",
        ),
        (
            "palette past 256",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            too_many_colours,
            "palette has 257",
        ),
        (
            "index past the palette",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            Channels {
                colour: Some(Colours::Palette {
                    palette: vec![RED],
                    index: vec![0, 0, 1],
                }),
                ..base_channels(3)
            },
            "indexes past the palette",
        ),
        (
            "diffuse channel too short",
            Form::Volume,
            2,
            Root::Node,
            base.clone(),
            Channels {
                diffuse: Some(vec![0; 2]),
                ..base_channels(3)
            },
            "diffuse channel",
        ),
    ];
    for (what, form, depth, root, masks, channels, words) in cases {
        match from_bfs(form, depth, root, &masks, channels) {
            Ok(_) => panic!("{what}: accepted"),
            Err(msg) => assert!(msg.contains(words), "{what}: error {msg:?} does not say {words:?}"),
        }
    }
    let mut t = ok.clone();
    assert!(t.set_diffuse(Some(vec![1; 2])).is_err());
    assert!(t.set_diffuse(Some(vec![1; 3])).is_ok());
    assert!(t.set_diffuse(None).is_ok());
}

#[test]
fn build_rejects_bad_options() {
    let s = sphere([0.0; 3], 1.0, RED);
    let kind = |o: BuildOptions, solid: &dyn Solid| build(solid, &o, &|_| {}).map(|_| ()).unwrap_err();
    let e = kind(opts(MAX_DEPTH + 1, Form::Shell, None), &s);
    assert!(matches!(e.kind(), ErrorKind::Options(_)), "{e}");
    let e = kind(
        BuildOptions {
            threads: 0,
            ..opts(3, Form::Shell, None)
        },
        &s,
    );
    assert!(matches!(e.kind(), ErrorKind::Options(_)), "{e}");
    let e = kind(opts(3, Form::Shell, None), &sphere([0.0; 3], 0.0, RED));
    assert!(matches!(e.kind(), ErrorKind::Options(_)), "{e}");
}

// ---------------------------------------------------------------------------
// Random solids.

/// Half-integer coordinates in doubled units, over the root and a margin.
fn half_int(lo: i64, hi: i64) -> impl Strategy<Value = f64> {
    (2 * lo..=2 * hi).prop_map(|v| v as f64 / 2.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_spheres_match_brute_force(
        c in [half_int(-3000, 19000), half_int(-3000, 19000), half_int(-3000, 19000)],
        r in half_int(1, 12000),
        depth in 4u8..=6,
    ) {
        let s = sphere(c, r, RED);
        check_solid(&s, &BallI::of(&s), depth);
    }

    #[test]
    fn random_boxes_match_brute_force(
        min in [-3000i64..17000, -3000i64..17000, -3000i64..17000],
        size in [1i64..12000, 1i64..12000, 1i64..12000],
        depth in 4u8..=6,
        snap in any::<bool>(),
    ) {
        // Snapped boxes have every face on a cell plane of the tree depth.
        let edge = 1i64 << (14 - depth);
        let q = |v: i64| if snap { v.div_euclid(edge) * edge } else { v };
        let lo = min.map(q);
        let hi = [0, 1, 2].map(|a| q(min[a] + size[a]).max(lo[a] + if snap { edge } else { 1 }));
        let b = cube(lo.map(|v| v as f64), hi.map(|v| v as f64), BLUE);
        check_solid(&b, &BoxI::of(&b), depth);
    }
}

#[test]
fn retain_leaves_keeps_exactly_the_chosen_leaves_in_order() {
    for (solid, frame) in zoo() {
        for spec in specs() {
            for form in [Form::Volume, Form::Shell] {
                let o = BuildOptions {
                    channels: spec,
                    ..opts(5, form, frame)
                };
                let tree = build_with(solid.as_ref(), &o);
                let all = leaves(&tree);
                // Keep the leaves in the lower x half of the cube: whole
                // subtrees at depth 1, as a partition would.
                let (part, map) = tree.retain_leaves(|cell, _, _| cell.origin()[0] < 1 << 13);
                let want: Vec<LeafView> = all.iter().filter(|l| l.cell.origin()[0] < 1 << 13).cloned().collect();
                assert!(!want.is_empty() && want.len() < all.len(), "the test splits the tree");
                assert_eq!(leaves(&part), want);
                assert_eq!(map.len(), want.len());
                for (i, &g) in map.iter().enumerate() {
                    assert_eq!(all[g as usize], want[i], "leaf {i} maps to its index in the whole tree");
                }
                assert!(map.windows(2).all(|w| w[0] < w[1]), "relative order is kept");
                assert_eq!(
                    (part.form(), part.depth(), part.frame()),
                    (tree.form(), tree.depth(), tree.frame())
                );
                // All and nothing.
                assert_eq!(tree.retain_leaves(|_, _, _| true).0, tree);
                let (none, map) = tree.retain_leaves(|_, _, _| false);
                assert_eq!((none.root(), none.n_leaves(), map.len()), (Root::Empty, 0, 0));
            }
        }
    }
}
