//! The sub-voxel surface channel: per boundary leaf, the surface's local
//! plane inside the cell, so that a ray's hit can lie on the surface rather
//! than on the cell's face.
//!
//! The plane of leaf `i` is `{x : n_i . (x - c) = o_i e}`, `c` the cell's
//! centre, `e` its edge, `n_i` the leaf's stored normal (the normal channel
//! is reused: with this channel the builder stores the fitted plane's normal
//! there), and `o_i` an offset in edges along it, stored in one byte
//! ([`SurfaceEncoding::Plane8`]): code 0 means "no plane" (the cell's entry
//! stays the hit, as without the channel), codes `1..=255` map linearly onto
//! `[-OFFSET_RANGE, OFFSET_RANGE]`, steps of 0.0068 edges. The solid side is
//! `n . (x - c) <= o e`.
//!
//! The plane is fitted by [`fit_plane`] to points of the source's own
//! surface in the cell (`Solid::surface_points`): the least-squares plane's
//! normal (when the points span a plane), then, after that normal is
//! quantised as the normal channel stores it, the offset halfway between the
//! points' extremes, so the largest distance of a point from the stored
//! plane (the *fitting error*, recorded per tree in [`SurfaceFit`]) is as
//! small as the stored normal allows.
//!
//! Not here: intersecting rays with the planes (see `octree-render`),
//! sampling surfaces (each `Solid`).

/// How the surface channel is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SurfaceEncoding {
    /// One byte per leaf: the plane's offset along the leaf's normal.
    Plane8,
}

impl SurfaceEncoding {
    /// Bytes per leaf.
    pub fn bytes(self) -> usize {
        1
    }
}

/// Largest offset of a plane that meets its cell, in edges: half the
/// cell's diagonal.
pub const OFFSET_RANGE: f64 = 0.866_025_403_784_438_6;

/// The code of "no plane": the hit is the cell's entry.
pub const NO_PLANE: u8 = 0;

/// The code of an offset `o` (edges), clamped into range. Never [`NO_PLANE`].
pub fn encode_offset(o: f64) -> u8 {
    let x = ((o / OFFSET_RANGE).clamp(-1.0, 1.0) + 1.0) * 127.0;
    (x.round() as u8).saturating_add(1)
}

/// The offset (edges) of code `c`; `None` for [`NO_PLANE`].
#[inline]
pub fn decode_offset(c: u8) -> Option<f64> {
    (c != NO_PLANE).then(|| ((c - 1) as f64 / 127.0 - 1.0) * OFFSET_RANGE)
}

/// How well the stored planes fit the source's surface, in edges of each
/// leaf's cell: the distance of the sampled surface points from the stored
/// plane (quantisation of the normal and the offset included).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceFit {
    /// Mean over the leaves with a plane of each leaf's largest distance.
    pub mean: f32,
    /// The largest distance over all leaves.
    pub max: f32,
    /// Leaves with a plane.
    pub planes: u64,
}

/// The stored surface channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Surfaces {
    /// One offset code per leaf ([`decode_offset`]).
    pub offsets: Vec<u8>,
    /// The fitting error of the planes.
    pub fit: SurfaceFit,
}

impl Surfaces {
    /// The encoding.
    pub fn encoding(&self) -> SurfaceEncoding {
        SurfaceEncoding::Plane8
    }

    /// Number of leaves covered.
    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }

    /// The offset (edges) of leaf `i`'s plane, `None` when it has none.
    ///
    /// # Panics
    /// If `i >= len()`.
    #[inline]
    pub fn offset(&self, i: usize) -> Option<f64> {
        decode_offset(self.offsets[i])
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.offsets.len()
    }
}

/// A plane fitted to surface points of one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneFit {
    /// Unit normal (outward).
    pub normal: [f64; 3],
    /// Offset from the cell's centre along `normal`, edges.
    pub offset: f64,
    /// Largest distance of a point from the plane, edges.
    pub error: f64,
}

