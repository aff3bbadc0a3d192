//! Rays: `WorldRay` (float, world units) and `IndexRay` (fixed point, the
//! integer frame), and the conversion between them.
//!
//! An `IndexRay` is the paper's representation: the main direction, the sign
//! octant, and the ray's points on the root's lower and upper planes of the
//! main direction, in fixed point with [`FRAC_BITS`] fraction bits. It also
//! carries where the ray starts along the main axis, so that a camera inside
//! the cube sees nothing behind it.
//!
//! Not here: traversal (see `integer`, `float`, `reference`).

use octree_core::{Frame, ROOT_EDGE};

/// Fraction bits of the fixed-point ray coordinates: 1 unit = 2^14 ticks.
/// With them the root edge is 2^28 ticks.
pub const FRAC_BITS: u32 = 14;
/// Ticks per integer unit.
pub const ONE: i64 = 1 << FRAC_BITS;
/// Root edge in ticks (2^28).
pub const ROOT_TICKS: i64 = (ROOT_EDGE as i64) << FRAC_BITS;

/// Why a ray was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayError {
    /// A component of the origin is NaN or infinite.
    NonFiniteOrigin,
    /// A component of the direction is NaN or infinite.
    NonFiniteDirection,
    /// The direction is the zero vector (or too small to normalise).
    ZeroDirection,
    /// The direction is so small against the origin's distance from the
    /// root cube that the ray's parameter to the cube's main planes
    /// overflows: the ray cannot be held as its two points on them.
    DirectionTooSmall,
}

impl std::fmt::Display for RayError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RayError::NonFiniteOrigin => "ray origin is not finite",
            RayError::NonFiniteDirection => "ray direction is not finite",
            RayError::ZeroDirection => "ray direction is zero",
            RayError::DirectionTooSmall => {
                "ray direction is too small for its origin's distance to be traced in double precision \
                 (its parameter to the root cube's planes overflows); scale it up, only its direction matters"
            }
        })
    }
}

impl std::error::Error for RayError {}

/// A ray in world units: `origin + t * direction`, `t >= 0`.
///
/// Invariant: every component finite, direction not zero; `-0.0` components
/// are stored as `+0.0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldRay {
    origin: [f64; 3],
    dir: [f64; 3],
}

impl WorldRay {
    /// A ray; rejects NaN, infinite and zero inputs.
    ///
    /// # Errors
    /// See [`RayError`].
    #[inline]
    pub fn new(origin: [f64; 3], dir: [f64; 3]) -> Result<WorldRay, RayError> {
        // This runs once per pixel: one test for all six components first
        // (`0 * x` is a zero for every finite `x` and NaN otherwise, and a
        // sum of zeros is a zero), the error named only when it fails.
        let z = |x: f64| x * 0.0;
        if z(origin[0]) + z(origin[1]) + z(origin[2]) + z(dir[0]) + z(dir[1]) + z(dir[2]) != 0.0 {
            let finite = |v: [f64; 3]| v.iter().all(|c| c.is_finite());
            return Err(if finite(origin) {
                RayError::NonFiniteDirection
            } else {
                RayError::NonFiniteOrigin
            });
        }
        if (dir[0] == 0.0) & (dir[1] == 0.0) & (dir[2] == 0.0) {
            return Err(RayError::ZeroDirection);
        }
        // Adding 0.0 turns -0.0 into +0.0 and leaves everything else alone.
        Ok(WorldRay {
            origin: origin.map(|c| c + 0.0),
            dir: dir.map(|c| c + 0.0),
        })
    }

    /// Origin.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// Direction (not normalised).
    pub fn dir(&self) -> [f64; 3] {
        self.dir
    }

    /// Origin and direction in a tree's integer frame, not rounded (same
    /// parameter `t`): the one world-to-integer conversion of rays, used by
    /// [`WorldRay::to_index`] and by everything that reasons about a pixel's
    /// ray in the frame (effective rays, the exact schedule's cones).
    #[inline]
    pub fn in_frame(&self, frame: &Frame) -> ([f64; 3], [f64; 3]) {
        (frame.to_integer(self.origin), frame.dir_to_integer(self.dir))
    }

