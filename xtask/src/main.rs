//! `cargo xtask`: project automation (table regeneration, scene benchmarks).
//!
//! Nothing depends on this crate; it may use `anyhow` and spawn processes.

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        _ => anyhow::bail!("usage: cargo xtask <regen-tables [--check] | bench-scenes>"),
    }
}