/// Smallest spread of the points across their main direction, as a share
/// of the cell's edge, for their plane to be trusted over the source's
/// normal: points along one line leave the tilt open.
pub const MIN_SPREAD: f64 = 0.1;

/// The least-squares plane normal of `points` (world units) in a cell of
/// edge `edge`, oriented to agree with `hint`; `hint` itself when the
/// points do not span a plane (fewer than 3, or spread less than
/// [`MIN_SPREAD`] of the edge across their main direction). `None` for no
/// points.
pub fn fit_normal(points: &[[f64; 3]], hint: [f64; 3], edge: f64) -> Option<[f64; 3]> {
    if points.is_empty() {
        return None;
    }
    let hint = unit(hint).unwrap_or([0.0, 0.0, 1.0]);
    if points.len() < 3 {
        return Some(hint);
    }
    let n = points.len() as f64;
    let mut m = [0.0; 3];
    for p in points {
        for a in 0..3 {
            m[a] += p[a] / n;
        }
    }
    let mut cov = [[0.0; 3]; 3];
    for p in points {
        let d = [p[0] - m[0], p[1] - m[1], p[2] - m[2]];
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += d[i] * d[j];
            }
        }
    }
    let (vals, vecs) = jacobi3(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
    // Points along a line (or one point) leave the plane's tilt open: the
    // second eigenvalue is n times the variance across the main direction.
    let mid = vals[order[1]];
    if !(mid.is_finite() && (mid / n).sqrt() >= MIN_SPREAD * edge) {
        return Some(hint);
    }
    let v = [vecs[0][order[0]], vecs[1][order[0]], vecs[2][order[0]]];
    let v = unit(v)?;
    let s = if v[0] * hint[0] + v[1] * hint[1] + v[2] * hint[2] < 0.0 {
        -1.0
    } else {
        1.0
    };
    Some(v.map(|c| c * s))
}

/// The offset of the plane with unit normal `normal` through the middle of
/// `points` (world units) in the cell with centre `centre` and edge `edge`:
/// halfway between the points' extremes along the normal, so that the
/// largest distance of a point from it is smallest. `None` for no points.
pub fn fit_plane(points: &[[f64; 3]], normal: [f64; 3], centre: [f64; 3], edge: f64) -> Option<PlaneFit> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in points {
        let d = (0..3).map(|a| normal[a] * (p[a] - centre[a])).sum::<f64>() / edge;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    (lo <= hi).then(|| PlaneFit {
        normal,
        offset: (lo + hi) / 2.0,
        error: (hi - lo) / 2.0,
    })
}

fn unit(v: [f64; 3]) -> Option<[f64; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (l > 0.0 && l.is_finite()).then(|| v.map(|c| c / l))
}

