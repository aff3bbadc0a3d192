//! Criterion benchmarks: the integer traversal against the float baseline on
//! the same trees and rays, and the state byte alone.
//!
//! Scenes: a sphere and a bumpy sine surface at depths 7, 9 and 12, seen from
//! outside by a 64x64 grid of primary rays from a fixed eye. Nodes visited per
//! ray are printed once per scene (stderr) beside the timings, and at the end
//! a summary table (stderr): the best of 30 interleaved repetitions per scene,
//! which a busy shared machine disturbs far less than criterion's means (a
//! repetition of 4,096 rays takes a few ms, so some run undisturbed).

// `criterion_group!` generates a public function without documentation.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use octree_core::{Aabb, BuildOptions, CellBox, Class, Form, Solid, Sphere, Surface, Tree, build};
use octree_trace::{BoxRay, IndexRay, Stats, WorldRay, float, integer};

/// `z < h0 + a sin(fx) sin(fy)` over the unit square: a bumpy surface.
struct Bumpy;

impl Bumpy {
    const H0: f64 = 0.5;
    const A: f64 = 0.08;
    const F: f64 = 25.0;
    fn h(x: f64, y: f64) -> f64 {
        Self::H0 + Self::A * (Self::F * x).sin() * (Self::F * y).sin()
    }
}

impl Solid for Bumpy {
    fn bounds(&self) -> Aabb {
        Aabb::new([0.0; 3], [1.0, 1.0, 1.0])
    }
    fn classify(&self, b: &Aabb) -> Class {
        let (cx, cy) = ((b.min[0] + b.max[0]) * 0.5, (b.min[1] + b.max[1]) * 0.5);
        let r = ((b.max[0] - b.min[0]).powi(2) + (b.max[1] - b.min[1]).powi(2)).sqrt() * 0.5;
        // Lipschitz bound of h: A * F * sqrt(2).
        let slack = Self::A * Self::F * std::f64::consts::SQRT_2 * r;
        let h = Self::h(cx, cy);
        if b.min[2] >= h + slack {
            Class::Outside
        } else if b.max[2] < h - slack {
            Class::Inside
        } else {
            Class::Boundary
        }
    }
    fn surface(&self, b: &Aabb) -> Surface {
        let (x, y) = ((b.min[0] + b.max[0]) * 0.5, (b.min[1] + b.max[1]) * 0.5);
        let gx = Self::A * Self::F * (Self::F * x).cos() * (Self::F * y).sin();
        let gy = Self::A * Self::F * (Self::F * x).sin() * (Self::F * y).cos();
        Surface {
            normal: octree_core::solid::normalise([-gx, -gy, 1.0]),
            colour: [200, 200, 200],
        }
    }
}

fn scene(name: &str, depth: u8) -> Tree {
    let opts = BuildOptions {
        depth,
        form: Form::Shell,
        threads: 2,
        ..Default::default()
    };
    match name {
        "sphere" => build(
            &Sphere {
                centre: [0.0; 3],
                radius: 1.0,
                colour: [255; 3],
            },
            &opts,
            &|_| {},
        ),
        _ => build(&Bumpy, &opts, &|_| {}),
    }
    .expect("bench scene builds")
}

/// Primary rays from a fixed eye through a 64x64 grid covering the object.
fn rays(tree: &Tree, name: &str) -> Vec<IndexRay> {
    let (eye, centre, half) = match name {
        "sphere" => ([1.5, 2.0, 3.5], [0.0, 0.0, 0.0], 1.1),
        _ => ([0.5, -0.6, 1.6], [0.5, 0.5, 0.5], 0.6),
    };
    let fwd: [f64; 3] = [0, 1, 2].map(|a| centre[a] - eye[a]);
    let len = (fwd[0] * fwd[0] + fwd[1] * fwd[1] + fwd[2] * fwd[2]).sqrt();
    let f = fwd.map(|c| c / len);
    let up = [0.0, 0.0, 1.0];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let r = cross(f, up);
    let rl = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let r = r.map(|c| c / rl);
    let u = cross(r, f);
    let n = 64;
    let mut out = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let sx = ((i as f64 + 0.5) / n as f64 * 2.0 - 1.0) * half / len;
            let sy = ((j as f64 + 0.5) / n as f64 * 2.0 - 1.0) * half / len;
            let d = [0, 1, 2].map(|a| f[a] + sx * r[a] + sy * u[a]);
            let w = WorldRay::new(eye, d).expect("finite ray");
            out.push(w.to_index(tree.frame()).expect("ray maps"));
        }
    }
    out
}

type TraceFn = fn(&Tree, &IndexRay, &mut Stats) -> Option<octree_trace::Hit>;

