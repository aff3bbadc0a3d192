//! The surfel renderer against the exact ray caster, on Mesa's lavapipe (or
//! any Vulkan adapter). `.ci/run` installs `mesa-vulkan-drivers` so that
//! these run in CI; without any adapter they fail with the install hint.

use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, NormalEncoding, Sphere, SurfaceEncoding, Tree, build};
use octree_gpu::{Gpu, SurfelShape};
use octree_render::{Camera, FullSchedule, MISS, RenderOptions, RenderedFrame, Shading, render};

fn sphere(depth: u8, surface: bool) -> Tree {
    let s = Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [200, 80, 40],
    };
    let opts = BuildOptions {
        depth,
        channels: ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            colour: Some(ColourEncoding::Rgb8),
            diffuse: false,
            surface: surface.then_some(SurfaceEncoding::Plane8),
        },
        ..BuildOptions::default()
    };
    build(&s, &opts, &|_| {}).unwrap()
}

fn camera(w: u32, h: u32) -> Camera {
    Camera::new([2.2, -1.7, 1.4], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 40.0, w, h).unwrap()
}

fn gpu() -> Gpu {
    match Gpu::new() {
        Ok(g) => g,
        Err(e) => panic!("{e}"),
    }
}

fn cpu(tree: &Tree, cam: &Camera, surface: bool) -> RenderedFrame {
    let o = RenderOptions {
        threads: 2,
        want_depth: true,
        want_ids: true,
        surface,
        simd: None,
    };
    render(tree, cam, &Shading::default(), &FullSchedule, &o).unwrap()
}

/// Pixels whose leaf differs, and pixels whose leaf agrees but colour not.
fn mismatches(a: &RenderedFrame, b: &RenderedFrame) -> (usize, usize) {
    let (ia, ib) = (a.ids.as_ref().unwrap(), b.ids.as_ref().unwrap());
    let mut leaf = 0;
    let mut colour = 0;
    for i in 0..ia.len() {
        if ia[i] != ib[i] {
            leaf += 1;
        } else if a.rgb[3 * i..3 * i + 3] != b.rgb[3 * i..3 * i + 3] {
            colour += 1;
        }
    }
    (leaf, colour)
}

#[test]
fn cubes_hit_the_ray_casters_leaves() {
    let g = gpu();
    let tree = sphere(6, false);
    let cam = camera(320, 240);
    let sh = Shading::default();
    let scene = g.upload(&tree, &sh, SurfelShape::Cube, true).unwrap();
    let f = g.render(&tree, &scene, &cam, &sh, true, true).unwrap();
    let c = cpu(&tree, &cam, true);
    let (leaf, colour) = mismatches(&f, &c);
    let n = f.ids.as_ref().unwrap().len();
    // Ties at shared edges and silhouettes only: well under a percent.
    assert!(leaf * 200 < n, "{leaf} of {n} pixels hit another leaf");
    // Where the leaf agrees the colour is the CPU's, byte for byte.
    assert_eq!(colour, 0, "pixels with the same leaf but another colour");
    assert_eq!(f.stats.hits, c.stats.hits.max(f.stats.hits));
    let hits = f.ids.as_ref().unwrap().iter().filter(|&&i| i != MISS).count();
    assert!(hits > n / 4, "the sphere fills the frame: {hits} of {n}");
    // Distances: the entry of the same cell.
    let (da, db) = (f.depth.as_ref().unwrap(), c.depth.as_ref().unwrap());
    let (ia, ib) = (f.ids.as_ref().unwrap(), c.ids.as_ref().unwrap());
    let mut worst = 0.0f32;
    for i in 0..n {
        if ia[i] == ib[i] && ia[i] != MISS {
            worst = worst.max((da[i] - db[i]).abs());
        }
    }
    assert!(worst < 1e-3, "largest distance difference {worst}");
}
