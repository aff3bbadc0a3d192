//! Vector helpers beside glam's `DVec3`: the normalisation the cameras use
//! and the slab test of the scene box.

use glam::DVec3;

/// `a / |a|` (each component divided by the length, not multiplied by its
/// reciprocal as `DVec3::normalize` does: the cameras' rays stay the bits
/// they were before glam); the caller guarantees `|a| > 0`.
#[inline]
pub(crate) fn unit(a: DVec3) -> DVec3 {
    a / a.length()
}

/// Entry parameter of the ray `o + t d`, `t >= 0`, into the closed box
/// `[lo, hi]`, or `None` if it misses. Zero direction components are
/// handled without dividing by zero.
pub(crate) fn slab_entry(o: [f64; 3], d: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Option<f64> {
    let mut t0 = 0.0f64;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < lo[a] || o[a] > hi[a] {
                return None;
            }
        } else {
            let (x, y) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
            let (x, y) = if x <= y { (x, y) } else { (y, x) };
            t0 = t0.max(x);
            t1 = t1.min(y);
        }
    }
    (t0 <= t1).then_some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slab_entry_cases() {
        let lo = [0.0; 3];
        let hi = [1.0; 3];
        assert_eq!(slab_entry([-1.0, 0.5, 0.5], [1.0, 0.0, 0.0], lo, hi), Some(1.0));
        assert_eq!(slab_entry([0.5; 3], [1.0, 0.0, 0.0], lo, hi), Some(0.0));
        assert_eq!(slab_entry([-1.0, 2.0, 0.5], [1.0, 0.0, 0.0], lo, hi), None);
        assert_eq!(slab_entry([2.0, 0.5, 0.5], [1.0, 0.0, 0.0], lo, hi), None);
        // Grazing an edge counts: the box is closed.
        assert_eq!(slab_entry([-1.0, 1.0, 1.0], [1.0, 0.0, 0.0], lo, hi), Some(1.0));
    }
}
