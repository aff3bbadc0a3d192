//! From a hit cell back to the ray's parameter: the one place the
//! traversal rounds.

use octree_core::{CellBox, NodeKind};

use crate::Hit;
use crate::ray::{FRAC_BITS, IndexRay, ROOT_TICKS, other_axes};

/// A hit on `cell`, with the entry parameter.
pub(super) fn make_hit(ray: &IndexRay, leaf: u32, kind: NodeKind, cell: CellBox) -> Hit {
    Hit {
        leaf,
        kind,
        cell,
        t: entry_t(ray, cell),
    }
}

/// Ray parameter where `ray` enters `cell`: the main coordinate where the
/// fixed-point line (the one the traversal is exact for) enters the cell,
/// clamped to the ray's start, turned into `t` (`IndexRay::t_at_main`).
/// Only this conversion rounds.
pub(crate) fn entry_t(ray: &IndexRay, cell: CellBox) -> f64 {
    // One lane of the packets' form: one implementation, so a lane's `t` and
    // a single trace's are the same bits by construction.
    let mut t = [0.0];
    entry_t_lanes::<1>(std::slice::from_ref(ray), &[cell], 1, &mut t);
    t[0]
}

/// [`entry_t`] of `rays[l]` in `cells[l]` for every lane `l` of `lanes`, all
/// of one set-up (one main axis and direction of travel), written lane by
/// lane over arrays so that a packet's divisions run side by side in the
/// kernel's vector registers. Per lane: the entry is the latest of the
/// slabs' entries travelling towards `+main` (the earliest of their far
/// ends towards `-main`), clamped to the ray's start, turned into `t`
/// (`IndexRay::t_at_main`).
#[inline(always)]
pub(super) fn entry_t_lanes<const L: usize>(rays: &[IndexRay], cells: &[CellBox; L], lanes: u32, t: &mut [f64; L]) {
    let Some(first) = (0..L).find(|&l| lanes & (1 << l) != 0) else {
        return;
    };
    let m = rays[first].main();
    let positive = rays[first].positive();
    let [ua, va] = other_axes(m);
    let mut at = [0.0f64; L];
    let mut lo = [[0i64; L]; 2];
    let mut up = [[0i64; L]; 2];
    let mut org = [[0i64; L]; 3];
    let mut edge = [0i64; L];
    let mut om = [0.0f64; L];
    let mut dm = [1.0f64; L];
    let mut start = [0.0f64; L];
    let mut has_start = [false; L];
    for l in 0..L.min(rays.len()) {
        if lanes & (1 << l) == 0 {
            continue;
        }
        let r = &rays[l];
        let (lower, upper) = r.planes();
        lo[0][l] = lower[0];
        lo[1][l] = lower[1];
        up[0][l] = upper[0];
        up[1][l] = upper[1];
        let o = cells[l].origin();
        for a in 0..3 {
            org[a][l] = (o[a] as i64) << FRAC_BITS;
        }
        edge[l] = (cells[l].edge() as i64) << FRAC_BITS;
        om[l] = r.origin()[m];
        dm[l] = r.dir()[m];
        if let Some(s) = r.start() {
            has_start[l] = true;
            start[l] = s as f64;
        }
    }
    for l in 0..L {
        let tm = org[m][l];
        let mut a = if positive { tm } else { tm + edge[l] } as f64;
        for (k, axis) in [ua, va].into_iter().enumerate() {
            let d = up[k][l] - lo[k][l];
            let ta = org[axis][l];
            let plane = if (d > 0) == positive { ta } else { ta + edge[l] };
            let mk = (plane - lo[k][l]) as f64 * ROOT_TICKS as f64 / d as f64;
            let moved = if positive { a.max(mk) } else { a.min(mk) };
            a = if d == 0 { a } else { moved };
        }
        let clipped = if positive { a.max(start[l]) } else { a.min(start[l]) };
        let a = if has_start[l] { clipped } else { a };
        // `IndexRay::t_at_main`.
        let tt = (a / crate::ray::ONE as f64 - om[l]) / dm[l];
        at[l] = if has_start[l] { tt.max(0.0) } else { tt };
    }
    for l in 0..L {
        if lanes & (1 << l) != 0 {
            t[l] = at[l];
        }
    }
}
