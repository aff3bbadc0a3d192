//! The project explains itself: no doc or comment sends a reader to a file
//! a clone lacks. Every Markdown page, and every comment of the sources,
//! scripts and manifests, is read; a path it names (a token with a `/` or a
//! Markdown file name, ending in a source or document extension, braces
//! `{a,b}` expanded and a `:line` suffix dropped) must be a file of the
//! repository, matched by its path or by the end of one (so a crate's
//! docs may write `integer/walk.rs`); and nothing may point into a folder
//! beside the clone (`docs/ARCHITECTURE.md`, "The repository explains
//! itself", says why and which). Placeholders in capitals
//! (`OUT/peers.md`, `fixtures/scenes/NAME.ron`), C includes and the outputs
//! a benchmark writes are not paths of the repository and are passed over.
//! (In the spirit of rust-analyzer's `tidy.rs`.)

use std::path::{Path, PathBuf};

/// Extensions of the files a doc or comment can send a reader to.
const EXTENSIONS: [&str; 11] = ["rs", "md", "toml", "ron", "py", "sh", "cpp", "h", "wgsl", "yml", "txt"];

/// Names that stand for a folder or a file the reader picks (`OUT/peers.md`,
/// `fixtures/scenes/NAME.ron`).
const PLACEHOLDERS: [&str; 7] = ["OUT", "SRC", "OUT_DIR", "NAME", "SCENE", "TREE", "FILE"];

/// Files a benchmark or a command writes (named in docs as outputs).
const OUTPUTS: [&str; 3] = ["report.md", "peers.md", "spheres.md"];

/// Documents of the workplace that a clone lacks, as the code once cited
/// them by name and section (`HARD-CASES 2.8`, `DESIGN 6`): such a citation
/// needs `docs/<NAME>.md` in the repository.
const NAMED_DOCS: [&str; 4] = ["HARD-CASES", "DESIGN", "STYLE", "SUMMARY"];

/// The folder beside the clone that the project grew up next to, put
/// together here so that this file does not name it either.
const OUTSIDE: &str = concat!("..", "/", "sha", "red");

/// This file, whose examples name paths that do not exist.
const SELF: &str = "xtask/tests/tidy.rs";

/// Folders never read: build outputs and caches.
const SKIP_DIRS: [&str; 4] = ["target", ".git", "__pycache__", "artifacts"];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lies in the root")
        .to_path_buf()
}