/// Repetitions of the on-CPU summary (interleaved integer / float).
const SUMMARY_REPS: usize = 30;

/// Wall-clock ns one call of `run` took.
fn timed(run: impl FnOnce()) -> f64 {
    let t0 = std::time::Instant::now();
    run();
    t0.elapsed().as_nanos() as f64
}

/// One scene's row of the summary table.
struct Row {
    name: &'static str,
    depth: u8,
    nodes: f64,
    /// Best ns per ray: integer, float.
    ns: [f64; 2],
}

/// Best-of-[`SUMMARY_REPS`] ns per ray of each traversal, interleaved.
fn best_ns_per_ray(tree: &Tree, rays: &[IndexRay], fns: &[(&str, TraceFn); 2]) -> [f64; 2] {
    let mut best = [f64::INFINITY; 2];
    for _ in 0..SUMMARY_REPS {
        for (k, (_, f)) in fns.iter().enumerate() {
            let ns = timed(|| {
                let mut st = Stats::default();
                let mut n = 0u32;
                for r in rays {
                    n += f(tree, r, &mut st).is_some() as u32;
                }
                black_box(n);
            });
            best[k] = best[k].min(ns / rays.len() as f64);
        }
    }
    best
}

fn print_summary(rows: &[Row]) {
    eprintln!("\nsummary: best of {SUMMARY_REPS} interleaved repetitions (wall clock)");
    eprintln!(
        "{:<7} {:>5} {:>9} {:>14} {:>8} {:>12} {:>8} {:>14}",
        "scene", "depth", "nodes/ray", "integer ns/ray", "Mrays/s", "float ns/ray", "Mrays/s", "float/integer"
    );
    for r in rows {
        eprintln!(
            "{:<7} {:>5} {:>9.1} {:>14.0} {:>8.2} {:>12.0} {:>8.2} {:>14.2}",
            r.name,
            r.depth,
            r.nodes,
            r.ns[0],
            1e3 / r.ns[0],
            r.ns[1],
            1e3 / r.ns[1],
            r.ns[1] / r.ns[0]
        );
    }
}

fn bench_trace(c: &mut Criterion) {
    let mut g = c.benchmark_group("trace");
    let mut rows = Vec::new();
    for name in ["sphere", "bumpy"] {
        for depth in [7u8, 9, 12] {
            let tree = scene(name, depth);
            let rays = rays(&tree, name);
            let fns: [(&str, TraceFn); 2] = [("integer", integer::trace), ("float", float::trace)];
            let mut nodes = 0.0;
            for (label, f) in fns {
                let mut st = Stats::default();
                let hits = rays.iter().filter(|r| f(&tree, r, &mut st).is_some()).count();
                nodes = st.nodes_visited as f64 / rays.len() as f64;
                eprintln!(
                    "{name} depth {depth} {label}: {hits}/{} hits, {nodes:.1} nodes visited per ray",
                    rays.len(),
                );
            }
            rows.push(Row {
                name,
                depth,
                nodes,
                ns: best_ns_per_ray(&tree, &rays, &fns),
            });
            g.throughput(Throughput::Elements(rays.len() as u64));
            for (label, f) in fns {
                g.bench_with_input(BenchmarkId::new(format!("{name}-{label}"), depth), &rays, |b, rays| {
                    b.iter(|| {
                        let mut st = Stats::default();
                        let mut n = 0u32;
                        for r in rays {
                            n += f(&tree, r, &mut st).is_some() as u32;
                        }
                        black_box(n)
                    })
                });
            }
        }
    }
    g.finish();
    print_summary(&rows);
}

fn bench_state_byte(c: &mut Criterion) {
    let tree = scene("sphere", 7);
    let probes: Vec<BoxRay> = rays(&tree, "sphere")
        .iter()
        .filter_map(|r| BoxRay::new(r, CellBox::ROOT))
        .filter(|p| p.state() != 0)
        .collect();
    let mut best = f64::INFINITY;
    for _ in 0..SUMMARY_REPS {
        let ns = timed(|| {
            let mut acc = 0u8;
            for p in &probes {
                acc ^= p.state();
            }
            black_box(acc);
        });
        best = best.min(ns / probes.len() as f64);
    }
    eprintln!(
        "state byte at the root: {} probes, best {best:.1} ns each (best of {SUMMARY_REPS} repetitions)",
        probes.len()
    );
    let mut g = c.benchmark_group("state-byte");
    g.throughput(Throughput::Elements(probes.len() as u64));
    g.bench_function("root", |b| {
        b.iter(|| {
            let mut acc = 0u8;
            for p in &probes {
                acc ^= p.state();
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_trace, bench_state_byte);
criterion_main!(benches);
