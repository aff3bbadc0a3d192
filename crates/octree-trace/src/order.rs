//! The exact order of cells along a ray: where a ray first owns a point of
//! a half-open cell, as an exact rational main coordinate, and which of two
//! cells comes first in the direction of travel.
//!
//! This is the boundary rule of the traversal (`integer` module docs) and
//! of the reference oracle, which uses these very functions: a cell is
//! crossed iff some point of the ray lies in its half-open box; cells come
//! in the order of the smallest infimum of their set of main coordinates
//! (largest supremum when travelling towards `-main`), and on a tie the
//! cell that contains the bounding point itself comes first. Disjoint cells
//! (two leaves, or two subtrees' leaves) never tie under this order, so it
//! decides, exactly and without floats, which of several first hits found
//! in disjoint parts of a tree is the first hit in the whole tree: what
//! sort-last compositing needs (`octree-dist`).
//!
//! Not here: traversal. Integer products are formed in `i128`; the
//! `IndexRay` range invariant (plane points within `[-2^14, 2 * 2^14]`
//! units unless the ray misses) bounds them by `2^89`.

use std::cmp::Ordering;

use crate::{IndexRay, ONE, ROOT_TICKS};
use octree_core::CellBox;

/// Where a ray enters a cell: the first end of its set of main coordinates
/// in the direction of travel (see the module docs). Compare two with
/// [`Entry::cmp_along`].
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    end: End,
    positive: bool,
}

impl Entry {
    /// The order of `self` and `other` along the ray (both from the same
    /// ray): `Less` when `self` comes first. `Equal` only for cells with
    /// the same entry end, which disjoint cells never have.
    pub fn cmp_along(&self, other: &Entry) -> Ordering {
        if earlier(self.end, other.end, self.positive) {
            Ordering::Less
        } else if earlier(other.end, self.end, self.positive) {
            Ordering::Greater
        } else {
            Ordering::Equal
        }
    }

    /// The entry's main coordinate in ticks, rounded to `f64` (for display;
    /// compare with [`Entry::cmp_along`]).
    pub fn main_ticks(&self) -> f64 {
        self.end.at.to_f64()
    }
}

/// Where `ray` enters `cell`, or `None` when no point of the ray lies in the
/// cell's half-open box (or the ray misses the root).
pub fn entry(cell: CellBox, ray: &IndexRay) -> Option<Entry> {
    if ray.misses() {
        return None;
    }
    let s = span(cell, ray);
    if s.is_empty() {
        return None;
    }
    let positive = ray.positive();
    let end = if positive { s.lo } else { s.hi }.expect("the main axis bounds the span");
    Some(Entry { end, positive })
}

/// Whether `a` comes before `b` as entry ends in the direction of travel:
/// strictly earlier, or at the same coordinate and closed where `b` is open.
pub(crate) fn earlier(a: End, b: End, positive: bool) -> bool {
    let ord = a.at.cmp(b.at);
    let ahead = if positive { Ordering::Less } else { Ordering::Greater };
    ord == ahead || (ord == Ordering::Equal && a.closed && !b.closed)
}

/// The set of main coordinates `m` at which `ray` lies in `cell`'s box
/// (ignoring `misses`).
pub(crate) fn span(cell: CellBox, ray: &IndexRay) -> Span {
    let main = ray.main();
    let (lower, upper) = ray.planes();
    let lo = |axis: usize| cell.origin()[axis] as i64 * ONE;
    let hi = |axis: usize| (cell.origin()[axis] + cell.edge()) as i64 * ONE;
    // Main axis: lo <= m < hi.
    let mut s = Span::ALL
        .above(End::closed(Rat::int(lo(main))))
        .below(End::open(Rat::int(hi(main))));
    if let Some(start) = ray.start() {
        let e = End::closed(Rat::int(start));
        s = if ray.positive() { s.above(e) } else { s.below(e) };
    }
    for (k, axis) in crate::other_axes(main).into_iter().enumerate() {
        // The coordinate is c(m) = l + d * m / R; require lo <= c(m) < hi.
        let (l, d) = (lower[k], upper[k] - lower[k]);
        let (a, b) = (lo(axis), hi(axis));
        if d == 0 {
            if !(a <= l && l < b) {
                return Span::EMPTY;
            }
            continue;
        }
        // lo <= c(m)  <=>  d * m >= (a - l) * R;  c(m) < hi  <=>  d * m < (b - l) * R.
        let at_lo = Rat::new((a - l) as i128 * ROOT_TICKS as i128, d as i128);
        let at_hi = Rat::new((b - l) as i128 * ROOT_TICKS as i128, d as i128);
        s = if d > 0 {
            s.above(End::closed(at_lo)).below(End::open(at_hi))
        } else {
            // Dividing by a negative d turns both inequalities around.
            s.below(End::closed(at_lo)).above(End::open(at_hi))
        };
    }
    s
}

/// A rational number `num / den`, `den > 0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rat {
    num: i128,
    den: i128,
}