    /// The same ray in a tree's integer frame (same parameter `t`).
    ///
    /// # Errors
    /// `ZeroDirection` when the scaled direction underflows to zero.
    #[inline]
    pub fn to_index(&self, frame: &Frame) -> Result<IndexRay, RayError> {
        let (o, d) = self.in_frame(frame);
        IndexRay::from_float(o, d)
    }
}

/// The main direction: the axis with the largest |direction| component.
/// Ties go to the lowest axis (X before Y before Z), so the choice is
/// deterministic; the hit never depends on it (tested by symmetry).
#[inline]
pub fn main_axis(d: [f64; 3]) -> usize {
    let a = d.map(f64::abs);
    if a[0] >= a[1] && a[0] >= a[2] {
        0
    } else if a[1] >= a[2] {
        1
    } else {
        2
    }
}

/// A ray in the integer frame, in the paper's form.
///
/// The ray is the set of points of the line through `lower` (on the plane
/// `main = 0`) and `upper` (on the plane `main = 2^14`) whose main
/// coordinate is at or beyond `start` in the direction of travel. All
/// coordinates are in ticks (`2^-14` units). Invariant: when `misses` is
/// false, `lower` and `upper` lie within `[-2^14, 2 * 2^14]` units on both
/// other axes, so every product the traversal forms fits in `i64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndexRay {
    /// Main axis (0 = X, 1 = Y, 2 = Z).
    pub(crate) main: u8,
    /// Bit `2 - axis` set when the ray travels towards lower coordinates on
    /// that axis (the child-index shape); zero components count as positive.
    pub(crate) octant: u8,
    /// The two other axes' coordinates on the plane `main = 0`, in increasing
    /// axis order, ticks.
    pub(crate) lower: [i64; 2],
    /// The same on the plane `main = 2^14`.
    pub(crate) upper: [i64; 2],
    /// Main coordinate where the ray starts, ticks; `None`: the whole line.
    pub(crate) start: Option<i64>,
    /// The line cannot meet the root cube.
    pub(crate) misses: bool,
    /// Origin and direction in integer units, for distances along the ray.
    pub(crate) origin: [f64; 3],
    pub(crate) dir: [f64; 3],
}

impl IndexRay {
    /// The integer-frame ray `origin + t * dir` (integer units), `t >= 0`.
    ///
    /// # Errors
    /// Non-finite or zero inputs.
    ///
    /// Inlined across crates (a renderer calls it once per pixel, and its
    /// result is 112 bytes): the pixel-ray loop of issue 12's iso512 frame
    /// took 361 instructions a ray with it a call and a miss test per
    /// point, 138 inlined and with that test folded into the range test
    /// (`examples/frame.rs TREE rays` under callgrind; 0.132 -> 0.061 s,
    /// fastest of 5, three rounds).
    #[inline]
    pub fn from_float(origin: [f64; 3], dir: [f64; 3]) -> Result<IndexRay, RayError> {
        let w = WorldRay::new(origin, dir)?;
        IndexRay::from_valid(w.origin, w.dir)
    }

