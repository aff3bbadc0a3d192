//! Molecules from PDB files: `ATOM` and `HETATM` records as van der Waals
//! spheres (Bondi 1964 radii) with CPK colours (RasMol's table).
//!
//! Columns follow the PDB format (1-based, inclusive): atom name 13-16,
//! alternate location 17, residue 18-20, chain 22, x 31-38, y 39-46, z 47-54,
//! element 77-78. Files without an element column (old entries) fall back to
//! the atom name: a name whose first character is a digit or blank names a
//! one-letter element in its second column (" CA " is carbon), otherwise the
//! first two characters are the element ("FE  ") unless the name is a
//! four-character hydrogen name ("HG21"). Only the first `MODEL` is read and
//! only the first alternate location (blank or `A`) of each atom.
//!
//! Not here: bonds, residues, secondary structure; the sphere union and its
//! hierarchy live in `spheres`.

use std::path::Path;

use octree_core::{Aabb, Class, Solid, Surface};

use crate::error::{Error, ErrorKind, read_maybe_gz};
use crate::spheres::{Ball, SphereSet};

/// One atom of a [`Molecule`].
#[derive(Clone, Debug, PartialEq)]
pub struct Atom {
    /// Atom name, columns 13-16, trimmed.
    pub name: String,
    /// Element symbol, upper case (`"C"`, `"FE"`).
    pub element: String,
    /// Centre, angstroms.
    pub centre: [f64; 3],
    /// Chain identifier, column 22.
    pub chain: char,
    /// Whether the record was `HETATM`.
    pub hetero: bool,
}

/// A molecule: its atoms and the union of their van der Waals spheres.
///
/// Invariant: at least one atom; `spheres.balls()[i]` is atom `i`.
#[derive(Clone, Debug)]
pub struct Molecule {
    atoms: Vec<Atom>,
    spheres: SphereSet,
}

/// Read a PDB file (plain or gzipped, detected by its magic bytes).
///
/// # Errors
/// `ErrorKind::Io` if it cannot be read, `ErrorKind::Line` for a record with
/// malformed coordinates (with its line number), `ErrorKind::Empty` for a
/// file with no `ATOM`/`HETATM` record; each names the file.
pub fn read_pdb(path: impl AsRef<Path>) -> Result<Molecule, Error> {
    let path = path.as_ref();
    let bytes = read_maybe_gz(path)?;
    parse_pdb(&String::from_utf8_lossy(&bytes), &path.display().to_string())
}

/// The largest coordinate magnitude an `%8.3f` column holds (in Angstrom).
const MAX_COORDINATE: f64 = 9999.999;

/// Parse PDB text; `source_name` names it in errors.
///
/// # Errors
/// As [`read_pdb`].
pub fn parse_pdb(text: &str, source_name: &str) -> Result<Molecule, Error> {
    let mut atoms = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        // PDB is ASCII text: control bytes or bytes that were not UTF-8
        // (read as U+FFFD) mean a binary or damaged file, not records to skip.
        if line
            .chars()
            .any(|c| c == '\u{FFFD}' || (c.is_control() && c != '\t' && c != '\r'))
        {
            return Err(Error::new(
                source_name,
                ErrorKind::Line {
                    line: line_no,
                    reason: "binary bytes: not PDB text".into(),
                },
            ));
        }
        if line.starts_with("ENDMDL") {
            break;
        }
        let hetero = line.starts_with("HETATM");
        if !(hetero || line.starts_with("ATOM  ") || line == "ATOM") {
            continue;
        }
        let bad = |reason: String| Error::new(source_name, ErrorKind::Line { line: line_no, reason });
        let col = |a: usize, b: usize| line.get(a - 1..b.min(line.len())).unwrap_or("");
        if line.len() < 54 {
            return Err(bad(format!(
                "{} record is {} characters long; coordinates need columns 31-54",
                col(1, 6).trim(),
                line.len()
            )));
        }
        let alt = col(17, 17);
        if !(alt.is_empty() || alt == " " || alt == "A") {
            continue;
        }
        let mut centre = [0.0; 3];
        for (a, (lo, hi)) in [(31, 38), (39, 46), (47, 54)].into_iter().enumerate() {
            let field = col(lo, hi);
            centre[a] = match field.trim().parse::<f64>() {
                // Columns of `%8.3f`: no PDB writer gives more than 9999.999
                // in magnitude, so 1e30 is damage, not a coordinate.
                Ok(v) if v.is_finite() && v.abs() > MAX_COORDINATE => {
                    return Err(bad(format!(
                        "{} coordinate {} in columns {lo}-{hi} is beyond the +-{MAX_COORDINATE} a PDB record can hold",
                        ["x", "y", "z"][a],
                        field.trim()
                    )));
                }
                Ok(v) if v.is_finite() => v,
                _ => {
                    return Err(bad(format!(
                        "bad {} coordinate {field:?} in columns {lo}-{hi}",
                        ["x", "y", "z"][a]
                    )));
                }
            };
        }
        let name = col(13, 16);
        let element = element_of(col(77, 78), name);
        if element.is_empty() {
            return Err(bad(format!(
                "no element in columns 77-78 and none in atom name {name:?}"
            )));
        }
        atoms.push(Atom {
            name: name.trim().to_string(),
            element,
            centre,
            chain: col(22, 22).chars().next().unwrap_or(' '),
            hetero,
        });
    }
    if atoms.is_empty() {
        return Err(Error::new(
            source_name,
            ErrorKind::Empty("no ATOM or HETATM records".into()),
        ));
    }
    Molecule::from_atoms(atoms).map_err(|e| Error::new(source_name, ErrorKind::Options(e.to_string())))
}

