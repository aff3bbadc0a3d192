//! Hostile input (issue 14) through the `octree` binary, by the issue's
//! classes. Every case checks the exit status (1, one message naming the
//! file or flag, no panic) and that nothing on disk was lost.
//!
//! - aborts: decompression bombs run under `ulimit -v`, where the old
//!   readers' allocations failed (SIGABRT);
//! - progressive: an empty tree built `--progressive` renders at every
//!   `--max-depth`;
//! - outputs: devices, FIFOs, symlinks, directories, inputs and duplicate
//!   outputs are refused before any work, and a failed command leaves old
//!   files and no temporaries;
//! - accepted without a word: ignored flag combinations and a disjoint
//!   `scene_box` are errors.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{BIN, BOX_SCENE, check_fails, fails, octree, ok};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("hostile", name)
}

/// `octree ARGS` under an address-space limit of `kib` KiB.
fn octree_limited(dir: &Path, kib: u64, args: &[&str]) -> Output {
    let script = format!("ulimit -v {kib} && exec \"$0\" \"$@\"");
    Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// Names in `dir` that look like our temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

// --- aborts ---------------------------------------------------------------

/// A zstd frame of `total` copies of `byte` in 64 KiB RLE blocks, without
/// a content size.
fn rle_frame(byte: u8, total: u64) -> Vec<u8> {
    let mut f = vec![0x28, 0xB5, 0x2F, 0xFD, 0x00, 0x38];
    let mut left = total;
    while left > 0 {
        let n = left.min(65536) as u32;
        left -= n as u64;
        let h = u32::from(left == 0) | (1 << 1) | (n << 3);
        f.extend_from_slice(&h.to_le_bytes()[..3]);
        f.push(byte);
    }
    f
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
        }
    }
    !c
}

