//! Full tracing through the packet kernel: on every SIMD path this CPU has
//! (`octree_trace::Simd`: AVX2 and AVX-512 where present; the others are
//! named as skipped) the frame's colours, leaves and depths equal the scalar
//! path's (one ray at a time through the top grid) bit for bit, with and
//! without the surface planes, in whole-image tiles and in tiles whose
//! edges cut packets (widths and heights not multiples of 4 x 2).

use octree_core::{
    Aabb, BoxSolid, BuildOptions, ChannelSpec, Form, NormalEncoding, Sphere, SurfaceEncoding, Tree, Union, build,
};
use octree_render::{Camera, FrameContext, FullSchedule, Schedule, Shading, Tile, TileOut};
use octree_trace::Simd;

/// Balls on a slab, at depth 8, with normals and (when `surface`) planes.
fn scene(surface: bool) -> Tree {
    let mut members: Vec<Box<dyn octree_core::Solid + Send>> = vec![Box::new(BoxSolid {
        aabb: Aabb::new([-4.0, -0.5, -4.0], [4.0, 0.0, 4.0]),
        colour: [180, 180, 170],
    })];
    for (i, &(c, r)) in [([-1.5, 1.0, 0.0], 1.0), ([1.2, 0.7, 0.8], 0.7), ([0.3, 0.5, -1.6], 0.5)]
        .iter()
        .enumerate()
    {
        members.push(Box::new(Sphere {
            centre: c,
            radius: r,
            colour: [90, 120, 60 + 60 * i as u8],
        }));
    }
    let opts = BuildOptions {
        depth: 8,
        form: Form::Shell,
        channels: ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            surface: surface.then_some(SurfaceEncoding::Plane8),
            ..ChannelSpec::default()
        },
        threads: 2,
        ..Default::default()
    };
    build(&Union::new(members).expect("members"), &opts, &|_| {}).expect("builds")
}

/// Every pixel of `cam`'s frame traced by full tracing on `simd`, tile by
/// tile (`tile` pixels a side, 0: the whole image).
fn frame(tree: &Tree, cam: &Camera, surface: bool, simd: Simd, tile: [u32; 2]) -> Vec<([u8; 3], u32, u32)> {
    let sh = Shading::default();
    let ctx = FrameContext::new(tree, cam, &sh).with_surface(surface).with_simd(simd);
    assert_eq!(ctx.simd(), simd);
    let mut px = vec![([0u8; 3], 0u32, 0u32); (cam.width() * cam.height()) as usize];
    for t in Tile::grid(cam.width(), cam.height(), tile) {
        let mut out = TileOut::new(t, sh.background);
        FullSchedule.render_tile(&ctx, t, &mut out);
        for y in t.y0..t.y0 + t.height {
            for x in t.x0..t.x0 + t.width {
                px[(y * cam.width() + x) as usize] = (out.colour(x, y), out.leaf(x, y), out.depth(x, y).to_bits());
            }
        }
    }
    px
}

#[test]
fn every_path_renders_the_scalar_frame() {
    let cams = [
        Camera::new([3.0, 3.5, 7.0], [0.0, 0.3, 0.0], [0.0, 1.0, 0.0], 40.0, 121, 91).expect("camera"),
        // From inside the scene box: rays that start inside the cube are
        // traced alone by the kernel.
        Camera::new([0.5, 0.4, 3.0], [-1.0, 0.5, -1.0], [0.0, 1.0, 0.0], 70.0, 67, 45).expect("camera"),
    ];
    for surface in [false, true] {
        let tree = scene(surface);
        for cam in &cams {
            let want = frame(&tree, cam, surface, Simd::Scalar, [0, 0]);
            assert!(
                want.iter().any(|p| p.1 != octree_render::MISS),
                "the camera sees the scene"
            );
            for simd in Simd::ALL {
                if !simd.available() {
                    println!("{}: skipped, this CPU lacks it", simd.name());
                    continue;
                }
                for tile in [[0, 0], [64, 16], [7, 5]] {
                    let got = frame(&tree, cam, surface, simd, tile);
                    let diff = want.iter().zip(&got).filter(|(a, b)| a != b).count();
                    assert_eq!(
                        diff,
                        0,
                        "{} surface {surface} tile {tile:?}: pixels differ",
                        simd.name()
                    );
                }
            }
        }
    }
}

/// The pixel rays full tracing makes a fan at a time
/// (`TileRays::pixel_rays_into`, on every SIMD path) are `pixel_ray`'s bit
/// for bit: world origin and direction, the integer ray's points, start,
/// octant and miss flag; for cameras outside the cube, inside it and on a
/// main axis, in a tile whose pixel count leaves a partial fan.
#[test]
fn fan_rays_equal_pixel_rays_bit_for_bit() {
    let tree = scene(false);
    let sh = Shading::default();
    let cams = [
        Camera::new([6.0, 4.0, 7.0], [0.0, 0.3, 0.0], [0.0, 1.0, 0.0], 50.0, 37, 23).unwrap(),
        Camera::new([0.1, 0.4, 0.2], [1.0, 0.2, -0.5], [0.0, 1.0, 0.0], 90.0, 37, 23).unwrap(),
        Camera::new([0.0, 9.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 30.0, 37, 23).unwrap(),
    ];
    let bits = |r: &octree_render::PixelRay| {
        let w = (r.world.origin().map(f64::to_bits), r.world.dir().map(f64::to_bits));
        let i = r.index.map(|i| {
            (
                i.main(),
                i.octant(),
                i.planes(),
                i.start(),
                i.misses(),
                i.origin().map(f64::to_bits),
                i.dir().map(f64::to_bits),
            )
        });
        (w, i)
    };
    for cam in &cams {
        let ctx = FrameContext::new(&tree, cam, &sh);
        let tile = Tile {
            x0: 0,
            y0: 0,
            width: cam.width(),
            height: cam.height(),
        };
        let rays = ctx.tile_rays(tile);
        let pixels: Vec<(u32, u32)> = (0..cam.height())
            .flat_map(|y| (0..cam.width()).map(move |x| (x, y)))
            .collect();
        assert_ne!(pixels.len() % octree_trace::fan::FAN_LANES, 0);
        for simd in Simd::ALL.into_iter().filter(|s| s.available()) {
            let mut out = Vec::new();
            rays.pixel_rays_into(simd, &pixels, &mut Default::default(), &mut out);
            assert_eq!(out.len(), pixels.len());
            for (r, &(x, y)) in out.iter().zip(&pixels) {
                assert_eq!(
                    bits(&r.ray),
                    bits(&rays.pixel_ray(x, y)),
                    "{} pixel ({x}, {y})",
                    simd.name()
                );
                assert!(r.hit.is_none());
            }
        }
    }
}
