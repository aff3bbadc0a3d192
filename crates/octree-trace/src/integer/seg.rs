//! The ray inside one box: its points on the box's lower and upper main
//! planes in the box's local frame, and the exact maps to a child's frame
//! ([`child_seg`]) and back ([`parent_seg`]).

use super::setup::Setup;
use super::{E, NO_CLIP};

/// The ray inside one box, in the box's local frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct Seg {
    /// `(Au, Av)`: the ray on the box's lower main plane.
    pub(super) a: [i64; 2],
    /// `(Bu, Bv)`: on the upper main plane.
    pub(super) b: [i64; 2],
}

/// A [`Seg`] with the ray's start.
#[derive(Clone, Copy, Debug)]
pub(super) struct ClipSeg {
    pub(super) seg: Seg,
    /// Local main coordinate where the ray starts, or [`NO_CLIP`] when the
    /// whole box lies in front of the start.
    pub(super) wo: i64,
}

impl Setup {
    /// The ray in child `c` of a box: the child's half of the box doubled
    /// back to `[0, E]`.
    #[inline(always)]
    pub(super) fn child_seg(&self, s: &Seg, c: u8) -> Seg {
        child_seg(s, self.halves[c as usize])
    }

    /// [`Setup::child_seg`] with the start carried along.
    pub(super) fn child_seg_clip(&self, s: &ClipSeg, c: u8) -> ClipSeg {
        let upper_w = self.halves[c as usize] & 4 != 0;
        let wo = if s.wo == NO_CLIP {
            NO_CLIP
        } else {
            let w = 2 * s.wo - if upper_w { E } else { 0 };
            if w <= 0 { NO_CLIP } else { w }
        };
        ClipSeg {
            seg: self.child_seg(&s.seg, c),
            wo,
        }
    }
}

/// The inverse of [`child_seg`]: the ray in a box from the ray in its child
/// with local halves `h`. Exact: `child_seg` only doubles and shifts.
#[inline(always)]
pub(super) fn parent_seg(c: &Seg, h: u8) -> Seg {
    let hu = (h & 1) as i64 * E;
    let hv = ((h >> 1) & 1) as i64 * E;
    let (a0, b0) = (c.a[0] + hu, c.b[0] + hu);
    let (a1, b1) = (c.a[1] + hv, c.b[1] + hv);
    if h & 4 != 0 {
        // Upper child: a' = A + B, b' = 2B.
        let (bu, bv) = (b0 / 2, b1 / 2);
        Seg {
            a: [a0 - bu, a1 - bv],
            b: [bu, bv],
        }
    } else {
        // Lower child: a' = 2A, b' = A + B.
        let (au, av) = (a0 / 2, a1 / 2);
        Seg {
            a: [au, av],
            b: [b0 - au, b1 - av],
        }
    }
}

/// The ray in the child with local halves `h` (`hu | hv << 1 | hw << 2`)
/// of a box: the child's half of the box doubled back to `[0, E]`.
#[inline(always)]
pub(super) fn child_seg(s: &Seg, h: u8) -> Seg {
    let hu = (h & 1) as i64 * E;
    let hv = ((h >> 1) & 1) as i64 * E;
    let mid = [s.a[0] + s.b[0], s.a[1] + s.b[1]];
    let (lo, hi) = if h & 4 != 0 {
        (mid, [2 * s.b[0], 2 * s.b[1]])
    } else {
        ([2 * s.a[0], 2 * s.a[1]], mid)
    };
    Seg {
        a: [lo[0] - hu, lo[1] - hv],
        b: [hi[0] - hu, hi[1] - hv],
    }
}
