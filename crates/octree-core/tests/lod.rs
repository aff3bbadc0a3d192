//! Multiresolution in core: aggregates equal a brute-force average over each
//! subtree, a truncated (or depth-limited loaded) tree equals the full tree
//! pruned to that depth, and aggregates survive the `.oct` round trip while
//! files without them load as before.

use std::collections::HashMap;

use octree_core::{
    Aabb, BuildOptions, CellBox, ChannelSpec, Child, Class, ColourEncoding, ColourFilter, Form, NodeKind,
    NormalEncoding, Root, Solid, Sphere, Surface, Tree, build,
};

/// A sphere whose colour follows its normal (many colours, so means differ
/// from any single leaf's).
struct Painted(Sphere);

impl Solid for Painted {
    fn bounds(&self) -> Aabb {
        self.0.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.0.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        let s = self.0.surface(b);
        let q = |c: f32| ((c * 0.5 + 0.5) * 3.0).round() as u8 * 85;
        Surface {
            normal: s.normal,
            colour: [q(s.normal[0]), q(s.normal[1]), q(s.normal[2])],
        }
    }
}

fn tree(form: Form, depth: u8, normal: NormalEncoding, colour: ColourEncoding) -> Tree {
    let s = Painted(Sphere {
        centre: [0.1, -0.2, 0.3],
        radius: 1.0,
        colour: [0; 3],
    });
    let opts = BuildOptions {
        depth,
        form,
        channels: ChannelSpec {
            normal: Some(normal),
            colour: Some(colour),
            diffuse: false,
            surface: None,
        },
        // An off-centre frame so the scene box cuts the sphere: boundary
        // terms appear.
        frame: Some(octree_core::Frame::fit(&Aabb::new([-0.6, -1.0, -0.5], [1.0, 0.6, 1.1]), 0.0).unwrap()),
        ..BuildOptions::default()
    };
    build(&s, &opts, &|_| {}).unwrap()
}

/// Every leaf under node `i` (cell `cell`), brute force by recursion.
fn leaves_under(t: &Tree, i: u32, cell: CellBox, out: &mut Vec<(CellBox, NodeKind, u32)>) {
    let n = t.node(i);
    for c in 0..8u8 {
        match n.child(c) {
            Child::Empty => {}
            Child::Leaf { leaf, kind } => out.push((cell.child(c), kind, leaf)),
            Child::Node(j) => leaves_under(t, j, cell.child(c), out),
        }
    }
}

/// Node index -> cell, by recursion from the root.
fn node_cells(t: &Tree) -> Vec<CellBox> {
    fn rec(t: &Tree, i: u32, cell: CellBox, out: &mut Vec<CellBox>) {
        out[i as usize] = cell;
        for c in 0..8u8 {
            if let Child::Node(j) = t.node(i).child(c) {
                rec(t, j, cell.child(c), out);
            }
        }
    }
    let mut out = vec![CellBox::ROOT; t.nodes().len()];
    if t.root() == Root::Node {
        rec(t, 0, CellBox::ROOT, &mut out);
    }
    out
}

fn check_aggregates(t: &Tree) {
    let a = t.aggregates().expect("built");
    let cells = node_cells(t);
    for (i, &cell) in cells.iter().enumerate() {
        let mut ls = Vec::new();
        leaves_under(t, i as u32, cell, &mut ls);
        let (mut w, mut n, mut c, mut vol) = (0.0f64, [0.0f64; 3], [0.0f64; 3], 0.0f64);
        for &(lc, kind, leaf) in &ls {
            let e = lc.edge() as f64;
            vol += e * e * e;
            if !kind.is_boundary() {
                continue;
            }
            let area = e * e;
            w += area;
            let nm = t.channels().normal.as_ref().unwrap().get(leaf as usize);
            let col = t.channels().colour.as_ref().unwrap().get(leaf as usize);
            for k in 0..3 {
                n[k] += nm[k] as f64 * area;
                c[k] += col[k] as f64 * area;
            }
        }
        let ce = cell.edge() as f64;
        let cov = (vol / (ce * ce * ce) * 255.0).round() as u8;
        assert_eq!(a.coverage(i as u32), cov, "coverage of node {i}");
        if w > 0.0 {
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let got = a.normal(i as u32).unwrap();
            for k in 0..3 {
                assert!((got[k] as f64 - n[k] / l).abs() < 1e-5, "normal of node {i}: {got:?}");
            }
            let got = a.colour(i as u32).unwrap();
            for k in 0..3 {
                assert!(
                    (got[k] as f64 - c[k] / w).abs() <= 0.5 + 1e-9,
                    "colour of node {i}: {got:?} vs {:?}",
                    c.map(|x| x / w)
                );
            }
        }
    }
}

#[test]
fn aggregates_equal_brute_force_averages() {
    for form in [Form::Shell, Form::Volume] {
        let t = tree(form, 6, NormalEncoding::F32x3, ColourEncoding::Rgb8).with_aggregates(ColourFilter::Mean);
        assert_eq!(t.aggregates().unwrap().len(), t.nodes().len());
        check_aggregates(&t);
    }
}

#[test]
fn dominant_is_a_colour_of_the_subtree() {
    let t =
        tree(Form::Shell, 5, NormalEncoding::Oct16, ColourEncoding::Palette).with_aggregates(ColourFilter::Dominant);
    let a = t.aggregates().unwrap();
    let cells = node_cells(&t);
    for (i, &cell) in cells.iter().enumerate() {
        let mut ls = Vec::new();
        leaves_under(&t, i as u32, cell, &mut ls);
        let col = a.colour(i as u32).unwrap();
        let colours = t.channels().colour.as_ref().unwrap();
        assert!(ls.iter().any(|&(_, _, l)| colours.get(l as usize) == col), "node {i}");
    }
}