    /// [`IndexRay::from_float`] for inputs already checked by
    /// [`WorldRay::new`] (finite, nonzero direction, no `-0.0`).
    ///
    /// # Errors
    /// `DirectionTooSmall` when the parameters to the main planes overflow
    /// (the two points would be NaN and the ray a false miss).
    #[inline]
    fn from_valid(o: [f64; 3], d: [f64; 3]) -> Result<IndexRay, RayError> {
        let m = main_axis(d);
        let [u, v] = other_axes(m);
        let n = ROOT_EDGE as f64;
        // Points on the two main planes; f64 holds them to far below a tick.
        let (s0, s1) = ((0.0 - o[m]) / d[m], (n - o[m]) / d[m]);
        if !(s0.is_finite() && s1.is_finite()) {
            return Err(RayError::DirectionTooSmall);
        }
        let lim = 3.0 * n * ONE as f64;
        // A point rounds to a tick. No point is NaN (`o`, `d`, `s0`, `s1`
        // are finite, so a product overflows to an infinity at worst and a
        // sum of a finite and an infinity is that infinity), and a point
        // beyond the limit is clamped to it, `3 * ROOT_TICKS`, outside the
        // range `in_range` admits: the ray misses then, by that one test.
        let fix = |x: f64| {
            let x = x * ONE as f64;
            debug_assert!(!x.is_nan(), "a point on a main plane is NaN");
            round_i64(clamp_sym(x, lim))
        };
        let pts = [
            fix(o[u] + d[u] * s0),
            fix(o[v] + d[v] * s0),
            fix(o[u] + d[u] * s1),
            fix(o[v] + d[v] * s1),
        ];
        // The start matters only when the line meets the cube behind the
        // origin; when even a slightly widened cube lies wholly ahead (or
        // off the line), the whole line traces the same cells and the
        // traversal skips the clipped boxes' slower test.
        let start = if behind_meets_cube(o, d, START_SLACK) {
            Some(round_i64(clamp_sym(o[m] * ONE as f64, 2.0 * lim)))
        } else {
            None
        };
        let octant = ((d[0] < 0.0) as u8) << 2 | ((d[1] < 0.0) as u8) << 1 | (d[2] < 0.0) as u8;
        let mut r = IndexRay {
            main: m as u8,
            octant,
            lower: [pts[0], pts[1]],
            upper: [pts[2], pts[3]],
            start,
            misses: false,
            origin: o,
            dir: d,
        };
        r.misses = !r.in_range();
        Ok(r)
    }

    /// A ray given exactly by its points on the main planes (ticks), for
    /// exhaustive tests: travelling towards `+main` when `positive`, the
    /// whole line when `start` is `None`.
    pub fn from_planes(main: usize, lower: [i64; 2], upper: [i64; 2], positive: bool, start: Option<i64>) -> IndexRay {
        assert!(main < 3, "main axis is 0, 1 or 2");
        let [u, v] = other_axes(main);
        let n = ROOT_EDGE as f64;
        let tick = 1.0 / ONE as f64;
        let mut origin = [0.0; 3];
        let mut dir = [0.0; 3];
        let sign = if positive { 1.0 } else { -1.0 };
        origin[u] = lower[0] as f64 * tick;
        origin[v] = lower[1] as f64 * tick;
        dir[u] = (upper[0] - lower[0]) as f64 * tick / n * sign;
        dir[v] = (upper[1] - lower[1]) as f64 * tick / n * sign;
        dir[main] = sign;
        if !positive {
            origin[u] = upper[0] as f64 * tick;
            origin[v] = upper[1] as f64 * tick;
            origin[main] = n;
        }
        let mut octant = 0u8;
        for (axis, &c) in dir.iter().enumerate() {
            if c < 0.0 {
                octant |= 1 << (2 - axis);
            }
        }
        let mut r = IndexRay {
            main: main as u8,
            octant,
            lower,
            upper,
            start,
            misses: false,
            origin,
            dir,
        };
        r.misses = !r.in_range();
        r
    }

    #[inline]
    pub(crate) fn in_range(&self) -> bool {
        let ok = |c: i64| (-ROOT_TICKS..=2 * ROOT_TICKS).contains(&c);
        ok(self.lower[0]) & ok(self.lower[1]) & ok(self.upper[0]) & ok(self.upper[1])
    }

    /// Main axis (0 = X, 1 = Y, 2 = Z).
    pub fn main(&self) -> usize {
        self.main as usize
    }

    /// Sign octant in child-index shape: bit `2 - axis` set for a negative
    /// direction on that axis.
    pub fn octant(&self) -> u8 {
        self.octant
    }

