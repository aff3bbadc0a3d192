//! The *blobs* field: three Gaussian blobs on a wavy layer, the isosurface
//! the peer benchmark (`benches/peers`) and the sub-voxel surface work
//! measure on (issue 12's "iso512" scene).
//!
//! `f(p) = sum_i A_i exp(-|p - c_i|^2 / (2 s_i^2)) + 0.5 sin(pi (h(x, y) - z))`,
//! `h = 0.55 + 0.04 sin(6 pi x) sin(6 pi y)`, on world `[0, 1]^3`, z up, with
//! the centres, widths and amplitudes of [`BLOBS`]; solid where `f > 0.4`
//! ([`BLOBS_ISO`]). [`blobs`] samples it at `(i, j, k) / n` and forces the
//! outermost layer of samples to `BLOBS_ISO - 1` so that the surface is
//! closed inside the grid.
//!
//! Not here: the isosurface solid itself (see [`crate::field`]).

use crate::field::Grid;

/// `(centre, width s, amplitude A)` of each blob.
pub const BLOBS: [([f64; 3], f64, f64); 3] = [
    ([0.32, 0.35, 0.45], 0.12, 0.9),
    ([0.66, 0.50, 0.62], 0.14, 0.9),
    ([0.45, 0.72, 0.40], 0.10, 1.0),
];

/// The isovalue: solid where `f > BLOBS_ISO`.
pub const BLOBS_ISO: f64 = 0.4;

/// The analytic field at world point `p`.
pub fn blobs_value(p: [f64; 3]) -> f64 {
    use std::f64::consts::PI;
    let mut f = 0.0;
    for (c, s, a) in BLOBS {
        let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
        f += a * (-d2 / (2.0 * s * s)).exp();
    }
    let h = 0.55 + 0.04 * (6.0 * PI * p[0]).sin() * (6.0 * PI * p[1]).sin();
    f + 0.5 * (PI * (h - p[2])).sin()
}

/// The field sampled on an `n x n x n` grid at `(i, j, k) / n` (spacing
/// `1 / n`, origin 0), the outermost layer set to `BLOBS_ISO - 1`. O(n^3),
/// about 4 s for `n = 512` on one core.
///
/// # Panics
/// If `n < 3`.
pub fn blobs(n: usize) -> Grid {
    assert!(n >= 3, "the blobs grid needs an interior sample");
    let h = 1.0 / n as f64;
    let mut v = Vec::with_capacity(n * n * n);
    let edge = |i: usize| i == 0 || i == n - 1;
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let f = if edge(x) || edge(y) || edge(z) {
                    BLOBS_ISO - 1.0
                } else {
                    blobs_value([x as f64 * h, y as f64 * h, z as f64 * h])
                };
                v.push(f as f32);
            }
        }
    }
    Grid::new([n; 3], [0.0; 3], [h; 3], v, "<blobs>").expect("the blobs grid is valid by construction")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{IsoOptions, Isosurface};

    #[test]
    fn blobs_are_solid_and_the_border_is_not() {
        // The first blob's centre lies under the layer and inside the blob.
        assert!(blobs_value(BLOBS[0].0) > BLOBS_ISO);
        // High above the layer, far from the blobs: empty.
        assert!(blobs_value([0.9, 0.1, 0.95]) < BLOBS_ISO);
        let g = blobs(16);
        assert_eq!(g.values()[0], (BLOBS_ISO - 1.0) as f32);
        let s = Isosurface::new(&g, &IsoOptions::above(BLOBS_ISO), "<blobs>").unwrap();
        crate::testing::check_conservative(&s, |p| s.contains(p), 4, 3);
    }
}