impl Rat {
    fn int(v: i64) -> Rat {
        Rat { num: v as i128, den: 1 }
    }

    fn new(num: i128, den: i128) -> Rat {
        assert!(den != 0, "zero denominator");
        if den < 0 {
            Rat { num: -num, den: -den }
        } else {
            Rat { num, den }
        }
    }

    /// Exact comparison by cross-multiplication (both denominators positive).
    fn cmp(self, other: Rat) -> Ordering {
        (self.num * other.den).cmp(&(other.num * self.den))
    }

    pub(crate) fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }
}

/// One end of an interval of main coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct End {
    pub(crate) at: Rat,
    pub(crate) closed: bool,
}

impl End {
    fn closed(at: Rat) -> End {
        End { at, closed: true }
    }

    fn open(at: Rat) -> End {
        End { at, closed: false }
    }
}

/// An interval of main coordinates; `None` ends are unbounded.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Span {
    pub(crate) lo: Option<End>,
    pub(crate) hi: Option<End>,
    empty: bool,
}

impl Span {
    const ALL: Span = Span {
        lo: None,
        hi: None,
        empty: false,
    };
    const EMPTY: Span = Span {
        lo: None,
        hi: None,
        empty: true,
    };

    /// The intersection with `{m >= e}` (closed `e`) or `{m > e}` (open).
    fn above(self, e: End) -> Span {
        let lo = match self.lo {
            None => e,
            Some(cur) => match e.at.cmp(cur.at) {
                Ordering::Greater => e,
                Ordering::Less => cur,
                // The same bound: open if either is open.
                Ordering::Equal => End {
                    at: cur.at,
                    closed: cur.closed && e.closed,
                },
            },
        };
        Span { lo: Some(lo), ..self }
    }

    /// The intersection with `{m <= e}` (closed `e`) or `{m < e}` (open).
    fn below(self, e: End) -> Span {
        let hi = match self.hi {
            None => e,
            Some(cur) => match e.at.cmp(cur.at) {
                Ordering::Less => e,
                Ordering::Greater => cur,
                Ordering::Equal => End {
                    at: cur.at,
                    closed: cur.closed && e.closed,
                },
            },
        };
        Span { hi: Some(hi), ..self }
    }

    pub(crate) fn is_empty(&self) -> bool {
        if self.empty {
            return true;
        }
        match (self.lo, self.hi) {
            (Some(lo), Some(hi)) => match lo.at.cmp(hi.at) {
                Ordering::Greater => true,
                Ordering::Equal => !(lo.closed && hi.closed),
                Ordering::Less => false,
            },
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(c: [u32; 3], depth: u8) -> CellBox {
        CellBox::from_cell(c, depth).unwrap()
    }

    #[test]
    fn cells_come_in_the_order_of_travel() {
        let r = ROOT_TICKS;
        // Along +x through the middle of the cube: cell x = 0 before x = 1.
        let ray = IndexRay::from_planes(0, [r / 4, r / 4], [r / 4, r / 4], true, None);
        let a = entry(cell([0, 0, 0], 1), &ray).unwrap();
        let b = entry(cell([1, 0, 0], 1), &ray).unwrap();
        assert_eq!(a.cmp_along(&b), Ordering::Less);
        assert_eq!(b.cmp_along(&a), Ordering::Greater);
        assert!(entry(cell([0, 1, 0], 1), &ray).is_none());
        // The same line travelling towards -x: the other way round.
        let back = IndexRay::from_planes(0, [r / 4, r / 4], [r / 4, r / 4], false, None);
        let a = entry(cell([0, 0, 0], 1), &back).unwrap();
        let b = entry(cell([1, 0, 0], 1), &back).unwrap();
        assert_eq!(a.cmp_along(&b), Ordering::Greater);
    }

    #[test]
    fn a_tie_goes_to_the_cell_that_owns_the_point() {
        // Main x, y falling: y = 2h - m, z = h/2. At m = h the ray is at the
        // corner (h, h) of the depth-1 cells; C = [h, 2h) x [h, 2h) owns
        // that one point and no other, D = [h, 2h) x [0, h) holds the ray
        // for m in (h, 2h). Both start at m = h: C, which owns the point,
        // comes first; the cell before both ends where they start.
        let r = ROOT_TICKS;
        let h = r / 2;
        let ray = IndexRay::from_planes(0, [r, h / 2], [0, h / 2], true, None);
        let before = entry(cell([0, 1, 0], 1), &ray).unwrap();
        let c = entry(cell([1, 1, 0], 1), &ray).unwrap();
        let d = entry(cell([1, 0, 0], 1), &ray).unwrap();
        assert_eq!(c.main_ticks(), d.main_ticks());
        assert_eq!(c.cmp_along(&d), Ordering::Less);
        assert_eq!(d.cmp_along(&c), Ordering::Greater);
        assert_eq!(before.cmp_along(&c), Ordering::Less);
        assert!(entry(cell([0, 0, 0], 1), &ray).is_none());
        assert_eq!(c.cmp_along(&c), Ordering::Equal);
    }
}
