//! Build script of `octree-tables`: writes the generated tables to
//! `$OUT_DIR/tables.rs`, which `src/lib.rs` includes.
//!
//! It only runs [`codegen::generate`]; it never touches the source tree (the
//! committed snapshot is `cargo xtask regen-tables`'s job).

#[path = "codegen/mod.rs"]
mod codegen;

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=codegen");
    println!("cargo:rerun-if-changed=build.rs");
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR for build scripts"));
    let path = out_dir.join("tables.rs");
    let text = codegen::generate();
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
}
