//! The builder's memory budget (issue 14, "aborts"): with a limit set
//! (`octree_core::budget::set_limit`), a build whose probe estimate exceeds
//! it is refused before it starts, one that passes it while building stops
//! with an error, and a build within it is unchanged.
//!
//! The limit is process-wide, so these tests run one at a time (a lock) in
//! their own test binary.

use std::sync::Mutex;

use octree_core::budget::{self, Limit};
use octree_core::{BuildOptions, ChannelSpec, ErrorKind, Form, Sphere, Tree, build};

static SERIAL: Mutex<()> = Mutex::new(());

fn sphere() -> Sphere {
    Sphere {
        centre: [0.0; 3],
        radius: 1.0,
        colour: [200, 60, 50],
    }
}

fn opts(depth: u8, threads: usize) -> BuildOptions {
    BuildOptions {
        depth,
        form: Form::Shell,
        channels: ChannelSpec::default(),
        threads,
        ..Default::default()
    }
}

fn with_limit<T>(bytes: Option<u64>, f: impl FnOnce() -> T) -> T {
    let _g = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    budget::set_limit(bytes.map(|bytes| Limit {
        bytes,
        source: "the test's limit".into(),
    }));
    let r = f();
    budget::set_limit(None);
    r
}

fn options_message(r: Result<Tree, octree_core::Error>) -> String {
    match r.map(|_| ()).unwrap_err().kind() {
        ErrorKind::Options(m) => m.clone(),
        k => panic!("expected an options error, got {k:?}"),
    }
}

#[test]
fn the_estimate_is_close_to_the_built_counts() {
    let o = opts(10, 2);
    let frame = octree_core::Frame::fit(&octree_core::Solid::bounds(&sphere()), o.margin).unwrap();
    let e = budget::estimate(&sphere(), &frame, 10, Form::Shell, &o.channels).expect("depth 10 is estimated");
    let t = with_limit(None, || build(&sphere(), &o, &|_| {}).unwrap());
    let (nodes, leaves) = (t.nodes().len() as f64, t.n_leaves() as f64);
    assert!(
        (e.nodes / nodes - 1.0).abs() < 0.05,
        "nodes {nodes} estimated {}",
        e.nodes
    );
    assert!(
        (e.leaves / leaves - 1.0).abs() < 0.05,
        "leaves {leaves} estimated {}",
        e.leaves
    );
    assert!(
        (3.5..4.5).contains(&e.growth),
        "a sphere's boundary grows about 4x: {}",
        e.growth
    );
    // Not estimated below ESTIMATED_FROM: the running count guards those.
    assert!(budget::estimate(&sphere(), &frame, budget::ESTIMATED_FROM - 1, Form::Shell, &o.channels).is_none());
}

#[test]
fn a_unit_sphere_at_depth_14_is_refused_before_it_starts() {
    let start = std::time::Instant::now();
    let m = with_limit(Some(16 << 30), || {
        options_message(build(&sphere(), &opts(14, 2), &|_| {}))
    });
    for needle in [
        "depth 14",
        "estimated",
        "GiB",
        "memory limit of 16.0 GiB",
        "the test's limit",
    ] {
        assert!(m.contains(needle), "{needle:?} missing from: {m}");
    }
    // The probe alone (depth 7), not the 23 s of the build that aborted.
    assert!(start.elapsed().as_secs() < 20, "took {:?}", start.elapsed());
}

#[test]
fn a_build_that_passes_the_limit_stops_with_an_error() {
    // Depth 7 is not estimated; its nodes and leaves (about 2.4 MB of
    // them) pass a 1 MiB limit while building, serial and threaded.
    for threads in [1, 4] {
        let m = with_limit(Some(1 << 20), || {
            options_message(build(&sphere(), &opts(7, threads), &|_| {}))
        });
        assert!(
            m.contains("depth 7") && m.contains("passed the memory limit of 1.0 MiB"),
            "{m}"
        );
    }
}

#[test]
fn a_build_within_the_limit_is_unchanged() {
    let plain = with_limit(None, || build(&sphere(), &opts(8, 2), &|_| {}).unwrap());
    let limited = with_limit(Some(1 << 30), || build(&sphere(), &opts(8, 2), &|_| {}).unwrap());
    assert!(plain == limited);
    assert_eq!(plain.to_bytes(), limited.to_bytes());
}
