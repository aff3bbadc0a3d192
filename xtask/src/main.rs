//! `cargo xtask`: project automation (table regeneration, scene benchmarks).
//!
//! Nothing depends on this crate; it may use `anyhow` and spawn processes.
//! One module per subcommand; `main` only dispatches.

mod bench;
mod tables;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

const USAGE: &str = "usage: cargo xtask <command>

commands:
  regen-tables [--check]   rewrite crates/octree-tables/snapshot/tables.rs from the
                           table generator; with --check, fail if it is stale instead
  bench-scenes [options]   the paper's Table 1 on this machine: every scene of
                           benches/scenes/rows.json with every schedule, errors
                           against full tracing, memory; writes
                           target/bench-scenes/report.{md,json} (see
                           `cargo xtask bench-scenes --help`)
  surface-error [options]  depth error and silhouettes of the sub-voxel surface
                           channel against each scene's exact surface, with and
                           without it, beside frame time and memory; writes
                           target/surface-error/report.{md,json}";

fn main() -> ExitCode {
    // Errors are printed by hand: one clear message, no backtrace even when
    // RUST_BACKTRACE is set (anyhow would print one from `main`).
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Dispatch on the subcommand.
fn run() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    match args.as_slice() {
        ["regen-tables"] => tables::regen(tables::Mode::Write),
        ["regen-tables", "--check"] => tables::regen(tables::Mode::Check),
        ["bench-scenes", rest @ ..] => bench::run(rest),
        ["surface-error", rest @ ..] => bench::surface::run(rest),
        ["help" | "--help" | "-h"] => {
            println!("{USAGE}");
            Ok(())
        }
        _ => anyhow::bail!("{USAGE}"),
    }
}

/// The workspace root: the parent of this crate's manifest directory, which
/// does not depend on the directory `cargo xtask` was started from.
fn workspace_root() -> PathBuf {
    let manifest_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest_dir
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}