/// Every file under `dir`, as paths relative to `root` with `/` separators.
fn files(root: &Path, dir: &Path, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if p.is_dir() {
            if !SKIP_DIRS.contains(&name.as_str()) {
                files(root, &p, out);
            }
        } else if let Ok(rel) = p.strip_prefix(root) {
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
}

/// The lines of `file` that are prose: all of a Markdown page, the comment
/// lines of everything else (`//` in Rust, C++ and WGSL; `#` in scripts and
/// manifests). `None` for files that are neither.
fn prose(file: &str, text: &str) -> Option<Vec<(usize, String)>> {
    let ext = file.rsplit('.').next().unwrap_or("");
    let name = file.rsplit('/').next().unwrap_or(file);
    let marker = match ext {
        "md" => "",
        "rs" | "cpp" | "h" | "wgsl" => "//",
        "py" | "sh" | "toml" | "yml" => "#",
        _ if name == "run" => "#",
        _ => return None,
    };
    Some(
        text.lines()
            .enumerate()
            .filter(|(_, l)| {
                let t = l.trim_start();
                t.starts_with(marker) && !t.starts_with("#include") && !t.starts_with("#!")
            })
            .map(|(i, l)| (i + 1, l.to_string()))
            .collect(),
    )
}

/// The path-like tokens of `line`: runs of path characters ending in
/// `.<extension>` (then an optional `:line` or `:from-to`), with a `/` or a
/// Markdown name.
fn tokens(line: &str) -> Vec<String> {
    let is_path_char = |c: char| c.is_ascii_alphanumeric() || "_.{},/-".contains(c);
    let mut out = Vec::new();
    for raw in line.split(|c: char| !is_path_char(c) && c != ':' && c != ' ') {
        // `a.rs:12-20` -> `a.rs`; a colon elsewhere splits.
        for part in raw.split([':', ' ']) {
            let t = part.trim_matches(|c: char| c == '.' || c == ',' || c == '-' || c == '{' || c == '}');
            let Some((_, ext)) = t.rsplit_once('.') else { continue };
            if !EXTENSIONS.contains(&ext) || (!t.contains('/') && ext != "md") {
                continue;
            }
            // Braces left unbalanced by the trimming mean a list, not a path.
            if t.matches('{').count() != t.matches('}').count() {
                continue;
            }
            out.push(t.to_string());
        }
    }
    out
}

/// The workplace documents `line` cites by name and section or as a
/// Markdown file (`HARD-CASES 23`, `DESIGN.md`), as `docs/<NAME>.md`.
fn named_docs(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    for name in NAMED_DOCS {
        let mut rest = line;
        while let Some(i) = rest.find(name) {
            let before = rest[..i].chars().next_back();
            let after = &rest[i + name.len()..];
            let word_start = before.is_none_or(|c| !c.is_ascii_alphanumeric() && c != '-' && c != '_' && c != '/');
            let cited = after.starts_with(".md")
                || after
                    .strip_prefix(' ')
                    .is_some_and(|a| a.starts_with(|c: char| c.is_ascii_digit()));
            if word_start && cited {
                out.push(format!("docs/{name}.md"));
            }
            rest = after;
        }
    }
    out
}

/// `a/{b,c}.rs` -> `a/b.rs`, `a/c.rs`.
fn expand(p: &str) -> Vec<String> {
    let (Some(i), Some(j)) = (p.find('{'), p.find('}')) else {
        return vec![p.to_string()];
    };
    if j < i {
        return vec![p.to_string()];
    }
    p[i + 1..j]
        .split(',')
        .flat_map(|alt| expand(&format!("{}{}{}", &p[..i], alt, &p[j + 1..])))
        .collect()
}

/// Whether the token is a placeholder or an output rather than a path: a
/// folder or file name of [`PLACEHOLDERS`], an absolute path, a build output.
fn passed_over(p: &str) -> bool {
    let first = p.split('/').next().unwrap_or("");
    let stem = p.rsplit('/').next().unwrap_or(p).split('.').next().unwrap_or("");
    p.starts_with('/')
        || p.starts_with("target/")
        || (p.contains('/') && (PLACEHOLDERS.contains(&first) || PLACEHOLDERS.contains(&stem)))
        || OUTPUTS.contains(&p)
}

#[test]
fn docs_and_comments_name_only_files_of_the_repository() {
    let root = root();
    let mut all = Vec::new();
    files(&root, &root, &mut all);
    assert!(all.iter().any(|f| f == "README.md"), "the walk found the repository");
    let exists = |p: &str| {
        let p = p.strip_prefix("./").unwrap_or(p);
        all.iter().any(|f| f == p || f.ends_with(&format!("/{p}"))) || root.join(p).is_dir()
    };
    let mut bad = Vec::new();
    let mut checked = 0;
    for file in all.iter().filter(|f| f.as_str() != SELF) {
        let Ok(text) = std::fs::read_to_string(root.join(file)) else {
            continue;
        };
        let Some(lines) = prose(file, &text) else { continue };
        for (n, line) in lines {
            if line.contains(OUTSIDE) {
                bad.push(format!(
                    "{file}:{n}: points into the folder beside the clone, which a clone lacks"
                ));
            }
            for d in named_docs(&line) {
                checked += 1;
                if !all.contains(&d) {
                    bad.push(format!("{file}:{n}: cites `{d}`, which the repository lacks"));
                }
            }
            for t in tokens(&line) {
                for p in expand(&t) {
                    if passed_over(&p) {
                        continue;
                    }
                    checked += 1;
                    if !exists(&p) {
                        bad.push(format!("{file}:{n}: names `{p}`, no such file in the repository"));
                    }
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} paths checked: the scan is broken");
    assert!(
        bad.is_empty(),
        "{} references to missing files:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn the_scan_finds_what_it_should() {
    assert_eq!(
        tokens("see `integer/{walk,packet}.rs` and crates/a/src/b.rs:12-20, DESIGN.md."),
        ["integer/{walk,packet}.rs", "crates/a/src/b.rs", "DESIGN.md"]
    );
    assert_eq!(
        expand("integer/{walk,packet}.rs"),
        ["integer/walk.rs", "integer/packet.rs"]
    );
    assert!(tokens("x/E and 1/N, a.png, scene.ron").is_empty());
    assert_eq!(
        named_docs("(HARD-CASES 2.8, DESIGN 6) and STYLE.md"),
        ["docs/HARD-CASES.md", "docs/DESIGN.md", "docs/STYLE.md"]
    );
    assert!(named_docs("DESIGNS 6, MY-DESIGN 2, the DESIGN").is_empty());
    assert!(passed_over("OUT/peers.md") && passed_over("fixtures/scenes/NAME.ron") && !passed_over("docs/A.md"));
    assert!(!passed_over("docs/ARCHITECTURE.md") && !passed_over("README.md"));
    let p = prose("a.rs", "let x = 1; // not prose\n    //! prose a/b.rs\n").unwrap();
    assert_eq!(p, [(2, "    //! prose a/b.rs".to_string())]);
}
