//! Build time, peak memory and bytes per boundary voxel of a sphere at depths
//! 8, 10 and 12, for volume and shell with F32 or Oct16 normals and Rgb8 or
//! palette colour.
//!
//! `cargo run --release -p octree-core --example memory [-- DEPTH...]`
//!
//! Each build runs in a fresh child process (this program started with
//! `--one ...`), so that the kernel's high-water mark of resident memory
//! (`VmHWM` in `/proc/self/status`, Linux only) is that build's peak. "Tree"
//! bytes are `Tree::memory()`: the node array and the channels, by length;
//! the leaves themselves are implicit in the node masks.
//!
//! Not here: timing statistics (see `benches/build.rs`).

use std::process::Command;
use std::time::Instant;

use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Sphere, build};

/// The unit sphere in a fitted frame, as in `benches/build.rs`.
const SPHERE: Sphere = Sphere {
    centre: [0.0; 3],
    radius: 1.0,
    colour: [200, 120, 40],
};

/// A `kB` field of `/proc/self/status`, in KiB; 0 where unavailable.
fn status_kib(field: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix(field)?.strip_prefix(':'))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

fn normal_name(n: NormalEncoding) -> &'static str {
    match n {
        NormalEncoding::F32x3 => "f32",
        NormalEncoding::Oct32 => "oct32",
        NormalEncoding::Oct16 => "oct16",
    }
}

fn colour_name(c: ColourEncoding) -> &'static str {
    match c {
        ColourEncoding::Rgb8 => "rgb8",
        ColourEncoding::Palette => "palette",
    }
}

/// One build in this process; prints one tab-separated line of figures.
fn one(depth: u8, form: Form, normal: NormalEncoding, colour: ColourEncoding, threads: usize) {
    let before = status_kib("VmHWM");
    let opts = BuildOptions {
        depth,
        form,
        channels: ChannelSpec {
            normal: Some(normal),
            colour: Some(colour),
            diffuse: false,
            surface: None,
        },
        threads,
        ..BuildOptions::default()
    };
    let t0 = Instant::now();
    let tree = build(&SPHERE, &opts, &|_| {}).expect("the sphere builds");
    let secs = t0.elapsed().as_secs_f64();
    let hwm = status_kib("VmHWM");
    let rss = status_kib("VmRSS");
    let k = tree.kind_counts();
    let m = tree.memory();
    let colour_got = colour_name(tree.channel_spec().colour.expect("colour was requested"));
    println!(
        "{depth}\t{}\t{}\t{colour_got}\t{threads}\t{secs:.3}\t{before}\t{hwm}\t{rss}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
        form.name(),
        normal_name(normal),
        k.boundary_voxel,
        k.leaves(),
        k.intermediate,
        m.nodes,
        m.normal,
        m.colour,
        m.total()
    );
}

fn parse_one(args: &[String]) -> Option<()> {
    let depth: u8 = args.first()?.parse().ok()?;
    let form = match args.get(1)?.as_str() {
        "volume" => Form::Volume,
        "shell" => Form::Shell,
        _ => return None,
    };
    let normal = match args.get(2)?.as_str() {
        "f32" => NormalEncoding::F32x3,
        "oct32" => NormalEncoding::Oct32,
        "oct16" => NormalEncoding::Oct16,
        _ => return None,
    };
    let colour = match args.get(3)?.as_str() {
        "rgb8" => ColourEncoding::Rgb8,
        "palette" => ColourEncoding::Palette,
        _ => return None,
    };
    let threads = args.get(4)?.parse().ok()?;
    one(depth, form, normal, colour, threads);
    Some(())
}

fn mib(kib: u64) -> f64 {
    kib as f64 / 1024.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--one") {
        if parse_one(&args[1..]).is_none() {
            eprintln!("usage: memory --one DEPTH volume|shell f32|oct32|oct16 rgb8|palette THREADS");
            std::process::exit(2);
        }
        return;
    }
    let depths: Vec<u8> = if args.is_empty() {
        vec![8, 10, 12]
    } else {
        args.iter().map(|a| a.parse().expect("depths are numbers")).collect()
    };
    let exe = std::env::current_exe().expect("own executable");
    let configs = [
        ("volume", "f32", "rgb8"),
        ("volume", "oct16", "rgb8"),
        ("volume", "oct16", "palette"),
        ("shell", "f32", "rgb8"),
        ("shell", "oct16", "rgb8"),
        ("shell", "oct16", "palette"),
    ];
    println!("sphere (unit sphere, fitted frame, margin 0.01), serial build, one fresh process per row");
    println!(
        "| depth | form | normal | colour | build s | peak RSS MiB | RSS after MiB | boundary voxels | leaves | nodes | \
         tree MiB | node B/bv | normal B/bv | colour B/bv | total B/bv |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &depth in &depths {
        for (form, normal, colour) in configs {
            let out = Command::new(&exe)
                .args(["--one", &depth.to_string(), form, normal, colour, "1"])
                .output()
                .expect("child runs");
            if !out.status.success() {
                eprintln!(
                    "depth {depth} {form} {normal} {colour}: child failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
                continue;
            }
            let line = String::from_utf8_lossy(&out.stdout);
            let f: Vec<&str> = line.trim().split('\t').collect();
            let num = |i: usize| f[i].parse::<f64>().expect("numeric field");
            let bv = num(9);
            println!(
                "| {} | {} | {} | {} | {:.2} | {:.1} | {:.1} | {} | {} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} |",
                f[0],
                f[1],
                f[2],
                f[3],
                num(5),
                mib(num(7) as u64),
                mib(num(8) as u64),
                f[9],
                f[10],
                f[11],
                num(15) / (1024.0 * 1024.0),
                num(12) / bv,
                num(13) / bv,
                num(14) / bv,
                num(15) / bv
            );
        }
    }
}
