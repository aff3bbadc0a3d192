//! Criterion benchmarks of the builder: a sphere shell (Oct16 normals, Rgb8
//! colour, fitted frame) at depths 8, 10 and 12, serial and on 2 threads.
//!
//! The boundary voxel count of each tree is printed once (stderr) beside the
//! timings. Memory figures are not here: see `examples/memory.rs`, which
//! measures each build in a fresh process.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_main};
use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Sphere, build};

/// The unit sphere; the fitted frame puts its surface at radius ~0.49 of the
/// root (default margin 0.01).
const SPHERE: Sphere = Sphere {
    centre: [0.0; 3],
    radius: 1.0,
    colour: [200, 120, 40],
};

fn opts(depth: u8, threads: usize) -> BuildOptions {
    BuildOptions {
        depth,
        form: Form::Shell,
        channels: ChannelSpec {
            normal: Some(NormalEncoding::Oct16),
            colour: Some(ColourEncoding::Rgb8),
            diffuse: false,
            surface: None,
        },
        threads,
        ..BuildOptions::default()
    }
}

fn build_sphere_shell(c: &mut Criterion) {
    let mut g = c.benchmark_group("build_sphere_shell");
    for depth in [8u8, 10, 12] {
        // Depths 10 and 12 take seconds per build: criterion's minimum of 10
        // samples of one build each (flat sampling; the default linear mode
        // would run 55 builds).
        if depth >= 10 {
            g.sample_size(10);
            g.sampling_mode(SamplingMode::Flat);
            g.measurement_time(Duration::from_secs(if depth == 12 { 120 } else { 20 }));
        } else {
            g.sample_size(30);
            g.sampling_mode(SamplingMode::Auto);
            g.measurement_time(Duration::from_secs(10));
        }
        let bv = build(&SPHERE, &opts(depth, 1), &|_| {})
            .unwrap()
            .kind_counts()
            .boundary_voxel;
        eprintln!("sphere shell depth {depth}: {bv} boundary voxels");
        for threads in [1usize, 2] {
            g.bench_with_input(
                BenchmarkId::new(format!("threads_{threads}"), depth),
                &depth,
                |b, &d| {
                    let o = opts(d, threads);
                    b.iter(|| black_box(build(black_box(&SPHERE), &o, &|_| {}).unwrap()));
                },
            );
        }
    }
    g.finish();
}

/// Every benchmark of this file. Written out rather than by
/// `criterion_group!`, whose generated `pub fn` has no docs (`missing_docs`).
fn benches() {
    let mut c = Criterion::default().configure_from_args();
    build_sphere_shell(&mut c);
}

criterion_main!(benches);