    /// Points on the lower and upper main planes (ticks), other axes in
    /// increasing order.
    pub fn planes(&self) -> ([i64; 2], [i64; 2]) {
        (self.lower, self.upper)
    }

    /// Start along the main axis, ticks (`None`: the whole line).
    pub fn start(&self) -> Option<i64> {
        self.start
    }

    /// Whether the line provably misses the root cube.
    pub fn misses(&self) -> bool {
        self.misses
    }

    /// Origin, integer units.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// Direction, integer units per unit of `t`.
    pub fn dir(&self) -> [f64; 3] {
        self.dir
    }

    /// Whether the ray travels towards `+main`.
    pub fn positive(&self) -> bool {
        self.octant & (1 << (2 - self.main)) == 0
    }

    /// The parameter `t` at which the ray's main coordinate is `m_ticks`.
    pub fn t_at_main(&self, m_ticks: f64) -> f64 {
        let m = self.main as usize;
        (m_ticks / ONE as f64 - self.origin[m]) / self.dir[m]
    }
}

/// Slack, integer units, by which the cube is widened when deciding that a
/// ray's start can be dropped: far more than the fixed-point line's offset
/// from the float line (half a tick, 2^-15 units).
pub(crate) const START_SLACK: f64 = 1e-3;

/// Whether the line `o + t d` meets the cube `[-slack, 2^14 + slack]^3` at
/// some `t <= 0` (behind or at its origin).
#[inline]
fn behind_meets_cube(o: [f64; 3], d: [f64; 3], slack: f64) -> bool {
    let (lo, hi) = (-slack, ROOT_EDGE as f64 + slack);
    // Without a division: going backwards never brings a coordinate that
    // lies outside its slab back into it when the direction points towards
    // the slab (the common case of a camera outside the cube).
    if (0..3).any(|a| (o[a] < lo && d[a] >= 0.0) || (o[a] > hi && d[a] <= 0.0)) {
        return false;
    }
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < lo || o[a] > hi {
                return false;
            }
            continue;
        }
        let (x, y) = ((lo - o[a]) / d[a], (hi - o[a]) / d[a]);
        t0 = t0.max(x.min(y));
        t1 = t1.min(x.max(y));
    }
    t0 <= t1 && t0 <= 0.0
}

/// `x.clamp(-lim, lim)` (NaN stays NaN) in two comparisons, without the
/// library's check of its bounds.
#[inline(always)]
fn clamp_sym(x: f64, lim: f64) -> f64 {
    if x > lim {
        lim
    } else if x < -lim {
        -lim
    } else {
        x
    }
}

/// `x.round() as i64` (half away from zero) without the library call that
/// baseline x86-64 makes for `round`, and without branches: truncation,
/// then the exact fraction decides. Equal to `x.round() as i64` for every
/// `|x| < 2^62` (and 0 for NaN, as the cast gives).
#[inline(always)]
fn round_i64(x: f64) -> i64 {
    let t = x as i64;
    let f = x - t as f64;
    t + (f >= 0.5) as i64 - (f <= -0.5) as i64
}

