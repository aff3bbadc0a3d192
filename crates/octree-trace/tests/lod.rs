//! Level-of-detail traversal: threshold 0 is `trace` ray by ray (same leaf,
//! cell, t and node count), a positive threshold visits fewer nodes, stops
//! no later along the ray than the exact hit, and reports nodes only above
//! the depth of the leaves.

use octree_core::{BuildOptions, Form, Sphere, Tree, build};
use octree_trace::{IndexRay, Lod, LodHit, LodTarget, Stats, WorldRay, trace, trace_lod};

fn sphere(depth: u8) -> Tree {
    let opts = BuildOptions {
        depth,
        form: Form::Shell,
        ..Default::default()
    };
    let s = Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [255; 3],
    };
    build(&s, &opts, &|_| {}).unwrap()
}

/// A 64 x 64 pinhole fan from `eye` at the origin; the pixel angle.
fn rays(tree: &Tree, eye: [f64; 3]) -> (Vec<IndexRay>, f64) {
    let n = 64;
    let fov: f64 = 0.9;
    let f = [-eye[0], -eye[1], -eye[2]];
    let l = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    let f = f.map(|c| c / l);
    // Any two axes orthogonal to f.
    let up = if f[1].abs() < 0.9 {
        [0.0, 1.0, 0.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let r = cross(f, up);
    let u = cross(r, f);
    let mut out = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let x = ((i as f64 + 0.5) / n as f64 - 0.5) * 2.0 * (fov / 2.0).tan();
            let y = ((j as f64 + 0.5) / n as f64 - 0.5) * 2.0 * (fov / 2.0).tan();
            let d = [0, 1, 2].map(|a| f[a] + x * r[a] + y * u[a]);
            let dl = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let w = WorldRay::new(eye, d.map(|c| c / dl)).unwrap();
            if let Ok(ir) = w.to_index(tree.frame()) {
                out.push(ir);
            }
        }
    }
    (out, fov / n as f64)
}

#[test]
fn threshold_zero_is_trace() {
    let t = sphere(7);
    // Outside the cube, and inside it (rays that start in the tree).
    for eye in [[1.5, 2.0, 3.5], [0.3, 0.9, 0.2], [-0.99, 0.1, 0.05]] {
        let (rs, pa) = rays(&t, eye);
        for lod in [
            Lod {
                pixel_angle: pa,
                threshold: 0.0,
            },
            Lod {
                pixel_angle: 0.0,
                threshold: 4.0,
            },
        ] {
            for r in &rs {
                let (mut s1, mut s2) = (Stats::default(), Stats::default());
                let exact = trace(&t, r, &mut s1).map(LodHit::from);
                let got = trace_lod(&t, r, &lod, &mut s2);
                assert_eq!(got, exact, "{r:?}");
                assert_eq!(s1, s2);
            }
        }
    }
}

#[test]
fn positive_threshold_visits_fewer_nodes_and_stops_no_later() {
    let t = sphere(9);
    for eye in [[1.5, 2.0, 3.5], [0.3, 0.9, 0.2]] {
        let (rs, pa) = rays(&t, eye);
        let mut prev = u64::MAX;
        for th in [0.0, 0.5, 1.0, 2.0, 4.0, 16.0] {
            let lod = Lod {
                pixel_angle: pa,
                threshold: th,
            };
            let mut total = Stats::default();
            let mut nodes = 0;
            for r in &rs {
                let mut s = Stats::default();
                let exact = trace(&t, r, &mut s);
                let got = trace_lod(&t, r, &lod, &mut total);
                if let Some(e) = exact {
                    let g = got.expect("a ray that hits a leaf meets a node containing it or before it");
                    assert!(g.t <= e.t + 1e-9, "stopped later than the exact hit");
                }
                if let Some(LodHit {
                    target: LodTarget::Node(_),
                    cell,
                    ..
                }) = got
                {
                    assert!(cell.depth() < t.depth());
                    nodes += 1;
                }
            }
            assert!(total.nodes_visited <= prev, "threshold {th}");
            if th >= 2.0 {
                assert!(nodes > 0 && total.nodes_visited < prev, "threshold {th}");
            }
            prev = total.nodes_visited;
        }
    }
}
