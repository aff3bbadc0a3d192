//! `octree trace`: rays from a text file, one output line per ray in the
//! exact format `hit DEPTH X Y Z KIND T` or `miss`.

use std::io::{BufWriter, Write};
use std::path::Path;

use octree_core::Tree;
use octree_trace::{IndexRay, RayError, Stats, WorldRay};

use crate::TraceArgs;
use crate::error::{CliError, stdout_error};

/// Names of the six numbers of a ray line, for messages.
const FIELDS: [&str; 6] = ["ox", "oy", "oz", "dx", "dy", "dz"];

/// One ray line: origin and direction, and the line number (1-based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayLine {
    pub line: usize,
    pub origin: [f64; 3],
    pub dir: [f64; 3],
}

/// Parse a ray file. `#` starts a comment; blank lines are skipped.
pub fn parse_rays(text: &str, file: &str) -> Result<Vec<RayLine>, CliError> {
    let mut rays = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let body = raw.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let toks: Vec<&str> = body.split_whitespace().collect();
        if toks.len() != 6 {
            return Err(CliError(format!(
                "{file}:{line}: expected 6 numbers `ox oy oz dx dy dz`, found {} field(s)",
                toks.len()
            )));
        }
        let mut v = [0.0f64; 6];
        for (k, tok) in toks.iter().enumerate() {
            let x: f64 = tok.parse().map_err(|_| {
                CliError(format!(
                    "{file}:{line}: field {}: `{tok}` is not a decimal number",
                    FIELDS[k]
                ))
            })?;
            if !x.is_finite() {
                return Err(CliError(format!(
                    "{file}:{line}: field {}: `{tok}` is not finite",
                    FIELDS[k]
                )));
            }
            v[k] = x;
        }
        rays.push(RayLine {
            line,
            origin: [v[0], v[1], v[2]],
            dir: [v[3], v[4], v[5]],
        });
    }
    Ok(rays)
}

fn to_index(tree: &Tree, r: &RayLine, integer_frame: bool, file: &str) -> Result<IndexRay, CliError> {
    let res = if integer_frame {
        IndexRay::from_float(r.origin, r.dir)
    } else {
        WorldRay::new(r.origin, r.dir).and_then(|w| w.to_index(tree.frame()))
    };
    res.map_err(|e| {
        let (field, value) = match e {
            RayError::NonFiniteOrigin => ("ox oy oz", r.origin),
            RayError::NonFiniteDirection | RayError::ZeroDirection | RayError::DirectionTooSmall => ("dx dy dz", r.dir),
        };
        // The line's numbers are finite (parse_rays checked them): when the
        // world ray itself is valid, a non-finite or vanished value comes
        // from the tree's frame.
        let framed = e != RayError::DirectionTooSmall && !integer_frame && WorldRay::new(r.origin, r.dir).is_ok();
        if framed {
            CliError(format!(
                "{file}:{}: field {field}: {value:?} {} in the tree's integer frame (world to integer scale {}): \
                 the ray lies too far from, or is too small for, the scene box to trace",
                r.line,
                if e == RayError::ZeroDirection {
                    "vanishes"
                } else {
                    "overflows"
                },
                tree.frame().scale()
            ))
        } else {
            CliError(format!("{file}:{}: field {field}: {e}", r.line))
        }
    })
}

pub fn run(a: &TraceArgs) -> Result<(), CliError> {
    let tree = Tree::load(&a.tree)?;
    let file = a.rays.display().to_string();
    let text = read_text(&a.rays)?;
    let lines = parse_rays(&text, &file)?;
    let rays = lines
        .iter()
        .map(|r| to_index(&tree, r, a.integer_frame, &file))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    for ray in &rays {
        let mut stats = Stats::default();
        let res = match octree_trace::trace(&tree, ray, &mut stats) {
            Some(h) => {
                let [x, y, z] = h.cell.cell();
                writeln!(out, "hit {} {x} {y} {z} {} {}", h.cell.depth(), h.kind.name(), h.t)
            }
            None => writeln!(out, "miss"),
        };
        res.map_err(stdout_error)?;
    }
    out.flush().map_err(stdout_error)
}

fn read_text(p: &Path) -> Result<String, CliError> {
    let bytes = std::fs::read(p).map_err(|e| CliError(format!("{}: cannot read rays: {e}", p.display())))?;
    String::from_utf8(bytes).map_err(|e| CliError(format!("{}: not UTF-8 text: {e}", p.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_comments_blanks_and_reports_fields() {
        let r = parse_rays("# header\n\n1 2 3 4 5 6 # tail\n  -1.5 0 0 1e-3 0 0\n", "r.txt").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].line, 3);
        assert_eq!(r[1].origin, [-1.5, 0.0, 0.0]);
        let e = parse_rays("1 2 3 4 5\n", "r.txt").unwrap_err().0;
        assert!(e.starts_with("r.txt:1:") && e.contains("found 5"), "{e}");
        let e = parse_rays("\n1 2 x 4 5 6\n", "r.txt").unwrap_err().0;
        assert!(e.starts_with("r.txt:2:") && e.contains("field oz"), "{e}");
        let e = parse_rays("1 2 3 nan 5 6\n", "r.txt").unwrap_err().0;
        assert!(e.contains("field dx") && e.contains("not finite"), "{e}");
    }
}
