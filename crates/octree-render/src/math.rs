//! Small vector helpers on `[f64; 3]` (the crate does not need a vector
//! library for a handful of dot and cross products).

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(crate) fn length(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`; the caller guarantees `|a| > 0`.
#[inline]
pub(crate) fn normalise(a: [f64; 3]) -> [f64; 3] {
    let l = length(a);
    a.map(|c| c / l)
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
