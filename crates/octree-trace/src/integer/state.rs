//! The state byte of a box (paper section 4.3): the fast path from the
//! three projections' candidate tables and the `uv` cross products, and the
//! direct per-child interval test for the boxes that hold the ray's start.

use super::interval::{B, axis_interval, meet, slab};
use super::seg::{ClipSeg, Seg};
use super::setup::{Setup, tri};
use super::{E, E_LOG2, NO_CLIP};

impl Setup {
    /// The state byte of a box: bit `c` set iff the ray crosses child `c`
    /// (original child numbering).
    #[inline]
    pub(super) fn state(&self, s: &ClipSeg) -> u8 {
        if s.wo != NO_CLIP {
            return self.state_direct(s);
        }
        self.state_fast(&s.seg)
    }

    /// The state byte of a box that lies wholly in front of the ray's start.
    ///
    /// Bounds (doubled local units, slope `s <= 3`): every box it is called
    /// on either is the root (points within `[-2E, 4E]`), or is crossed, or
    /// passed `seg_for`'s check; in each case the points lie within
    /// `[-6E, 8E]` and `|U1 - U0| <= 6E`, so [`tri`] indexes the tables,
    /// `|E - UM| * |dV| <= 42 E^2 < 2^62`, `|K| <= 84 E^2 < 2^62.4` and every
    /// difference formed with `E dU`, `E dV` (under `2^59.6` together) stays
    /// below `2^63`.
    #[inline(always)]
    pub(super) fn state_fast(&self, s: &Seg) -> u8 {
        // Doubled local coordinates: the box is [0, 2E] with middle plane E.
        let (u0, um, u1) = (2 * s.a[0], s.a[0] + s.b[0], 2 * s.b[0]);
        let (v0, vm, v1) = (2 * s.a[1], s.a[1] + s.b[1], 2 * s.b[1]);
        let cand = self.tab_u[tri(u0, um, u1)] & self.tab_v[tri(v0, vm, v1)];
        // The uv projection. A quarter holding a candidate already has its u
        // interval and its v interval meeting the slab (that is what the uw
        // and vw projections checked), so by Helly in 1D it is crossed iff
        // the two intervals meet each other: the quarter's upper-left corner
        // lies above the line and its lower-right corner below it.
        let (du, dv) = (u1 - u0, v1 - v0);
        // (Returning `cand` early when the candidates share one uv quarter of
        // a box known to be crossed is exact too, and saves ~150 instructions
        // per ray, but measured slower: 301 vs 274 ns/ray, as the branch is
        // unpredictable. Branch-free, the test costs ~30 instructions. In the
        // same way, the walk testing a child's `uw`/`vw` candidates against
        // its mask first and skipping this `uv` part for dead ends took 1.3 %
        // fewer instructions for the iso512 frame, 4,445 M -> 4,388 M, and
        // ran 1-2 % slower: paired whole-process runs, medians 1.021 and
        // 1.013 of the time, 8 and 10 pairs; reverted.)
        if du == 0 || dv == 0 {
            // A constant coordinate's interval is the whole line.
            return cand;
        }
        // c(i, j) = (iE - UM) dV - (jE - VM) dU, the side of lattice point
        // (iE, jE) (negative: above the line), is K + (i-1) E dV - (j-1) E dU:
        // two products for the whole box. Quarter (hu, hv) is crossed iff
        // c(hu, hv+1) < 0 and c(hu+1, hv) > 0, ties included where both
        // bounds are closed (u's lower with v's upper, v's lower with u's
        // upper); the closed flags fold into K.
        let k = (E - um) * dv - (E - vm) * du;
        let (p, q) = (dv << E_LOG2, du << E_LOG2);
        let k1 = k - self.closed_ul;
        let k2 = k + self.closed_lr;
        // Both conditions of a quarter at once: the sign bit of the AND of
        // two differences that are negative exactly when each holds.
        let pq = p + q;
        let sign = |x: i64, y: i64| ((x & y) as u64 >> 63) as usize;
        let m = sign(k1 - p, -q - k2) | sign(k1, -pq - k2) << 1 | sign(k1 - pq, -k2) << 2 | sign(k1 - q, -p - k2) << 3;
        cand & self.uv_children[m]
    }

    /// The state byte by a direct interval test per child (the start, if
    /// any, as one more interval): the boxes that hold the ray's start, and
    /// the independent check of the fast path in tests.
    pub(super) fn state_direct(&self, s: &ClipSeg) -> u8 {
        let [mu, mv, mw] = self.mirror;
        let (u0, u1) = (2 * s.seg.a[0], 2 * s.seg.b[0]);
        let (v0, v1) = (2 * s.seg.a[1], 2 * s.seg.b[1]);
        let sl = slab(mw);
        let clip = if s.wo == NO_CLIP {
            sl
        } else {
            (
                B {
                    n: s.wo,
                    d: E,
                    closed: true,
                },
                B {
                    n: 1,
                    d: 1,
                    closed: true,
                },
            )
        };
        let mut res = 0u8;
        for c in 0..8u8 {
            let h = self.halves[c as usize];
            let (hu, hv, hw) = ((h & 1) as i64, ((h >> 1) & 1) as i64, ((h >> 2) & 1) as i64);
            let Some(iu) = axis_interval(u0, u1 - u0, hu, mu, sl) else {
                continue;
            };
            let Some(iv) = axis_interval(v0, v1 - v0, hv, mv, sl) else {
                continue;
            };
            let iw = (
                B {
                    n: hw,
                    d: 2,
                    closed: !mw,
                },
                B {
                    n: hw + 1,
                    d: 2,
                    closed: mw,
                },
            );
            if meet(&[iu, iv, iw, sl, clip]) {
                res |= 1 << c;
            }
        }
        res
    }
}
