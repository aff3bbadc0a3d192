//! Rational parameter intervals along the main axis, compared by
//! cross-multiplying in `i128`: the direct state-byte test.

use std::cmp::Ordering;

use super::E;

/// A bound of an interval of the main-axis parameter `t` (0 at the box's
/// lower main plane, 1 at the upper): the value `n / d`, `d > 0`.
#[derive(Clone, Copy, Debug)]
pub(super) struct B {
    pub(super) n: i64,
    pub(super) d: i64,
    pub(super) closed: bool,
}

impl B {
    #[inline]
    fn cmp(self, o: B) -> Ordering {
        (self.n as i128 * o.d as i128).cmp(&(o.n as i128 * self.d as i128))
    }
}

/// The parameter interval of a box's slab along the main axis.
#[inline]
pub(super) fn slab(mw: bool) -> (B, B) {
    (
        B {
            n: 0,
            d: 1,
            closed: !mw,
        },
        B { n: 1, d: 1, closed: mw },
    )
}

/// The parameter interval where a coordinate `p0 + dp * t` (doubled local
/// units, `dp >= 0`) lies in half `h` (`[hE, (h+1)E)`, or `(hE, (h+1)E]`
/// when mirrored); `None` when empty. A constant coordinate inside the half
/// gives the slab.
#[inline]
pub(super) fn axis_interval(p0: i64, dp: i64, h: i64, mirrored: bool, slab: (B, B)) -> Option<(B, B)> {
    let lo = h * E;
    let hi = lo + E;
    if dp == 0 {
        let inside = if mirrored {
            p0 > lo && p0 <= hi
        } else {
            p0 >= lo && p0 < hi
        };
        return inside.then_some(slab);
    }
    debug_assert!(dp > 0);
    Some((
        B {
            n: lo - p0,
            d: dp,
            closed: !mirrored,
        },
        B {
            n: hi - p0,
            d: dp,
            closed: mirrored,
        },
    ))
}

/// Whether the intervals share a point.
#[inline]
pub(super) fn meet(ivs: &[(B, B)]) -> bool {
    let mut lo = ivs[0].0;
    let mut hi = ivs[0].1;
    for &(l, h) in &ivs[1..] {
        match l.cmp(lo) {
            Ordering::Greater => lo = l,
            Ordering::Equal => lo.closed &= l.closed,
            Ordering::Less => {}
        }
        match h.cmp(hi) {
            Ordering::Less => hi = h,
            Ordering::Equal => hi.closed &= h.closed,
            Ordering::Greater => {}
        }
    }
    match lo.cmp(hi) {
        Ordering::Less => true,
        Ordering::Equal => lo.closed && hi.closed,
        Ordering::Greater => false,
    }
}
