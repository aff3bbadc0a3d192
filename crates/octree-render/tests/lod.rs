//! Level-of-detail rendering: threshold 0 is the exact render bit for bit
//! (colours, ids, depths), a positive threshold visits fewer nodes than the
//! plain walk from the root and stays close, and a tree without aggregates is refused at a positive threshold.

use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, ColourFilter, Form, NormalEncoding, Sphere, build};
use octree_render::{Camera, FullSchedule, LodSchedule, RenderOptions, Shading, compare, render};

#[test]
fn threshold_zero_is_exact_and_positive_is_cheaper() {
    let opts = BuildOptions {
        depth: 8,
        form: Form::Shell,
        channels: ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            colour: Some(ColourEncoding::Rgb8),
            diffuse: false,
            surface: None,
        },
        ..Default::default()
    };
    let s = Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [200, 120, 90],
    };
    let tree = build(&s, &opts, &|_| {}).unwrap().with_aggregates(ColourFilter::Mean);
    let cam = Camera::new([1.5, 2.0, 3.5], [0.0; 3], [0.0, 1.0, 0.0], 40.0, 96, 72).unwrap();
    let ro = RenderOptions {
        threads: 1,
        want_depth: true,
        want_ids: true,
        surface: false,
        simd: None,
    };
    let sh = Shading::default();
    let exact = render(&tree, &cam, &sh, &FullSchedule, &ro).unwrap();
    let zero = render(&tree, &cam, &sh, &LodSchedule { threshold: 0.0 }, &ro).unwrap();
    assert_eq!(zero.rgb, exact.rgb);
    assert_eq!(zero.ids, exact.ids);
    assert_eq!(zero.depth, exact.depth);
    assert_eq!(zero.stats.nodes_visited, exact.stats.nodes_visited);
    // A positive threshold prunes the plain walk from the root, pixel by
    // pixel (full tracing itself starts below its top grid).
    let mut walk = octree_trace::Stats::default();
    for py in 0..72 {
        for px in 0..96 {
            if let Ok(r) = cam.ray(px, py).to_index(tree.frame()) {
                octree_trace::trace(&tree, &r, &mut walk);
            }
        }
    }
    let four = render(&tree, &cam, &sh, &LodSchedule { threshold: 4.0 }, &ro).unwrap();
    assert!(four.stats.nodes_visited < walk.nodes_visited);
    let c = compare(&four, &exact).unwrap();
    assert!(c.psnr_db.unwrap() > 20.0, "{c:?}");
    assert!(c.hit_miss_mismatches.unwrap_or(0) * 20 < c.pixels, "{c:?}");

    let plain = build(&s, &opts, &|_| {}).unwrap();
    assert!(LodSchedule { threshold: 1.0 }.check(&plain).is_err());
    assert!(LodSchedule { threshold: 0.0 }.check(&plain).is_ok());
    assert!(LodSchedule { threshold: 1.0 }.check(&tree).is_ok());
}
