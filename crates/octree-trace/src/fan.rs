//! A fan of rays from one origin (a pinhole camera's pixel rays), made
//! [`FAN_LANES`] at a time: each direction normalised and turned into its
//! [`IndexRay`] with the same IEEE operations, in the same order, as one ray
//! at a time ([`fan_one`]), so every ray is the same bit for bit; on the
//! SIMD paths (`Simd`) the lanes' divisions and square roots run side by
//! side. A lane whose input is not a clean ray (non-finite, zero, a
//! parameter that overflows) is made by [`fan_one`] instead, which gives
//! the single conversion's answer, error included.

use crate::ray::{IndexRay, ONE, RayError, START_SLACK};
use crate::{Simd, integer};
use octree_core::ROOT_EDGE;

/// Rays per step of [`fan`].
pub const FAN_LANES: usize = 8;

/// One ray of a fan: `unit = d / |d|` (`|d|` the square root of `x x + y y
/// + z z`, each component divided by it, `-0.0` made `+0.0`), and the
/// integer-frame ray from `eye` along `unit * scale`
/// ([`IndexRay::from_float`]).
#[inline]
pub fn fan_one(eye: [f64; 3], scale: f64, d: [f64; 3]) -> ([f64; 3], Result<IndexRay, RayError>) {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let unit = [d[0] / len + 0.0, d[1] / len + 0.0, d[2] / len + 0.0];
    let ray = IndexRay::from_float(eye, [unit[0] * scale, unit[1] * scale, unit[2] * scale]);
    (unit, ray)
}

/// [`fan_one`] of every direction of `dirs` (`units[i]`, `rays[i]` for
/// `dirs[i]`), on the path `simd`, bit for bit the same on every path.
///
/// # Panics
/// If this CPU lacks `simd`, or `units` or `rays` differ from `dirs` in
/// length.
pub fn fan(
    simd: Simd,
    eye: [f64; 3],
    scale: f64,
    dirs: &[[f64; 3]],
    units: &mut [[f64; 3]],
    rays: &mut [Result<IndexRay, RayError>],
) {
    assert!(
        units.len() == dirs.len() && rays.len() == dirs.len(),
        "one unit direction and one ray per direction"
    );
    integer::fan_on(simd, eye, scale, dirs, units, rays);
}

/// The portable form of [`fan`] (also the body the SIMD paths compile with
/// their instructions): whole steps of [`FAN_LANES`] as lanes, the rest one
/// at a time.
#[inline(always)]
pub(crate) fn fan_portable(
    eye: [f64; 3],
    scale: f64,
    dirs: &[[f64; 3]],
    units: &mut [[f64; 3]],
    rays: &mut [Result<IndexRay, RayError>],
) {
    let whole = dirs.len() / FAN_LANES * FAN_LANES;
    for ((d, u), r) in dirs[..whole]
        .chunks_exact(FAN_LANES)
        .zip(units[..whole].chunks_exact_mut(FAN_LANES))
        .zip(rays[..whole].chunks_exact_mut(FAN_LANES))
    {
        lanes(eye, scale, d, u, r);
    }
    for i in whole..dirs.len() {
        (units[i], rays[i]) = fan_one(eye, scale, dirs[i]);
    }
}

/// `a` where `m`, else `b`.
#[inline(always)]
fn pick(m: bool, a: f64, b: f64) -> f64 {
    if m { a } else { b }
}

/// `IndexRay::from_valid`'s `fix`: a point to ticks, clamped to `lim`
/// (at most `2^31`), rounded half away from zero: `round_i64`'s answer, by
/// operations that stay in vector registers (a truncation, and the integer
/// read off the bits of `t + 1.5 * 2^52`, exact for `|t| < 2^51`) where
/// `round_i64`'s saturating conversion is one scalar instruction a lane.
#[inline(always)]
fn fix(x: f64, lim: f64) -> i64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    let x = x * ONE as f64;
    let x = if x > lim {
        lim
    } else if x < -lim {
        -lim
    } else {
        x
    };
    let t = x.trunc();
    let f = x - t;
    let ti = ((t + MAGIC).to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
    ti + (f >= 0.5) as i64 - (f <= -0.5) as i64
}

