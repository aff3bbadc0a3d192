//! The 48 symmetries of the cube acting on cells, trees and rays.
use std::fmt;

use octree_core::{CellBox, NodeKind, ROOT_EDGE, Tree};

use super::*;
use crate::{Hit, IndexRay, ROOT_TICKS, other_axes};

/// One of the 48 symmetries of the cube: an axis permutation followed by sign
/// flips, acting on the integer frame as `x'[i] = x[perm[i]]`, then
/// `x'[i] = N - x'[i]` for flipped axes.
///
/// Trees map exactly (cells go to cells). Rays map exactly too (plane points
/// and starts are integer ticks). The boundary rule does not: a flip maps
/// the half-open `[lo, hi)` to `(N - hi, N - lo]`. So a permutation (no
/// flips, see [`Symmetry::is_permutation`]) maps every first hit to the
/// first hit, while a symmetry with flips does so only for rays that avoid
/// ties on cell boundaries (faces they lie in, edges and corners they pass
/// through). The tests therefore compare flipped scenes on generic rays, and
/// keep only those whose reference hit is itself invariant; see
/// `tests/symmetry.rs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Symmetry {
    /// `perm[i]`: the old axis that becomes axis `i`.
    perm: [usize; 3],
    /// Bit `i` set: axis `i` (after permuting) is flipped.
    flips: u8,
}

/// The 48 cube symmetries, the identity first.
pub fn symmetries() -> [Symmetry; 48] {
    const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    std::array::from_fn(|i| Symmetry {
        perm: PERMS[i / 8],
        flips: (i % 8) as u8,
    })
}

impl Symmetry {
    /// `perm[i]`: the old axis that becomes axis `i`.
    pub fn perm(&self) -> [usize; 3] {
        self.perm
    }

    /// Bit `i`: axis `i` is flipped.
    pub fn flips(&self) -> u8 {
        self.flips
    }

    /// Whether this symmetry only permutes axes (it then preserves the
    /// boundary rule exactly).
    pub fn is_permutation(&self) -> bool {
        self.flips == 0
    }

    fn flipped(&self, axis: usize) -> bool {
        self.flips & (1 << axis) != 0
    }

    /// The image of a point (integer units).
    pub fn apply_point(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| {
            let x = p[self.perm[i]];
            if self.flipped(i) { N as f64 - x } else { x }
        })
    }

    /// The image of a cell.
    pub fn apply_cell(&self, cell: CellBox) -> CellBox {
        let e = cell.edge();
        let o = cell.origin();
        let origin = [0, 1, 2].map(|i| {
            let x = o[self.perm[i]];
            if self.flipped(i) { ROOT_EDGE - x - e } else { x }
        });
        CellBox::from_cell(origin.map(|x| x / e), cell.depth()).expect("a symmetry maps cells to cells")
    }

    /// The image of a tree: the same leaves (kinds kept) at the image cells.
    /// Leaf indices change; compare hits by cell and kind.
    pub fn apply_tree(&self, tree: &Tree) -> Tree {
        let leaves: Vec<_> = leaves(tree).into_iter().map(|(c, k)| (self.apply_cell(c), k)).collect();
        tree_from_leaves(tree.depth(), tree.form(), &leaves)
    }

    /// The image of a ray, exactly: plane points, start and direction of
    /// travel are mapped in ticks and the result made with
    /// `IndexRay::from_planes` (so its `origin`, `dir` and `t` scale are
    /// those of a plane ray, not the original's).
    pub fn apply_ray(&self, ray: &IndexRay) -> IndexRay {
        let r = ROOT_TICKS;
        let old_main = ray.main();
        let new_main = (0..3).find(|&i| self.perm[i] == old_main).expect("a permutation");
        let flip_main = self.flipped(new_main);
        let old_others = other_axes(old_main);
        let (lower, upper) = ray.planes();
        // The new lower plane is the old lower plane unless the main axis flips.
        let (at_new_lower, at_new_upper) = if flip_main { (upper, lower) } else { (lower, upper) };
        let map = |pts: [i64; 2]| {
            other_axes(new_main).map(|i| {
                let slot = old_others
                    .iter()
                    .position(|&a| a == self.perm[i])
                    .expect("another axis");
                if self.flipped(i) { r - pts[slot] } else { pts[slot] }
            })
        };
        let positive = ray.positive() != flip_main;
        let start = ray.start().map(|s| if flip_main { r - s } else { s });
        let mut res = IndexRay::from_planes(new_main, map(at_new_lower), map(at_new_upper), positive, start);
        res.misses |= ray.misses();
        res
    }

    /// The image of a hit's cell and kind (what a mapped hit must equal).
    pub fn apply_hit(&self, hit: &Hit) -> (CellBox, NodeKind) {
        (self.apply_cell(hit.cell), hit.kind)
    }
}

impl fmt::Display for Symmetry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = ["x", "y", "z"];
        let parts: Vec<String> = (0..3)
            .map(|i| format!("{}{}", if self.flipped(i) { "-" } else { "" }, name[self.perm[i]]))
            .collect();
        write!(f, "({})", parts.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ONE;

    #[test]
    fn symmetries_are_distinct_and_map_cells_and_rays_consistently() {
        let all = symmetries();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a, b);
            }
        }
        assert!(all[0].is_permutation() && all[0].perm() == [0, 1, 2]);
        let cell = CellBox::from_cell([1, 2, 3], 3).unwrap();
        let mut rng = SplitMix64::new(5);
        for s in all {
            // A cell's centre maps to the image cell's centre.
            let e = cell.edge() as f64;
            let centre = cell.origin().map(|o| o as f64 + e / 2.0);
            let img = s.apply_cell(cell);
            let want = img.origin().map(|o| o as f64 + e / 2.0);
            assert_eq!(s.apply_point(centre), want, "{s}");
            // A ray's points map to the image ray's points.
            for _ in 0..50 {
                let ray = random_ray(rng.next_u64(), 5);
                let img = s.apply_ray(&ray);
                assert_eq!(img.misses(), ray.misses());
                let (lower, upper) = ray.planes();
                let m = rng.range(0, ROOT_TICKS);
                let point = |main: usize, lower: [i64; 2], upper: [i64; 2], m: i64| {
                    let mut p = [0.0; 3];
                    p[main] = m as f64;
                    for (k, a) in other_axes(main).into_iter().enumerate() {
                        p[a] = lower[k] as f64 + (upper[k] - lower[k]) as f64 * m as f64 / ROOT_TICKS as f64;
                    }
                    p.map(|c| c / ONE as f64)
                };
                let p = point(ray.main(), lower, upper, m);
                let q = s.apply_point(p);
                let (il, iu) = img.planes();
                let mi = (q[img.main()] * ONE as f64).round() as i64;
                let q2 = point(img.main(), il, iu, mi);
                for a in 0..3 {
                    assert!((q[a] - q2[a]).abs() < 1e-6, "{s}: {q:?} vs {q2:?}");
                }
            }
        }
    }
}
