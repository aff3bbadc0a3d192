//! `octree partition`, `render --distributed` and `render --orbit` end to
//! end. Every build: one process (the composite of all parts on one rank
//! equals the plain render; bad input is one message and no output). With
//! the `mpi` feature (`.ci/run` runs `cargo test -p octree-cli --features
//! mpi --test dist`): the same under `mpirun --oversubscribe -n 1, 2, 3, 4`,
//! bit for bit, and a failing rank stops the run naming itself.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_octree");

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("dist-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(dir: &Path, program: &str, args: &[&str]) -> Output {
    Command::new(program).args(args).current_dir(dir).output().unwrap()
}

fn octree(dir: &Path, args: &[&str]) -> Output {
    run(dir, BIN, args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: Output, what: &str) -> String {
    assert!(o.status.success(), "{what} failed: {}", stderr(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn scene() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/scenes/default.ron")
        .display()
        .to_string()
}

/// The default scene built at depth 8, partitioned into `parts`, and the
/// plain render of the tree with its depth and ids, at 200 x 150.
fn setup(name: &str, parts: &[u32]) -> PathBuf {
    let dir = temp_dir(name);
    ok(octree(&dir, &["build", &scene(), "-o", "t.oct"]), "build");
    for p in parts {
        let ps = p.to_string();
        ok(
            octree(&dir, &["partition", "t.oct", "-o", &format!("p{p}"), "--parts", &ps]),
            "partition",
        );
    }
    ok(
        octree(
            &dir,
            &[
                "render",
                "t.oct",
                "-o",
                "whole.png",
                "--depth-out",
                "whole.depth",
                "--id-out",
                "whole.ids",
                "--width",
                "200",
                "--height",
                "150",
            ],
        ),
        "render",
    );
    dir
}

fn same(dir: &Path, a: &str, b: &str) -> bool {
    std::fs::read(dir.join(a)).unwrap() == std::fs::read(dir.join(b)).unwrap()
}

fn dist_args<'a>(folder: &'a str, tag: &'a str, extra: &[&'a str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "render",
        folder,
        "--distributed",
        "-o",
        &format!("{tag}.png"),
        "--depth-out",
        &format!("{tag}.depth"),
        "--id-out",
        &format!("{tag}.ids"),
        "--width",
        "200",
        "--height",
        "150",
        "--threads",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn assert_whole(dir: &Path, tag: &str) {
    for ext in ["png", "depth", "ids"] {
        assert!(
            same(dir, &format!("{tag}.{ext}"), &format!("whole.{ext}")),
            "{tag}.{ext} differs from the single-process render"
        );
    }
}

#[test]
fn one_process_composite_equals_the_plain_render() {
    let dir = setup("solo", &[1, 3]);
    for (folder, schedule) in [("p1", "full"), ("p3", "full"), ("p3", "exact")] {
        let tag = format!("{folder}-{schedule}");
        let args = dist_args(folder, &tag, &["--schedule", schedule]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = ok(octree(&dir, &args), "render --distributed");
        assert!(out.contains("on 1 rank(s)"), "{out}");
        assert_whole(&dir, &tag);
    }
    // --json carries each rank's figures.
    let args = dist_args("p3", "j", &["--json"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = ok(octree(&dir, &args), "--json");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["parts"], 3);
    assert_eq!(v["per_rank"][0]["parts"], serde_json::json!([0, 1, 2]));
}

#[test]
fn a_tall_image_and_camera_flags_frame_the_composite_as_one_process() {
    // A portrait image is framed at its own size (the eye farther back than
    // at 4:3), and camera flags move the view: both as `render TREE.oct`.
    let dir = setup("tall", &[2]);
    for extra in [&[][..], &["--eye", "3,2.5,4", "--fov", "30"][..]] {
        let size = ["--width", "120", "--height", "200"];
        let plain: Vec<&str> = ["render", "t.oct", "-o", "one.png", "--id-out", "one.ids"]
            .iter()
            .chain(&size)
            .chain(extra)
            .copied()
            .collect();
        ok(octree(&dir, &plain), "render");
        let dist: Vec<&str> = ["render", "p2", "--distributed", "-o", "two.png", "--id-out", "two.ids"]
            .iter()
            .chain(&size)
            .chain(extra)
            .copied()
            .collect();
        ok(octree(&dir, &dist), "render --distributed");
        assert!(same(&dir, "one.png", "two.png"), "{extra:?}: image differs");
        assert!(same(&dir, "one.ids", "two.ids"), "{extra:?}: hit leaves differ");
    }
}

/// A clean failure: status 1, one line, every needle, no panic.
fn fails(dir: &Path, args: &[&str], needles: &[&str]) {
    let o = octree(dir, args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks {n:?}: {err}");
    }
}

#[test]
fn bad_input_is_one_message_and_no_output() {
    let dir = setup("bad", &[2]);
    fails(
        &dir,
        &["partition", &scene(), "-o", "x"],
        &["default.ron", "takes an .oct"],
    );
    fails(&dir, &["partition", "t.oct", "-o", "y", "--parts", "0"], &["--parts 0"]);
    fails(
        &dir,
        &["partition", "t.oct", "-o", "whole.png"],
        &["whole.png", "not a folder"],
    );
    fails(
        &dir,
        &["render", "nowhere", "--distributed"],
        &["nowhere/partition.json", "octree partition"],
    );
    fails(
        &dir,
        &["render", "p2", "--distributed", "--schedule", "area"],
        &["--schedule area", "full or exact"],
    );
    fails(&dir, &["render", "p2", "--distributed", "--verify"], &["--verify"]);
    fails(&dir, &["render", "p2", "--distributed", "--orbit", "2"], &["--orbit"]);
    // A part cut short: named, and nothing written.
    std::fs::create_dir_all(dir.join("cut")).unwrap();
    for e in std::fs::read_dir(dir.join("p2")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dir.join("cut").join(e.file_name())).unwrap();
    }
    let part = dir.join("cut/part-0001.oct");
    let bytes = std::fs::read(&part).unwrap();
    std::fs::write(&part, &bytes[..bytes.len() - 7]).unwrap();
    fails(
        &dir,
        &["render", "cut", "--distributed", "-o", "cut.png"],
        &["rank 0 of 1", "part-0001.oct", "tree_bytes"],
    );
    assert!(!dir.join("cut.png").exists());
    // A manifest field of the wrong type.
    let m = dir.join("cut/partition.json");
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, text.replace("\"split_depth\": ", "\"split_depth\": -")).unwrap();
    fails(
        &dir,
        &["render", "cut", "--distributed"],
        &["partition.json", "split_depth"],
    );
}

#[cfg(feature = "mpi")]
mod mpi {
    use super::*;

    /// `mpirun --oversubscribe -n N octree ARGS` (as root when we are),
    /// with a session directory of its own for Open MPI: the tests run in
    /// parallel, and two `mpirun`s creating and removing the shared
    /// `/tmp/ompi.HOST.UID` at once made one of them fail (seen once in
    /// `.ci/run`: "mkdir ... /tmp/ompi.vm.0: File exists"). Kept short and
    /// in the system's temporary folder: Open MPI puts sockets in it, whose
    /// paths are limited to about 100 bytes.
    fn mpirun(dir: &Path, n: usize, args: &[&str]) -> Output {
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let mut full: Vec<String> = vec!["--oversubscribe".into(), "-n".into(), n.to_string()];
        full.push("--allow-run-as-root".into());
        full.push(BIN.into());
        full.extend(args.iter().map(|s| s.to_string()));
        let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let session = std::env::temp_dir().join(format!("om{}-{k}", std::process::id()));
        std::fs::create_dir_all(&session).unwrap();
        let out = Command::new("mpirun")
            .args(&full)
            .current_dir(dir)
            .env("OMPI_MCA_orte_tmpdir_base", &session)
            .output()
            .unwrap();
        let _ = std::fs::remove_dir_all(&session);
        out
    }

    #[test]
    fn composite_equals_the_plain_render_on_1_to_4_ranks() {
        let dir = setup("mpi", &[3, 4]);
        for folder in ["p3", "p4"] {
            for n in 1..=4 {
                let tag = format!("{folder}-n{n}");
                let args = dist_args(folder, &tag, &["--stats"]);
                let args: Vec<&str> = args.iter().map(String::as_str).collect();
                let out = ok(mpirun(&dir, n, &args), &format!("mpirun -n {n} {folder}"));
                assert!(out.contains(&format!("on {n} rank(s)")), "{out}");
                // One line per rank in the --stats table, printed by rank 0 only.
                assert_eq!(out.lines().count(), 2 + n, "{out}");
                assert_whole(&dir, &tag);
            }
        }
    }

    #[test]
    fn orbit_frames_spread_over_ranks_equal_one_process() {
        let dir = setup("mpi-orbit", &[]);
        let base = [
            "render",
            "t.oct",
            "--orbit",
            "5",
            "--width",
            "120",
            "--height",
            "90",
            "--threads",
            "1",
        ];
        ok(octree(&dir, &[&base[..], &["-o", "solo.png"]].concat()), "orbit alone");
        for n in [2, 3, 4] {
            let name = format!("n{n}.png");
            let out = ok(mpirun(&dir, n, &[&base[..], &["-o", &name]].concat()), "orbit on ranks");
            assert_eq!(out.lines().count(), 1, "one summary line from rank 0: {out}");
            for i in 0..5 {
                assert!(
                    same(&dir, &format!("n{n}-{i:03}.png"), &format!("solo-{i:03}.png")),
                    "frame {i} on {n} ranks"
                );
            }
        }
    }

    #[test]
    fn a_rank_that_cannot_load_its_part_ends_the_run() {
        let dir = setup("mpi-bad", &[4]);
        let part = dir.join("p4/part-0002.oct");
        let bytes = std::fs::read(&part).unwrap();
        std::fs::write(&part, &bytes[..100]).unwrap();
        for n in [2, 4] {
            let o = mpirun(&dir, n, &["render", "p4", "--distributed", "-o", "bad.png"]);
            let err = stderr(&o);
            assert!(!o.status.success(), "{err}");
            assert!(!err.contains("panicked"), "{err}");
            let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("octree: error:")).collect();
            let rank = if n == 2 { 1 } else { 2 };
            assert_eq!(lines.len(), 1, "{err}");
            assert!(
                lines[0].contains(&format!("rank {rank} of {n}")) && lines[0].contains("part-0002.oct"),
                "{err}"
            );
            assert!(!dir.join("bad.png").exists(), "no partial output");
        }
    }
}