/// A valid `.oct` header (from a real file) edited to claim `n_nodes`
/// nodes and one leaf at depth 14, then one MASK section: 4 GiB of zeros
/// from 256 KiB, lengths and CRCs valid.
fn oct_bomb(real: &[u8], n_nodes: u64) -> Vec<u8> {
    let mut b = real[..84].to_vec();
    b[13] = 14;
    b[16..20].copy_from_slice(&[0, 0, 0, 1]); // no channels, one section
    b[20..23].copy_from_slice(&[0, 0, 0]);
    b[56..64].copy_from_slice(&n_nodes.to_le_bytes());
    b[64..72].copy_from_slice(&1u64.to_le_bytes());
    let stored = rle_frame(0, 4 * n_nodes);
    let mut h = b"MASK".to_vec();
    h.extend_from_slice(&(4 * n_nodes).to_le_bytes());
    h.extend_from_slice(&(stored.len() as u64).to_le_bytes());
    let crc = crc32(&[&h[..], &stored[..]].concat());
    h.extend_from_slice(&crc.to_le_bytes());
    b.extend_from_slice(&h);
    b.extend_from_slice(&stored);
    let len = b.len() as u64;
    b[72..80].copy_from_slice(&len.to_le_bytes());
    let crc = crc32(&b[..80]);
    b[80..84].copy_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn abort_oct_zstd_bomb_is_an_error_under_a_memory_limit() {
    let d = temp_dir("oct-bomb");
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    // A channel-less tree, so the header needs no channel edits.
    std::fs::write(
        d.join("plain.ron"),
        BOX_SCENE.replace("depth: 4,", "depth: 4,\n    channels: (normal: None, colour: None),"),
    )
    .unwrap();
    ok(&d, &["build", "plain.ron", "-o", "plain.oct"]);
    let real = std::fs::read(d.join("plain.oct")).unwrap();
    // 2^30 nodes: a MASK section of 4 GiB (the reader's limit), 256 KiB stored.
    let bomb = oct_bomb(&real, 1 << 30);
    assert!(bomb.len() < 300_000);
    std::fs::write(d.join("bomb.oct"), &bomb).unwrap();
    let args = ["info", "bomb.oct"];
    let o = octree_limited(&d, 1 << 20, &args);
    check_fails(&o, &args, &["bomb.oct", "node 0"]);
    let args = ["render", "bomb.oct", "-o", "b.png"];
    check_fails(&octree_limited(&d, 1 << 20, &args), &args, &["bomb.oct"]);
    assert!(!d.join("b.png").exists());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn abort_nifti_gzip_bomb_is_an_error_under_a_memory_limit() {
    let d = temp_dir("nii-bomb");
    // A 4^3 uint8 header, then 1.1 GiB of zeros: 1100 gzip members of
    // 1 MiB each (about 1 KB apiece). The old reader inflated all of it.
    let mut head = vec![0u8; 352];
    head[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, v) in [3i16, 4, 4, 4, 1, 1, 1, 1].iter().enumerate() {
        head[40 + 2 * i..42 + 2 * i].copy_from_slice(&v.to_le_bytes());
    }
    head[70..72].copy_from_slice(&2i16.to_le_bytes());
    head[72..74].copy_from_slice(&8i16.to_le_bytes());
    for i in 0..8 {
        head[76 + 4 * i..80 + 4 * i].copy_from_slice(&1f32.to_le_bytes());
    }
    head[108..112].copy_from_slice(&352f32.to_le_bytes());
    head[344..348].copy_from_slice(b"n+1\0");
    let gz = |bytes: &[u8]| {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        e.write_all(bytes).unwrap();
        e.finish().unwrap()
    };
    let mut file = gz(&head);
    let member = gz(&vec![0u8; 1 << 20]);
    for _ in 0..1100 {
        file.extend_from_slice(&member);
    }
    assert!(file.len() < 3_000_000, "{}", file.len());
    std::fs::write(d.join("bomb.nii.gz"), &file).unwrap();
    std::fs::write(
        d.join("mri.ron"),
        "Scene(source: Volume((file: Nifti(\"bomb.nii.gz\"), iso: 0.5)), depth: 4, camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5), fov_y: 40))\n",
    )
    .unwrap();
    let args = ["build", "mri.ron", "-o", "mri.oct"];
    check_fails(
        &octree_limited(&d, 1 << 20, &args),
        &args,
        &["bomb.nii.gz", "bytes after the voxel data"],
    );
    assert!(!d.join("mri.oct").exists());
    assert!(temporaries(&d).is_empty());
    std::fs::remove_dir_all(&d).ok();
}

// --- progressive ----------------------------------------------------------

#[test]
fn progressive_empty_tree_renders_at_every_max_depth() {
    let d = temp_dir("prog-empty");
    // A box minus a larger box: no leaves, depth 5.
    std::fs::write(
        d.join("empty.ron"),
        "Scene(source: Csg((op: Difference, a: Box((min: (0, 0, 0), max: (1, 1, 1))), \
         b: Box((min: (-1, -1, -1), max: (2, 2, 2))))), depth: 5, image: (width: 16, height: 12), camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5), fov_y: 40))\n",
    )
    .unwrap();
    let out = ok(&d, &["build", "empty.ron", "--progressive", "-o", "e.oct"]);
    assert!(out.contains("0 leaves"), "{out}");
    for depth in 0..=14 {
        let s = depth.to_string();
        ok(&d, &["render", "e.oct", "--max-depth", &s, "-o", "e.png"]);
    }
    let info = ok(&d, &["info", "e.oct", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&info).unwrap();
    assert_eq!(v["levels"].as_array().map(Vec::len), Some(6), "{info}");
    std::fs::remove_dir_all(&d).ok();
}

// --- outputs clobbered ----------------------------------------------------

#[test]
fn outputs_that_are_not_regular_files_are_refused_and_kept() {
    let d = temp_dir("out-kinds");
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    ok(&d, &["build", "box.ron", "-o", "box.oct"]);
    // A FIFO (opening it for writing would block forever, too).
    assert!(Command::new("mkfifo").arg(d.join("fifo")).status().unwrap().success());
    fails(&d, &["render", "box.ron", "-o", "fifo"], &["-o fifo", "a FIFO"]);
    fails(&d, &["build", "box.ron", "-o", "fifo"], &["a FIFO"]);
    // A symbolic link: neither it nor its target changes.
    std::fs::write(d.join("target.png"), b"keep").unwrap();
    std::os::unix::fs::symlink("target.png", d.join("link.png")).unwrap();
    fails(
        &d,
        &["render", "box.ron", "-o", "link.png"],
        &["link.png", "a symbolic link"],
    );
    assert!(
        std::fs::symlink_metadata(d.join("link.png"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read(d.join("target.png")).unwrap(), b"keep");
    // A character device.
    fails(
        &d,
        &["render", "box.ron", "-o", "/dev/null"],
        &["/dev/null", "a character device"],
    );
    fails(
        &d,
        &["csg", "union", "box.oct", "box.oct", "-o", "/dev/null"],
        &["a character device"],
    );
    // A directory, with and without a trailing slash.
    std::fs::create_dir(d.join("sub")).unwrap();
    fails(&d, &["render", "box.ron", "-o", "sub"], &["-o sub", "a directory"]);
    fails(
        &d,
        &["render", "box.ron", "--depth-out", "sub/", "-o", "x.png"],
        &["--depth-out sub/", "folder"],
    );
    // A missing folder.
    fails(
        &d,
        &["render", "box.ron", "-o", "nowhere/x.png"],
        &["-o nowhere/x.png", "nowhere"],
    );
    assert!(temporaries(&d).is_empty(), "{:?}", temporaries(&d));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn outputs_equal_to_an_input_or_to_each_other_are_refused() {
    let d = temp_dir("out-same");
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    ok(&d, &["build", "box.ron", "-o", "box.oct"]);
    let scene = std::fs::read(d.join("box.ron")).unwrap();
    let tree = std::fs::read(d.join("box.oct")).unwrap();
    fails(
        &d,
        &["build", "box.ron", "-o", "box.ron"],
        &["-o box.ron", "is the input box.ron"],
    );
    std::fs::create_dir(d.join("sub")).unwrap();
    fails(
        &d,
        &["render", "box.oct", "-o", "./sub/../box.oct"],
        &["is the input box.oct"],
    );
    fails(
        &d,
        &["csg", "union", "box.oct", "box.oct", "-o", "box.oct"],
        &["is the input"],
    );
    fails(
        &d,
        &["render", "box.oct", "--depth-out", "box.oct", "-o", "x.png"],
        &["--depth-out box.oct", "input"],
    );
    // A hard link to the input is the input.
    std::fs::hard_link(d.join("box.oct"), d.join("alias.oct")).unwrap();
    fails(
        &d,
        &["csg", "union", "box.oct", "box.oct", "-o", "alias.oct"],
        &["alias.oct", "is the input"],
    );
    // Two outputs, one file.
    fails(
        &d,
        &["render", "box.oct", "--depth-out", "x.png", "-o", "x.png"],
        &["--depth-out x.png", "-o x.png", "same file"],
    );
    fails(
        &d,
        &["render", "box.oct", "--depth-out", "a.raw", "--id-out", "./a.raw"],
        &["same file"],
    );
    assert_eq!(std::fs::read(d.join("box.ron")).unwrap(), scene);
    assert_eq!(std::fs::read(d.join("box.oct")).unwrap(), tree);
    assert!(!d.join("x.png").exists() && !d.join("a.raw").exists());
    assert!(temporaries(&d).is_empty());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn outputs_all_or_nothing() {
    let d = temp_dir("out-atomic");
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    std::fs::write(d.join("old.png"), b"old png").unwrap();
    std::fs::write(d.join("old.raw"), b"old raw").unwrap();
    // The second output cannot be written: the first keeps its old bytes.
    fails(
        &d,
        &["render", "box.ron", "-o", "old.png", "--depth-out", "missing/d.raw"],
        &["missing"],
    );
    assert_eq!(std::fs::read(d.join("old.png")).unwrap(), b"old png");
    // All succeed: all are replaced, no temporaries remain.
    ok(
        &d,
        &[
            "render",
            "box.ron",
            "-o",
            "old.png",
            "--depth-out",
            "old.raw",
            "--id-out",
            "ids.raw",
        ],
    );
    assert!(std::fs::read(d.join("old.png")).unwrap().starts_with(b"\x89PNG"));
    assert_eq!(std::fs::metadata(d.join("old.raw")).unwrap().len(), 64 * 48 * 4);
    assert_eq!(std::fs::metadata(d.join("ids.raw")).unwrap().len(), 64 * 48 * 4);
    assert!(temporaries(&d).is_empty());
    std::fs::remove_dir_all(&d).ok();
}

// --- accepted without a word ----------------------------------------------

#[test]
fn accepted_ignored_flag_combinations_are_errors() {
    let d = temp_dir("flags");
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    fn r<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        [&["render", "box.ron", "-o", "x.png"], extra].concat()
    }
    fails(&d, &r(&["--colour-tolerance", "8"]), &["--colour-tolerance 8", "full"]);
    fails(
        &d,
        &r(&["--colour-tolerance", "8", "--schedule", "full"]),
        &["--colour-tolerance 8", "full"],
    );
    fails(
        &d,
        &r(&["--colour-tolerance", "8", "--schedule", "exact"]),
        &["--colour-tolerance 8", "exact"],
    );
    fails(
        &d,
        &r(&["--colour-tolerance", "8", "--lod", "2"]),
        &["--colour-tolerance 8", "--lod 2"],
    );
    fails(
        &d,
        &r(&["--direct", "--schedule", "area"]),
        &["--direct", "--schedule area"],
    );
    fails(&d, &r(&["--direct", "--lod", "2"]), &["--direct", "--lod 2"]);
    fails(
        &d,
        &r(&["--lod", "2", "--schedule", "linear"]),
        &["--lod 2", "--schedule linear"],
    );
    fails(&d, &r(&["--spacing", "4"]), &["--spacing 4", "full"]);
    assert!(!d.join("x.png").exists());
    // What still works.
    ok(&d, &r(&["--colour-tolerance", "8", "--schedule", "area"]));
    ok(&d, &r(&["--direct"]));
    ok(&d, &r(&["--lod", "2"]));
    ok(&d, &r(&["--schedule", "exact", "--spacing", "4"]));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn accepted_a_trace_direction_too_small_to_trace_is_an_error() {
    // A direction of 1e-320 towards the box was traced as a "miss": its
    // parameter to the root's planes overflowed.
    let d = temp_dir("tiny-dir");
    std::fs::write(d.join("box.ron"), BOX_SCENE).unwrap();
    ok(&d, &["build", "box.ron", "-o", "box.oct"]);
    std::fs::write(d.join("tiny.txt"), "0.5 0.5 -5 0 0 1e-320\n").unwrap();
    fails(
        &d,
        &["trace", "box.oct", "--rays", "tiny.txt"],
        &["tiny.txt:1", "field dx dy dz", "too small"],
    );
    std::fs::write(d.join("tiny.txt"), "8192 8192 -5 0 0 1e-320\n").unwrap();
    fails(
        &d,
        &["trace", "box.oct", "--rays", "tiny.txt", "--integer-frame"],
        &["tiny.txt:1", "too small"],
    );
    // Finite numbers that overflow the tree's frame are not "not finite".
    std::fs::write(d.join("far.txt"), "1e306 0.5 -5 0 0 1\n").unwrap();
    let args = ["trace", "box.oct", "--rays", "far.txt"];
    let o = octree(&d, &args);
    check_fails(
        &o,
        &args,
        &["far.txt:1", "field ox oy oz", "overflows in the tree's integer frame"],
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("not finite"));
    // The same ray with an ordinary (or merely small) direction hits.
    std::fs::write(d.join("small.txt"), "0.5 0.5 -5 0 0 1e-3\n0.5 0.5 -5 0 0 1\n").unwrap();
    let out = ok(&d, &["trace", "box.oct", "--rays", "small.txt"]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert!(lines.iter().all(|l| l.starts_with("hit 4 ")), "{out}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn accepted_scene_box_disjoint_from_the_source_is_an_error() {
    let d = temp_dir("scene-box");
    let scene = BOX_SCENE.replace(
        "depth: 4,",
        "depth: 4,\n    scene_box: Some((min: (5, 5, 5), max: (6, 6, 6))),",
    );
    std::fs::write(d.join("s.ron"), scene).unwrap();
    fails(
        &d,
        &["build", "s.ron", "-o", "s.oct"],
        &["s.ron", "scene_box", "misses the source"],
    );
    assert!(!d.join("s.oct").exists());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn accepted_absurd_pdb_coordinates_are_an_error() {
    let d = temp_dir("pdb");
    let atom = "ATOM      1  N   ALA A   1      11.104   6.134  -6.504  1.00  0.00           N\n";
    std::fs::write(d.join("far.pdb"), atom.replace("  11.104", "   1e30 ")).unwrap();
    std::fs::write(d.join("m.ron"), "Scene(source: Molecule((path: \"far.pdb\")), depth: 4, camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5), fov_y: 40))\n").unwrap();
    fails(
        &d,
        &["build", "m.ron", "-o", "m.oct"],
        &["far.pdb:1", "x coordinate 1e30"],
    );
    std::fs::remove_dir_all(&d).ok();
}

// --- aborts: the memory budget ----------------------------------------------

fn sphere_scene(depth: u8) -> String {
    format!(
        "Scene(\n    source: Sphere((centre: (0, 0, 0), radius: 1)),\n    depth: {depth},\n    camera: (eye: (0, 0, 4), target: (0, 0, 0)),\n)\n"
    )
}

/// MemAvailable of /proc/meminfo, bytes.
fn mem_available() -> Option<u64> {
    let m = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = m
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kib * 1024)
}

#[test]
fn abort_unit_sphere_at_depth_14_is_refused_at_the_start() {
    // The docs allow it; it used to abort after 23 s ("memory allocation
    // failed"). About 80 GiB by the estimate.
    let d = temp_dir("depth14");
    std::fs::write(d.join("s.ron"), sphere_scene(14)).unwrap();
    fails(
        &d,
        &["build", "s.ron", "-o", "s.oct", "--memory-limit", "16G"],
        &[
            "s.ron",
            "depth 14",
            "estimated",
            "memory limit of 16.0 GiB",
            "--memory-limit 16G",
        ],
    );
    // The default limit is the memory available (unless this machine has
    // more than the estimate), and `render` of the scene answers the same.
    if mem_available().is_some_and(|m| m < 64 << 30) {
        fails(
            &d,
            &["build", "s.ron", "-o", "s.oct"],
            &["s.ron", "depth 14", "MemAvailable"],
        );
        fails(
            &d,
            &["render", "s.ron", "-o", "s.png"],
            &["s.ron", "depth 14", "MemAvailable"],
        );
    }
    assert!(!d.join("s.oct").exists() && !d.join("s.png").exists());
    assert!(temporaries(&d).is_empty());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn abort_a_build_over_the_limit_stops_and_writes_nothing() {
    // Depth 7 is below the probe: the running count stops it.
    let d = temp_dir("overlimit");
    std::fs::write(d.join("s.ron"), sphere_scene(7)).unwrap();
    std::fs::write(d.join("s.oct"), b"old").unwrap();
    fails(
        &d,
        &["build", "s.ron", "-o", "s.oct", "--memory-limit", "1M"],
        &["s.ron", "depth 7", "passed the memory limit of 1.0 MiB"],
    );
    assert_eq!(std::fs::read(d.join("s.oct")).unwrap(), b"old");
    assert!(temporaries(&d).is_empty());
    // The same build within a limit, and with none, succeeds alike.
    ok(&d, &["build", "s.ron", "-o", "a.oct", "--memory-limit", "1G"]);
    ok(&d, &["build", "s.ron", "-o", "b.oct", "--memory-limit", "none"]);
    assert_eq!(
        std::fs::read(d.join("a.oct")).unwrap(),
        std::fs::read(d.join("b.oct")).unwrap()
    );
    for bad in ["lots", "0", "8X"] {
        fails(
            &d,
            &["build", "s.ron", "-o", "c.oct", "--memory-limit", bad],
            &["--memory-limit", bad],
        );
    }
    std::fs::remove_dir_all(&d).ok();
}

// --- slow -------------------------------------------------------------------

#[test]
fn slow_absurd_thread_counts_are_refused_at_once() {
    let d = temp_dir("threads");
    std::fs::write(d.join("b.ron"), BOX_SCENE).unwrap();
    for cmd in [
        &["build", "b.ron", "-o", "b.oct"][..],
        &["render", "b.ron", "-o", "b.png"][..],
    ] {
        let args = [cmd, &["--threads", "100000"]].concat();
        let o = octree(&d, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        // A usage error (clap's status 2), naming the flag and the cap.
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--threads") && err.contains("1024"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    ok(&d, &["build", "b.ron", "-o", "b.oct", "--threads", "1024"]);
    std::fs::remove_dir_all(&d).ok();
}

// --- outputs: signals -------------------------------------------------------

#[cfg(unix)]
#[test]
fn outputs_sigint_and_sigterm_remove_the_temporaries() {
    use std::os::unix::process::ExitStatusExt;
    use std::time::{Duration, Instant};
    // A build long enough to be stopped in (seconds); the command has
    // planned its output, `.s.oct.PID.0.tmp`, before it starts building.
    // The real write lasts milliseconds, so the test stands in for the
    // writer: it creates that temporary itself, then sends the signal, as
    // if the process were killed while writing.
    let d = temp_dir("signals");
    std::fs::write(d.join("s.ron"), sphere_scene(10)).unwrap();
    std::fs::write(d.join("s.oct"), b"old").unwrap();
    for (sig, num) in [("INT", 2), ("TERM", 15)] {
        let mut child = Command::new(BIN)
            .args(["build", "s.ron", "-o", "s.oct", "--threads", "1"])
            .current_dir(&d)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let tmp = d.join(format!(".s.oct.{}.0.tmp", child.id()));
        std::fs::write(&tmp, b"partial").unwrap();
        std::thread::sleep(Duration::from_millis(500));
        assert!(child.try_wait().unwrap().is_none(), "the build ended before the signal");
        let k = Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let start = Instant::now();
        let status = child.wait().unwrap();
        assert!(start.elapsed() < Duration::from_secs(10));
        // Ended by the signal itself, as a shell expects.
        assert_eq!(status.signal(), Some(num), "SIG{sig}: {status:?}");
        assert!(!tmp.exists(), "SIG{sig} left {}", tmp.display());
        assert!(temporaries(&d).is_empty(), "{:?}", temporaries(&d));
        assert_eq!(std::fs::read(d.join("s.oct")).unwrap(), b"old");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn accepted_a_source_too_small_for_any_voxel_is_an_error() {
    // A radius of 1e-300 built a tree of 0 leaves and exited 0.
    let d = temp_dir("tiny");
    std::fs::write(
        d.join("t.ron"),
        "Scene(source: Sphere((centre: (0, 0, 0), radius: 1e-300)), depth: 5, camera: (eye: (0, 0, 4), target: (0, 0, 0)))\n",
    )
    .unwrap();
    fails(
        &d,
        &["build", "t.ron", "-o", "t.oct"],
        &["t.ron", "fills no voxel at depth 5"],
    );
    assert!(!d.join("t.oct").exists());
    std::fs::remove_dir_all(&d).ok();
}
