//! The paper's Table 1 (Athlon-1800, 1600x1200, one processor), as
//! `docs/PAPER.md` gives it: seconds per frame for full tracing, linear,
//! area, area + colour and the direct renderer, keyed by our row names.
//! Microseconds per ray are seconds over the paper's effective rays (the
//! paper's own per-ray figures are exactly that, to rounding).

/// One row of the paper's table.
pub struct PaperRow {
    pub row: &'static str,
    /// The depth as printed (`"7"`, `"10,12"`).
    pub depth: &'static str,
    pub boundary_voxels: u64,
    pub effective_rays: u64,
    /// full, linear, area, area+colour, direct (`None`: not given).
    pub seconds: [Option<f64>; 5],
}

/// The columns the paper has, in the order of [`PaperRow::seconds`].
pub const PAPER_COLUMNS: [&str; 5] = ["full", "linear", "area", "area+colour", "direct"];

const ISO: u64 = 685_729;
const CITY: u64 = 1_639_389;
const MOLECULE: u64 = 1_477_514;

const fn r(row: &'static str, depth: &'static str, bv: u64, eff: u64, s: [f64; 4], direct: Option<f64>) -> PaperRow {
    PaperRow {
        row,
        depth,
        boundary_voxels: bv,
        effective_rays: eff,
        seconds: [Some(s[0]), Some(s[1]), Some(s[2]), Some(s[3]), direct],
    }
}

pub const TABLE1: [PaperRow; 14] = [
    r("iso-T-7", "7", 107_632, ISO, [1.73, 1.34, 1.14, 0.88], Some(0.19)),
    r("iso-V-7", "7", 134_747, ISO, [2.06, 1.44, 1.20, 1.00], Some(0.25)),
    r("iso-S-7", "7", 148_687, ISO, [1.94, 1.32, 1.11, 0.95], Some(0.50)),
    r("iso-T-8", "8", 434_982, ISO, [1.95, 1.53, 1.34, 1.00], Some(0.34)),
    r("iso-V-8", "8", 560_410, ISO, [2.36, 1.67, 1.45, 1.13], Some(0.45)),
    r("iso-S-8", "8", 614_339, ISO, [2.20, 1.49, 1.31, 1.04], Some(0.72)),
    r("iso-T-9", "9", 1_751_387, ISO, [2.25, 1.76, 1.66, 1.14], Some(0.95)),
    r("iso-V-9", "9", 1_280_668, ISO, [2.74, 1.95, 1.81, 1.32], Some(1.25)),
    r("iso-S-9", "9", 1_489_524, ISO, [2.52, 1.73, 1.61, 1.23], Some(1.60)),
    r("city-7-9", "7,9", 117_519, CITY, [4.31, 2.83, 2.41, 2.06], None),
    r("city-9-9", "9,9", 335_574, CITY, [5.20, 3.58, 3.05, 2.63], None),
    r("city-10-11", "10,11", 2_969_932, CITY, [5.89, 4.22, 3.72, 3.08], None),
    r("city-10-12", "10,12", 8_773_104, CITY, [6.48, 4.66, 4.14, 3.38], None),
    r("molecule-9", "9", 675_672, MOLECULE, [4.69, 2.36, 1.97, 2.14], None),
];

/// The paper's row for our row `row` measured at depth `depth` (as
/// printed); `None` when the paper has no such row or another depth (a
/// `--quick` run renders shallower trees).
pub fn lookup(row: &str, depth: &str) -> Option<&'static PaperRow> {
    TABLE1.iter().find(|p| p.row == row && p.depth == depth)
}

impl PaperRow {
    /// Seconds of column `key`, if the paper gives it.
    pub fn seconds_of(&self, key: &str) -> Option<f64> {
        PAPER_COLUMNS
            .iter()
            .position(|&c| c == key)
            .and_then(|i| self.seconds[i])
    }

    /// Microseconds per effective ray of column `key`.
    pub fn us_per_ray(&self, key: &str) -> Option<f64> {
        self.seconds_of(key).map(|s| s * 1e6 / self.effective_rays as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_ray_figures_match_the_printed_ones() {
        // The paper prints 2.52 us for T-7 full and 1.26 for city 7,9 area + colour.
        assert!((lookup("iso-T-7", "7").unwrap().us_per_ray("full").unwrap() - 2.52).abs() < 0.01);
        assert!((lookup("city-7-9", "7,9").unwrap().us_per_ray("area+colour").unwrap() - 1.26).abs() < 0.01);
        assert!(lookup("city-7-9", "7,9").unwrap().us_per_ray("direct").is_none());
        assert!(lookup("molecule-9", "7").is_none());
    }
}
