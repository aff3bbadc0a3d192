//! `cargo xtask regen-tables [--check]`: the committed snapshot of the
//! generated tables, `crates/octree-tables/snapshot/tables.rs`.
//!
//! It runs the very generator `build.rs` runs (the same file, included by
//! path), so the snapshot is the text the build uses. It writes nothing but
//! the snapshot, and with `--check` it writes nothing at all.

#[path = "../../crates/octree-tables/codegen/mod.rs"]
mod codegen;

use anyhow::{Context, bail};

/// What `regen-tables` does with a stale snapshot.
pub enum Mode {
    /// Rewrite it.
    Write,
    /// Fail (for CI).
    Check,
}

/// Path of the snapshot, relative to the workspace root.
const SNAPSHOT: &str = "crates/octree-tables/snapshot/tables.rs";

/// Compare the snapshot with the generator's output; rewrite it or fail.
pub fn regen(mode: Mode) -> anyhow::Result<()> {
    let path = crate::workspace_root().join(SNAPSHOT);
    let fresh = codegen::generate();
    let current = match std::fs::read_to_string(&path) {
        Ok(text) => Some(text),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    if current.as_deref() == Some(fresh.as_str()) {
        println!("{SNAPSHOT} is up to date");
        return Ok(());
    }
    match mode {
        Mode::Check => {
            let why = match &current {
                None => "is missing".to_string(),
                Some(text) => match first_difference(text, &fresh) {
                    Some(line) => format!("is stale (first difference at line {line})"),
                    None => "is stale".to_string(),
                },
            };
            bail!("{SNAPSHOT} {why}: run `cargo xtask regen-tables` and commit the result")
        }
        Mode::Write => {
            std::fs::write(&path, &fresh).with_context(|| format!("cannot write {}", path.display()))?;
            println!("wrote {SNAPSHOT}");
            Ok(())
        }
    }
}

/// The 1-based number of the first line where `a` and `b` differ, if any
/// line does (texts that differ only in a trailing newline give `None`).
fn first_difference(a: &str, b: &str) -> Option<usize> {
    let (mut la, mut lb) = (a.lines(), b.lines());
    let mut n = 1;
    loop {
        match (la.next(), lb.next()) {
            (None, None) => return None,
            (x, y) if x != y => return Some(n),
            _ => n += 1,
        }
    }
}
