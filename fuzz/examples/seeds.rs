//! Writes a seed corpus for the `load` fuzz target: small `.oct` files of
//! every form and channel layout, each also in the decoded-sections form
//! that `octree_fuzz::recompress` reads and as a progressive file.
//!
//! `cargo run --manifest-path fuzz/Cargo.toml --example seeds -- fuzz/corpus/load`

use std::path::PathBuf;

use octree_core::{
    BuildOptions, ChannelSpec, Channels, ColourEncoding, Form, Frame, NodeKind, NormalEncoding, Normals, Root, Sphere,
    Tree, build,
};

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "fuzz/corpus/load".into()));
    std::fs::create_dir_all(&dir).expect("create the corpus folder");
    let ball = Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [200, 100, 50],
    };
    let mut trees = Vec::new();
    for form in [Form::Volume, Form::Shell] {
        for (depth, normal, colour, diffuse) in [
            (2, None, None, false),
            (3, Some(NormalEncoding::Oct16), Some(ColourEncoding::Rgb8), false),
            (2, Some(NormalEncoding::Oct32), Some(ColourEncoding::Palette), true),
            (2, Some(NormalEncoding::F32x3), None, true),
        ] {
            let opts = BuildOptions {
                depth,
                form,
                channels: ChannelSpec {
                    normal,
                    colour,
                    diffuse,
                },
                margin: -0.1,
                ..Default::default()
            };
            trees.push(build(&ball, &opts, &|_| {}).expect("valid options"));
        }
    }
    let frame = Frame::new(2.0, [1.0, 2.0, 3.0]).expect("valid frame");
    trees.push(Tree::from_bfs(Form::Shell, 0, frame, Root::Empty, &[], Channels::default()).expect("empty tree"));
    let leaf_channels = Channels {
        normal: Some(Normals::Oct16(vec![7])),
        ..Default::default()
    };
    trees.push(
        Tree::from_bfs(
            Form::Volume,
            0,
            frame,
            Root::Leaf(NodeKind::BoundaryTerm),
            &[],
            leaf_channels,
        )
        .expect("root-leaf tree"),
    );
    for (i, t) in trees.iter().enumerate() {
        let b = t.to_bytes();
        std::fs::write(dir.join(format!("seed-{i:02}.oct")), &b).expect("write a seed");
        let raw = octree_fuzz::decompressed(&b).expect("a valid file decompresses");
        std::fs::write(dir.join(format!("seed-{i:02}-decoded.oct")), &raw).expect("write a seed");
        println!("seed {i:02}: {} bytes, {} decoded", b.len(), raw.len());
        // The progressive container of the same tree (its index and every
        // level go through the loader too).
        if t.depth() > 0 {
            let p = t.to_progressive_bytes(octree_core::ColourFilter::Mean);
            std::fs::write(dir.join(format!("seed-{i:02}-progressive.oct")), &p).expect("write a seed");
        }
    }
}