/// Leaves by cell: kind, normal code (decoded) and colour.
/// Leaves by (depth, cell): kind, normal, colour.
type LeafMap = HashMap<(u8, [u32; 3]), (NodeKind, [f32; 3], [u8; 3])>;

fn leaf_map(t: &Tree) -> LeafMap {
    let mut m = HashMap::new();
    let ch = t.channels();
    t.for_each_leaf(|cell, kind, leaf| {
        let n = ch.normal.as_ref().map_or([0.0; 3], |x| x.get(leaf as usize));
        let c = ch.colour.as_ref().map_or([0; 3], |x| x.get(leaf as usize));
        m.insert((cell.depth(), cell.origin()), (kind, n, c));
    });
    m
}

#[test]
fn truncated_equals_full_tree_pruned() {
    for (form, enc) in [
        (Form::Shell, NormalEncoding::Oct16),
        (Form::Volume, NormalEncoding::Oct32),
    ] {
        let full = tree(form, 7, enc, ColourEncoding::Rgb8).with_aggregates(ColourFilter::Mean);
        let full_leaves = leaf_map(&full);
        let cells = node_cells(&full);
        let agg = full.aggregates().unwrap();
        let node_at: HashMap<(u8, [u32; 3]), u32> = cells
            .iter()
            .enumerate()
            .map(|(i, c)| ((c.depth(), c.origin()), i as u32))
            .collect();
        for d in 0..=7u8 {
            let t = full.truncated(d);
            assert_eq!(t.depth(), d.min(7));
            assert_eq!(t.form(), full.form());
            // Re-validates and round-trips.
            assert_eq!(Tree::from_bytes(&t.to_bytes()).unwrap(), t);
            let mut n_expected = 0;
            for (&(depth, origin), &(kind, n, c)) in &leaf_map(&t) {
                if let Some(&(k2, n2, c2)) = full_leaves.get(&(depth, origin)) {
                    assert_eq!((kind, n, c), (k2, n2, c2), "leaf at depth {depth}");
                } else {
                    assert_eq!(depth, d, "a new leaf lies at the truncation depth");
                    let j = node_at[&(depth, origin)];
                    assert_eq!(kind, NodeKind::BoundaryVoxel);
                    assert_eq!(c, agg.colour(j).unwrap());
                    let want = agg.normal(j).unwrap();
                    assert_eq!(n, want);
                }
                n_expected += 1;
            }
            // Every full-tree leaf above d and every node at d is a leaf.
            let above = full_leaves.keys().filter(|k| k.0 <= d).count();
            let at = cells.iter().filter(|c| c.depth() == d).count();
            if d < 7 {
                assert_eq!(n_expected, above + at, "depth {d}");
            }
            // The kept nodes keep their aggregates.
            let ta = t.aggregates().unwrap();
            assert_eq!(ta.len(), t.nodes().len());
            for i in 0..t.nodes().len() as u32 {
                assert_eq!(ta.coverage(i), agg.coverage(i));
                assert_eq!(ta.colour(i), agg.colour(i));
            }
        }
    }
}

#[test]
fn aggregates_round_trip_and_old_files_load() {
    for (enc, col) in [
        (NormalEncoding::F32x3, ColourEncoding::Rgb8),
        (NormalEncoding::Oct32, ColourEncoding::Palette),
        (NormalEncoding::Oct16, ColourEncoding::Rgb8),
    ] {
        let plain = tree(Form::Volume, 5, enc, col);
        let bytes = plain.to_bytes();
        let back = Tree::from_bytes(&bytes).unwrap();
        assert!(back.aggregates().is_none());
        assert_eq!(back, plain);
        for f in [ColourFilter::Mean, ColourFilter::Dominant] {
            let t = plain.clone().with_aggregates(f);
            let b2 = t.to_bytes();
            assert!(b2.len() > bytes.len());
            // The sections without aggregates are byte for byte the old file's,
            // save the section count and file length in the header.
            assert_eq!(b2[84..bytes.len()], bytes[84..]);
            let back = Tree::from_bytes(&b2).unwrap();
            assert_eq!(back, t);
            // Damage in the aggregates section is a typed error.
            let mut bad = b2.clone();
            let last = bad.len() - 1;
            bad[last] ^= 0x55;
            assert!(Tree::from_bytes(&bad).is_err());
        }
    }
}

#[test]
fn load_to_depth_equals_truncated() {
    let t = tree(Form::Shell, 6, NormalEncoding::Oct16, ColourEncoding::Palette).with_aggregates(ColourFilter::Mean);
    let dir = std::env::temp_dir().join(format!("octree-lod-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.oct");
    t.save(&p).unwrap();
    for d in [0, 2, 4, 6, 9] {
        // A version-1 file is read whole, then truncated.
        let (got, read) = Tree::load_to_depth(&p, d).unwrap();
        assert_eq!(got, t.truncated(d));
        assert_eq!(read, std::fs::metadata(&p).unwrap().len());
    }
    // A progressive file is read only up to the level asked for.
    let q = dir.join("p.oct");
    let total = t.save_progressive(&q, ColourFilter::Mean).unwrap();
    for d in [0, 2, 4, 6, 9] {
        let (got, read) = Tree::load_to_depth(&q, d).unwrap();
        // `t` has aggregates, so every level keeps them.
        assert_eq!(got, t.truncated(d), "depth {d}");
        assert!(d >= 6 || read < total / 2, "depth {d}: read {read} of {total} bytes");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