/// The element from columns 77-78, or else from the atom name.
fn element_of(element_col: &str, name: &str) -> String {
    let e = element_col.trim();
    if !e.is_empty() && e.chars().all(|c| c.is_ascii_alphabetic()) {
        return e.to_ascii_uppercase();
    }
    let chars: Vec<char> = name.chars().collect();
    if chars.is_empty() {
        return String::new();
    }
    let first = chars[0];
    if first.is_ascii_digit() || first == ' ' {
        return chars
            .get(1)
            .filter(|c| c.is_ascii_alphabetic())
            .map(|c| c.to_ascii_uppercase().to_string())
            .unwrap_or_default();
    }
    if first == 'H' && chars.len() == 4 {
        return "H".into();
    }
    let two: String = chars.iter().take(2).filter(|c| c.is_ascii_alphabetic()).collect();
    let two = two.to_ascii_uppercase();
    if KNOWN_TWO_LETTER.contains(&two.as_str()) {
        two
    } else {
        first.to_ascii_uppercase().to_string()
    }
}

/// Two-letter elements recognised in atom names of files without an element
/// column.
const KNOWN_TWO_LETTER: &[&str] = &[
    "FE", "ZN", "MG", "MN", "CA", "CL", "BR", "NA", "CU", "NI", "CO", "SE", "CD", "HG", "LI",
];

/// Van der Waals radius in angstroms: Bondi (1964) where he gives one, 1.80
/// otherwise (and for iron, calcium and cobalt, which he does not list).
pub fn vdw_radius(element: &str) -> f64 {
    match element {
        "H" => 1.20,
        "HE" => 1.40,
        "C" => 1.70,
        "N" => 1.55,
        "O" => 1.52,
        "F" => 1.47,
        "NE" => 1.54,
        "NA" => 2.27,
        "MG" => 1.73,
        "SI" => 2.10,
        "P" => 1.80,
        "S" => 1.80,
        "CL" => 1.75,
        "AR" => 1.88,
        "K" => 2.75,
        "NI" => 1.63,
        "CU" => 1.40,
        "ZN" => 1.39,
        "GA" => 1.87,
        "AS" => 1.85,
        "SE" => 1.90,
        "BR" => 1.85,
        "KR" => 2.02,
        "PD" => 1.63,
        "AG" => 1.72,
        "CD" => 1.58,
        "IN" => 1.93,
        "SN" => 2.17,
        "TE" => 2.06,
        "I" => 1.98,
        "XE" => 2.16,
        "PT" => 1.75,
        "AU" => 1.66,
        "HG" => 1.55,
        "TL" => 1.96,
        "PB" => 2.02,
        "U" => 1.86,
        _ => 1.80,
    }
}

/// CPK colour (RasMol's table); unknown elements are deep pink.
pub fn cpk_colour(element: &str) -> [u8; 3] {
    match element {
        "H" => [255, 255, 255],
        "C" => [200, 200, 200],
        "N" => [143, 143, 255],
        "O" => [240, 0, 0],
        "S" => [255, 200, 50],
        "P" => [255, 165, 0],
        "CL" => [0, 255, 0],
        "BR" | "ZN" | "CU" | "NI" => [165, 42, 42],
        "NA" => [0, 0, 255],
        "FE" | "CA" | "MN" | "AL" | "TI" | "CR" | "AG" => [128, 128, 144],
        "MG" => [34, 139, 34],
        "HE" => [255, 192, 203],
        "F" | "SI" | "AU" => [218, 165, 32],
        "I" => [160, 32, 240],
        "LI" => [178, 34, 34],
        "B" => [0, 255, 0],
        _ => [255, 20, 147],
    }
}

impl Molecule {
    /// A molecule from atoms, with radii and colours by element.
    ///
    /// # Errors
    /// As [`SphereSet::new`] (no atoms, non-finite centre).
    pub fn from_atoms(atoms: Vec<Atom>) -> Result<Molecule, Error> {
        let balls = atoms
            .iter()
            .map(|a| Ball {
                centre: a.centre,
                radius: vdw_radius(&a.element),
                colour: cpk_colour(&a.element),
            })
            .collect();
        Ok(Molecule {
            spheres: SphereSet::new(balls)?,
            atoms,
        })
    }