/// The two axes other than `main`, in increasing order.
#[inline]
pub const fn other_axes(main: usize) -> [usize; 2] {
    match main {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_round_equals_round() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut vals = vec![
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4.5e15 + 0.5,
        ];
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let scale = [1.0, 1e3, 1e6, 1e9, 1e12, 1e16, 1e19][(x % 7) as usize];
            vals.push(((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * scale);
        }
        for &v in vals.iter().filter(|v| v.abs() < 4e18) {
            assert_eq!(round_i64(v), v.round() as i64, "round({v})");
        }
        assert_eq!(round_i64(f64::NAN), 0);
    }

    #[test]
    fn fast_clamp_equals_clamp() {
        let lim = 3.0 * ROOT_TICKS as f64;
        let mut vals = vec![
            0.0,
            -0.0,
            lim,
            -lim,
            lim + 0.25,
            -lim - 0.25,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            vals.push(((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 4.0 * lim);
        }
        for &v in &vals {
            assert_eq!(clamp_sym(v, lim).to_bits(), v.clamp(-lim, lim).to_bits(), "clamp({v})");
        }
        assert!(clamp_sym(f64::NAN, lim).is_nan());
    }

    #[test]
    fn bad_components_are_named() {
        let ok = [1.0, 2.0, 3.0];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..3 {
                let mut v = ok;
                v[k] = bad;
                assert_eq!(WorldRay::new(v, ok), Err(RayError::NonFiniteOrigin), "origin {v:?}");
                assert_eq!(WorldRay::new(ok, v), Err(RayError::NonFiniteDirection), "dir {v:?}");
                assert_eq!(WorldRay::new(v, v), Err(RayError::NonFiniteOrigin), "both {v:?}");
            }
        }
        assert_eq!(WorldRay::new(ok, [0.0, -0.0, 0.0]), Err(RayError::ZeroDirection));
        let r = WorldRay::new([-0.0, 1e300, -1e-300], [-0.0, 1.0, f64::MAX]).unwrap();
        assert_eq!(r.origin()[0].to_bits(), 0.0f64.to_bits(), "-0.0 stored as +0.0");
        assert_eq!(r.dir()[2], f64::MAX);
    }

    #[test]
    fn far_and_infinite_plane_points_miss() {
        let n = ROOT_EDGE as f64;
        // Points on the main planes far outside the range, beyond the clamp
        // limit, and overflowing to infinity: each a miss, none a panic.
        for (o, d) in [
            ([-10.0, 5.0 * n, 0.5 * n], [1.0, 0.0, 0.0]),
            ([-10.0 * n, 0.5 * n, -1e300], [1.0, 0.0, -1e300]),
            ([-1e300, 0.5 * n, 0.5 * n], [1.0, 0.9, f64::MAX]),
            ([-1e308, 0.0, 0.0], [1.0, 1.0, 0.0]),
            ([-1e308, 0.5 * n, 0.0], [1.0, -1.0, 1.0]),
        ] {
            match IndexRay::from_float(o, d) {
                Ok(r) => assert!(r.misses(), "{o:?} {d:?}: {r:?}"),
                Err(e) => assert_eq!(e, RayError::DirectionTooSmall, "{o:?} {d:?}"),
            }
        }
        // Just inside and just outside the admitted range on the lower plane.
        let edge = |x: f64| IndexRay::from_float([0.5 * n, x, 0.5 * n], [0.0, 0.0, 1.0]).unwrap();
        assert!(!edge(2.0 * n).misses() && !edge(-n).misses());
        assert!(edge(2.0 * n + 1.0 / ONE as f64).misses() && edge(-n - 1.0 / ONE as f64).misses());
    }

    #[test]
    fn start_is_dropped_only_when_the_cube_lies_ahead() {
        let n = ROOT_EDGE as f64;
        // Outside, looking in: no start needed.
        let r = IndexRay::from_float([-100.0, 8000.0, 8000.0], [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(r.start(), None);
        // Inside: the start clips.
        let r = IndexRay::from_float([8000.0; 3], [1.0, 0.2, 0.1]).unwrap();
        assert!(r.start().is_some());
        // Outside, looking away, the line through the cube behind: clips.
        let r = IndexRay::from_float([n + 100.0, 8000.0, 8000.0], [1.0, 0.0, 0.0]).unwrap();
        assert!(r.start().is_some());
        // Beside the cube within its main slab, grazing a face from behind
        // within the slack: clips.
        let r = IndexRay::from_float([8000.0, n + 0.0005, 8000.0], [1.0, 0.0, 0.0]).unwrap();
        assert!(r.start().is_some());
        // Farther off: the line misses, nothing to clip.
        let r = IndexRay::from_float([8000.0, n + 1.0, 8000.0], [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(r.start(), None);
    }
}