/// Eigenvalues and eigenvectors (columns) of a symmetric 3x3 matrix by
/// cyclic Jacobi rotations.
fn jacobi3(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..32 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in v.iter_mut() {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

/// The axis-aligned lines a solid samples its surface along in a box: for
/// each axis, an `n x n` grid of lines across the box at the centres of an
/// `n x n` split of the other two axes. Yields `(axis, start, end)`.
pub fn sample_lines(min: [f64; 3], max: [f64; 3], n: usize) -> impl Iterator<Item = (usize, [f64; 3], [f64; 3])> {
    (0..3).flat_map(move |axis| {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        (0..n * n).map(move |k| {
            let (i, j) = (k % n, k / n);
            let mut s = min;
            s[u] = min[u] + (max[u] - min[u]) * (i as f64 + 0.5) / n as f64;
            s[v] = min[v] + (max[v] - min[v]) * (j as f64 + 0.5) / n as f64;
            let mut e = s;
            s[axis] = min[axis];
            e[axis] = max[axis];
            (axis, s, e)
        })
    })
}

/// Lines per side of [`sample_lines`]'s grid that the builder asks solids
/// for first: 4 x 4 lines along each axis, up to 96 points for a sphere.
pub const LINES: usize = 4;
/// The grid asked for when [`LINES`] finds fewer than [`MIN_POINTS`]
/// points (a surface that clips a corner of the cell).
pub const FINE_LINES: usize = 16;
/// Fewer points than this on the coarse lines: sample the fine ones.
pub const MIN_POINTS: usize = 12;

/// Append the points where the sphere (`centre`, `radius`) crosses the
/// sample lines of the box `b`, those for which `keep` holds.
pub fn sphere_points(
    b: &crate::Aabb,
    lines: usize,
    centre: [f64; 3],
    radius: f64,
    keep: impl Fn([f64; 3]) -> bool,
    out: &mut Vec<[f64; 3]>,
) {
    let r2 = radius * radius;
    for (axis, s, e) in sample_lines(b.min, b.max, lines) {
        let d2: f64 = (0..3).filter(|&k| k != axis).map(|k| (s[k] - centre[k]).powi(2)).sum();
        if d2 > r2 {
            continue;
        }
        let h = (r2 - d2).sqrt();
        for x in [centre[axis] - h, centre[axis] + h] {
            if x >= s[axis] && x <= e[axis] {
                let mut p = s;
                p[axis] = x;
                if keep(p) {
                    out.push(p);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_round_trip_within_half_a_step() {
        let step = 2.0 * OFFSET_RANGE / 254.0;
        for k in -1000..=1000 {
            let o = k as f64 / 1000.0 * OFFSET_RANGE;
            let c = encode_offset(o);
            assert_ne!(c, NO_PLANE);
            let back = decode_offset(c).unwrap();
            assert!((back - o).abs() <= step / 2.0 + 1e-12, "{o} -> {c} -> {back}");
        }
        assert_eq!(decode_offset(NO_PLANE), None);
        assert_eq!(decode_offset(encode_offset(5.0)), Some(OFFSET_RANGE));
    }

    #[test]
    fn a_tilted_plane_is_found() {
        let n = unit([0.3, -0.5, 0.8]).unwrap();
        let c = [1.0, 2.0, 3.0];
        // Points on the plane n.(x - c) = 0.1 through a unit cell.
        let mut pts = Vec::new();
        for (_, s, e) in sample_lines([0.5, 1.5, 2.5], [1.5, 2.5, 3.5], 4) {
            // Solve n.(s + t (e - s) - c) = 0.1 for t.
            let ns: f64 = (0..3).map(|a| n[a] * (s[a] - c[a])).sum();
            let nd: f64 = (0..3).map(|a| n[a] * (e[a] - s[a])).sum();
            if nd.abs() > 1e-9 {
                let t = (0.1 - ns) / nd;
                if (0.0..=1.0).contains(&t) {
                    pts.push([0, 1, 2].map(|a| s[a] + t * (e[a] - s[a])));
                }
            }
        }
        assert!(pts.len() > 10);
        let got = fit_normal(&pts, [0.0, 0.0, 1.0], 1.0).unwrap();
        for a in 0..3 {
            assert!((got[a] - n[a]).abs() < 1e-9, "{got:?} vs {n:?}");
        }
        let f = fit_plane(&pts, got, c, 1.0).unwrap();
        assert!((f.offset - 0.1).abs() < 1e-9 && f.error < 1e-9, "{f:?}");
        // Two points leave the tilt open: the hint is kept.
        assert_eq!(fit_normal(&pts[..2], [0.0, 2.0, 0.0], 1.0), Some([0.0, 1.0, 0.0]));
        assert_eq!(fit_normal(&[], [0.0, 2.0, 0.0], 1.0), None);
        // Points along one line (a sliver of surface): the hint.
        let line: Vec<[f64; 3]> = (0..8)
            .map(|k| [0.1, 0.2 + 1e-4 * (k * k) as f64, k as f64 / 8.0])
            .collect();
        assert_eq!(fit_normal(&line, [1.0, 0.0, 0.0], 1.0), Some([1.0, 0.0, 0.0]));
    }
}