    /// The atoms, in file order.
    pub fn atoms(&self) -> &[Atom] {
        &self.atoms
    }

    /// The spheres (atom `i` is ball `i`).
    pub fn spheres(&self) -> &SphereSet {
        &self.spheres
    }
}

impl Solid for Molecule {
    fn bounds(&self) -> Aabb {
        self.spheres.bounds()
    }

    fn classify(&self, b: &Aabb) -> Class {
        self.spheres.classify(b)
    }

    fn surface(&self, b: &Aabb) -> Surface {
        self.spheres.surface(b)
    }

    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        self.spheres.surface_points(b, lines, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "\
HEADER    TEST
ATOM      1  N   ALA A   1      11.104   6.134  -6.504  1.00  0.00           N
ATOM      2  CA  ALA A   1      11.639   6.071  -5.147  1.00  0.00           C
ATOM      3  CA BALA A   1      11.700   6.000  -5.100  0.50  0.00           C
HETATM    4 FE   HEM A   2      12.000   7.000  -4.000  1.00  0.00
HETATM    5  O   HOH A   3      13.500   6.000  -5.000  1.00  0.00
END
";

    #[test]
    fn parses_columns_elements_and_altlocs() {
        let m = parse_pdb(SMALL, "small.pdb").unwrap();
        let a = m.atoms();
        assert_eq!(a.len(), 4, "the B alternate location is skipped");
        assert_eq!(a[0].element, "N");
        assert_eq!(a[1].centre, [11.639, 6.071, -5.147]);
        assert_eq!(a[2].element, "FE", "from the name when there is no element column");
        assert!(a[2].hetero);
        assert_eq!(a[3].element, "O");
        assert_eq!(m.spheres().balls()[3].radius, 1.52);
    }

    #[test]
    fn old_names_give_elements() {
        assert_eq!(element_of("", " CA "), "C");
        assert_eq!(element_of("", "CA  "), "CA");
        assert_eq!(element_of("", "HG21"), "H");
        assert_eq!(element_of("", "1HB "), "H");
        assert_eq!(element_of(" S", " SG "), "S");
    }

    #[test]
    fn no_atoms_is_an_error_naming_the_file() {
        let e = parse_pdb("HEADER nothing\nEND\n", "empty.pdb").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Empty(_)));
        assert!(e.to_string().contains("empty.pdb"), "{e}");
    }

    #[test]
    fn accepted_absurd_coordinates_and_binary_lines_are_errors() {
        let good = "ATOM      1  N   ALA A   1      11.104   6.134  -6.504  1.00  0.00           N\n";
        assert!(parse_pdb(good, "m.pdb").is_ok());
        let far = good.replace("  11.104", "   1e30 ");
        let e = parse_pdb(&far, "m.pdb").unwrap_err();
        assert!(e.to_string().starts_with("m.pdb:1: x coordinate 1e30"), "{e}");
        let far = good.replace("  -6.504", "-10000.0");
        let e = parse_pdb(&far, "m.pdb").unwrap_err();
        assert!(e.to_string().contains("z coordinate -10000.0"), "{e}");
        let edge = good.replace("  11.104", "9999.999");
        assert!(parse_pdb(&edge, "m.pdb").is_ok());
        let binary = format!("{good}\u{0}\u{1}\u{7f}garbage\n{good}");
        let e = parse_pdb(&binary, "m.pdb").unwrap_err();
        assert!(e.to_string().starts_with("m.pdb:2: binary bytes"), "{e}");
        let lossy = String::from_utf8_lossy(&[b'R', b'E', 0xff, 0xfe, b'\n']).into_owned();
        let e = parse_pdb(&format!("{good}{lossy}"), "m.pdb").unwrap_err();
        assert!(e.to_string().starts_with("m.pdb:2: binary bytes"), "{e}");
    }

    #[test]
    fn bad_coordinates_name_the_line() {
        let text = SMALL.replace("  6.071", "  6.0x1");
        let e = parse_pdb(&text, "bad.pdb").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Line { line: 3, .. }), "{e}");
        let msg = e.to_string();
        assert!(msg.starts_with("bad.pdb:3:") && msg.contains("y coordinate"), "{msg}");
        let short = "ATOM      1  N   ALA A   1      11.104   6.134\n";
        let e = parse_pdb(short, "short.pdb").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Line { line: 1, .. }), "{e}");
    }

    #[test]
    fn molecule_classify_is_conservative() {
        let m = parse_pdb(SMALL, "small.pdb").unwrap();
        let inside = |p: [f64; 3]| {
            m.spheres()
                .balls()
                .iter()
                .any(|b| (0..3).map(|a| (p[a] - b.centre[a]).powi(2)).sum::<f64>() < b.radius * b.radius)
        };
        crate::testing::check_conservative(&m, inside, 5, 3);
    }
}
