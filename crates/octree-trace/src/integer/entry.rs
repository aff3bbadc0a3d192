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
    let m = ray.main();
    let (lower, upper) = ray.planes();
    let positive = ray.positive();
    let lo = cell.origin();
    let edge = (cell.edge() as i64) << FRAC_BITS;
    let tick = |axis: usize| (lo[axis] as i64) << FRAC_BITS;
    // Travelling towards +main the entry is the latest of the slabs'
    // entries, towards -main the earliest of their far ends.
    let mut at = if positive { tick(m) } else { tick(m) + edge } as f64;
    for (k, axis) in other_axes(m).into_iter().enumerate() {
        let d = upper[k] - lower[k];
        if d == 0 {
            continue;
        }
        // The plane the line meets first along the direction of travel.
        let plane = if (d > 0) == positive {
            tick(axis)
        } else {
            tick(axis) + edge
        };
        let mk = (plane - lower[k]) as f64 * ROOT_TICKS as f64 / d as f64;
        at = if positive { at.max(mk) } else { at.min(mk) };
    }
    match ray.start() {
        // The start is where the ray begins: t = 0 for a ray made from an
        // origin, later for a ray clipped by coherence.
        Some(s) => {
            let s = s as f64;
            let at = if positive { at.max(s) } else { at.min(s) };
            ray.t_at_main(at).max(0.0)
        }
        None => ray.t_at_main(at),
    }
}