/// One step of [`FAN_LANES`] rays; each lane the arithmetic of
/// [`fan_one`], written lane by lane over arrays so that the compiler keeps
/// the lanes side by side (explicit loops: closures are not inlined into a
/// path's entry, see the packet kernel).
#[inline(always)]
fn lanes(eye: [f64; 3], scale: f64, d: &[[f64; 3]], units: &mut [[f64; 3]], rays: &mut [Result<IndexRay, RayError>]) {
    const L: usize = FAN_LANES;
    let n = ROOT_EDGE as f64;
    let lim = 3.0 * n * ONE as f64;
    let (lo, hi) = (-START_SLACK, n + START_SLACK);
    let o = [eye[0] + 0.0, eye[1] + 0.0, eye[2] + 0.0];
    let o_ok = (o[0] * 0.0 + o[1] * 0.0 + o[2] * 0.0) == 0.0;
    let mut u = [[0.0f64; L]; 3];
    let mut w = [[0.0f64; L]; 3];
    for i in 0..L {
        let len = (d[i][0] * d[i][0] + d[i][1] * d[i][1] + d[i][2] * d[i][2]).sqrt();
        for a in 0..3 {
            u[a][i] = d[i][a] / len + 0.0;
            w[a][i] = u[a][i] * scale + 0.0;
        }
    }
    let mut clean = [false; L];
    let mut main = [0u8; L];
    let mut pts = [[0i64; L]; 4];
    let mut start = [0i64; L];
    let mut behind = [false; L];
    let mut octant = [0u8; L];
    for i in 0..L {
        let (x, y, z) = (w[0][i], w[1][i], w[2][i]);
        let finite = (x * 0.0 + y * 0.0 + z * 0.0) == 0.0;
        let nonzero = !((x == 0.0) & (y == 0.0) & (z == 0.0));
        let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
        let m0 = (ax >= ay) & (ax >= az);
        let m1 = !m0 & (ay >= az);
        main[i] = if m0 {
            0
        } else if m1 {
            1
        } else {
            2
        };
        // The main axis's and the other two's (increasing order) components.
        let dm = pick(m0, x, pick(m1, y, z));
        let om = pick(m0, o[0], pick(m1, o[1], o[2]));
        let du = pick(m0, y, x);
        let ou = pick(m0, o[1], o[0]);
        let dv = pick(m0 | m1, z, y);
        let ov = pick(m0 | m1, o[2], o[1]);
        let s0 = (0.0 - om) / dm;
        let s1 = (n - om) / dm;
        clean[i] = o_ok & finite & nonzero & s0.is_finite() & s1.is_finite();
        pts[0][i] = fix(ou + du * s0, lim);
        pts[1][i] = fix(ov + dv * s0, lim);
        pts[2][i] = fix(ou + du * s1, lim);
        pts[3][i] = fix(ov + dv * s1, lim);
        start[i] = fix(om, 2.0 * lim);
        octant[i] = ((x < 0.0) as u8) << 2 | ((y < 0.0) as u8) << 1 | (z < 0.0) as u8;
        // `behind_meets_cube` without branches: the same test, axis by axis.
        let dd = [x, y, z];
        let mut early = false;
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for a in 0..3 {
            early |= ((o[a] < lo) & (dd[a] >= 0.0)) | ((o[a] > hi) & (dd[a] <= 0.0));
            let p = (lo - o[a]) / dd[a];
            let q = (hi - o[a]) / dd[a];
            let zero = dd[a] == 0.0;
            t0 = t0.max(pick(zero, f64::NEG_INFINITY, p.min(q)));
            t1 = t1.min(pick(zero, f64::INFINITY, p.max(q)));
        }
        behind[i] = !early & (t0 <= t1) & (t0 <= 0.0);
    }
    for i in 0..L {
        units[i] = [u[0][i], u[1][i], u[2][i]];
        let dir = [w[0][i], w[1][i], w[2][i]];
        if !clean[i] {
            rays[i] = IndexRay::from_float(eye, dir);
            continue;
        }
        let mut r = IndexRay {
            main: main[i],
            octant: octant[i],
            lower: [pts[0][i], pts[1][i]],
            upper: [pts[2][i], pts[3][i]],
            start: behind[i].then_some(start[i]),
            misses: false,
            origin: o,
            dir,
        };
        r.misses = !r.in_range();
        rays[i] = Ok(r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `fix` rounds half away from zero, as `f64::round`, on halves, near
    /// halves, integers, both signs and the clamp's ends.
    #[test]
    fn fix_rounds_as_round() {
        let lim = 3.0 * ROOT_EDGE as f64 * ONE as f64;
        let tick = 1.0 / ONE as f64;
        let mut xs = vec![0.0, -0.0, 0.5 * tick, -0.5 * tick, 1e300, -1e300, lim, -lim];
        for k in [0.0, 1.0, 2.0, 3.0, 7.0, 4096.0, 16383.0, 16384.0, 49151.0] {
            for f in [0.0, 0.25, 0.5, 0.75] {
                for s in [1.0, -1.0] {
                    let x = s * (k + f * tick);
                    xs.extend([
                        x,
                        f64::from_bits(x.to_bits() + 1),
                        f64::from_bits(x.to_bits().max(1) - 1),
                    ]);
                }
            }
        }
        // NaN is never a clean lane's point (those lanes are made one by one).
        for x in xs.into_iter().filter(|x| !x.is_nan()) {
            let want = (x * ONE as f64).clamp(-lim, lim).round() as i64;
            assert_eq!(fix(x, lim), want, "x = {x:e}");
        }
    }
}
