//! Helpers shared by the `octree` binary's black-box tests (each test
//! file is its own crate and includes this module): a fresh folder per
//! test, running the binary, and the success and clean-failure checks.
#![allow(dead_code)] // every test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_octree");

/// A unit box: with the default 1% margin the scene box is [-0.01, 1.01]^3,
/// so at depth 4 a cell is 1.02 / 16 world units wide.
pub const BOX_SCENE: &str = r#"Scene(
    source: Box((min: (0.0, 0.0, 0.0), max: (1.0, 1.0, 1.0), colour: (10, 200, 30))),
    depth: 4,
    camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5), fov_y: 40),
    image: (width: 64, height: 48),
)
"#;

/// A fresh, empty folder `PREFIX-NAME-PID` under Cargo's test scratch space.
pub fn temp_dir(prefix: &str, name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{prefix}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `octree ARGS` in `dir`.
pub fn octree(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(dir).output().unwrap()
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Run and expect success; the standard output.
pub fn ok(dir: &Path, args: &[&str]) -> String {
    let o = octree(dir, args);
    assert!(o.status.success(), "octree {args:?} failed: {}", stderr(&o));
    stdout(&o)
}

/// Expect a clean failure: status 1, one line on stderr naming every
/// needle, no panic.
pub fn check_fails(o: &Output, args: &[&str], needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "octree {args:?}: status {:?}, stderr {err}",
        o.status
    );
    assert!(!err.contains("panicked"), "octree {args:?} panicked: {err}");
    assert_eq!(err.lines().count(), 1, "one message expected: {err}");
    for n in needles {
        assert!(err.contains(n), "octree {args:?}: stderr lacks {n:?}: {err}");
    }
}

/// Run and expect a clean failure (see [`check_fails`]).
pub fn fails(dir: &Path, args: &[&str], needles: &[&str]) {
    check_fails(&octree(dir, args), args, needles);
}
