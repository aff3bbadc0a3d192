//! A synthetic CT phantom: a torso of soft tissue with lungs, a heart, a
//! segmented spine, ribs and a sternum, in Hounsfield units.
//!
//! It is made by code, not measured: no registry package we can reach ships
//! a multi-slice CT volume (see `fixtures/SOURCES.md`). Edges are
//! anti-aliased over one voxel (partial-volume blur, as a scanner gives), so
//! isosurfaces come out smooth.
//!
//! Not here: noise, beam hardening, or any claim of anatomical accuracy.

use crate::field::Grid;

/// Hounsfield units of air.
pub const HU_AIR: f32 = -1000.0;
/// Hounsfield units of lung tissue.
pub const HU_LUNG: f32 = -850.0;
/// Hounsfield units of fat.
pub const HU_FAT: f32 = -100.0;
/// Hounsfield units of soft tissue (muscle).
pub const HU_SOFT: f32 = 40.0;
/// Hounsfield units of blood (heart).
pub const HU_BLOOD: f32 = 60.0;
/// Hounsfield units of intervertebral discs.
pub const HU_DISC: f32 = 90.0;
/// Hounsfield units of bone.
pub const HU_BONE: f32 = 700.0;

/// Edge of the phantom's field of view, millimetres (a cube centred on 0).
pub const FIELD_OF_VIEW_MM: f64 = 320.0;

/// A shape with a signed distance (approximate, millimetres; negative
/// inside) and the tissue it is made of.
struct Shape {
    sd: fn([f64; 3]) -> f64,
    hu: f32,
}

/// Approximate signed distance to an axis-aligned ellipsoid.
fn ellipsoid(p: [f64; 3], c: [f64; 3], r: [f64; 3]) -> f64 {
    let q = [0, 1, 2].map(|a| (p[a] - c[a]) / r[a]);
    let k = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
    (k - 1.0) * r.iter().cloned().fold(f64::INFINITY, f64::min)
}

fn body(p: [f64; 3]) -> f64 {
    // An elliptic cylinder with rounded ends: the max of an ellipse in XY
    // and a slab in Z, softened.
    let k = ((p[0] / 150.0).powi(2) + (p[1] / 100.0).powi(2)).sqrt();
    let e = (k - 1.0) * 100.0;
    let slab = p[2].abs() - 140.0;
    e.max(slab)
}

fn fat_free(p: [f64; 3]) -> f64 {
    // Muscle inside a 10 mm layer of subcutaneous fat.
    body(p) + 10.0
}

fn lung_l(p: [f64; 3]) -> f64 {
    ellipsoid(p, [-62.0, -5.0, 40.0], [48.0, 62.0, 95.0])
}

fn lung_r(p: [f64; 3]) -> f64 {
    ellipsoid(p, [62.0, -5.0, 40.0], [48.0, 62.0, 95.0])
}

fn heart(p: [f64; 3]) -> f64 {
    ellipsoid(p, [-12.0, -30.0, 10.0], [42.0, 36.0, 48.0])
}

/// Vertebral bodies: a column of short cylinders (radius 18 mm) behind the
/// heart, 26 mm tall with 6 mm gaps for the discs, plus spinous processes.
fn vertebrae(p: [f64; 3]) -> f64 {
    let (cx, cy) = (0.0, 62.0);
    let r = ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt() - 18.0;
    let period = 32.0;
    let local = (p[2] + 140.0).rem_euclid(period) - period / 2.0;
    let seg = local.abs() - 13.0;
    let column = r.max(seg).max(p[2].abs() - 138.0);
    let process = ellipsoid([p[0], p[1], local], [0.0, 92.0, 0.0], [5.0, 14.0, 9.0]).max(p[2].abs() - 138.0);
    column.min(process)
}

fn discs(p: [f64; 3]) -> f64 {
    let r = (p[0].powi(2) + (p[1] - 62.0).powi(2)).sqrt() - 16.0;
    r.max(p[2].abs() - 136.0)
}

/// Ribs: elliptic tubes (radius 5 mm) around the chest at seven heights,
/// open at the front.
fn ribs(p: [f64; 3]) -> f64 {
    let mut best = f64::INFINITY;
    for k in 0..7 {
        let z0 = -45.0 + 22.0 * k as f64;
        let (a, b) = (128.0 - 3.0 * k as f64, 84.0 - 2.0 * k as f64);
        let q = (p[0] / a, (p[1] - 5.0) / b);
        let len = (q.0 * q.0 + q.1 * q.1).sqrt();
        let d_xy = (len - 1.0) * (a + b) * 0.5;
        let d = (d_xy * d_xy + (p[2] - z0).powi(2)).sqrt() - 5.0;
        // Open at the front (negative y), where the cartilage would be.
        let front_gap = -(p[1] + 60.0);
        best = best.min(d.max(front_gap));
    }
    best
}

fn sternum(p: [f64; 3]) -> f64 {
    ellipsoid(p, [0.0, -88.0, 40.0], [14.0, 6.0, 80.0])
}

/// Tissues painted in order, each over what is already there.
const SHAPES: &[Shape] = &[
    Shape { sd: body, hu: HU_FAT },
    Shape {
        sd: fat_free,
        hu: HU_SOFT,
    },
    Shape {
        sd: lung_l,
        hu: HU_LUNG,
    },
    Shape {
        sd: lung_r,
        hu: HU_LUNG,
    },
    Shape {
        sd: heart,
        hu: HU_BLOOD,
    },
    Shape { sd: discs, hu: HU_DISC },
    Shape {
        sd: vertebrae,
        hu: HU_BONE,
    },
    Shape { sd: ribs, hu: HU_BONE },
    Shape {
        sd: sternum,
        hu: HU_BONE,
    },
];

/// The phantom's Hounsfield value at `p` (millimetres) with edges blurred
/// over `blur` millimetres.
pub fn hounsfield(p: [f64; 3], blur: f64) -> f32 {
    let mut v = HU_AIR;
    for s in SHAPES {
        let occ = (0.5 - (s.sd)(p) / blur).clamp(0.0, 1.0) as f32;
        v += (s.hu - v) * occ;
    }
    v
}

/// The phantom sampled on an `n x n x n` grid covering the field of view
/// ([`FIELD_OF_VIEW_MM`], centred on the origin), in Hounsfield units.
/// O(n^3).
///
/// # Panics
/// If `n < 2`.
pub fn ct_phantom(n: usize) -> Grid {
    assert!(n >= 2, "a phantom needs at least 2 samples per axis");
    let h = FIELD_OF_VIEW_MM / (n - 1) as f64;
    let o = -FIELD_OF_VIEW_MM / 2.0;
    let mut v = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                v.push(hounsfield([o + x as f64 * h, o + y as f64 * h, o + z as f64 * h], h));
            }
        }
    }
    Grid::new([n; 3], [o; 3], [h; 3], v, "<ct phantom>").expect("the phantom grid is valid by construction")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{IsoOptions, Isosurface};

    #[test]
    fn tissues_where_expected() {
        assert_eq!(hounsfield([0.0, 0.0, 200.0], 1.0), HU_AIR);
        assert_eq!(hounsfield([-62.0, -5.0, 40.0], 1.0), HU_LUNG);
        assert_eq!(hounsfield([0.0, 62.0, 0.0], 1.0), HU_BONE);
        assert_eq!(hounsfield([120.0, 0.0, -100.0], 1.0), HU_SOFT);
    }

    #[test]
    fn bone_isosurface_is_conservative() {
        let g = ct_phantom(24);
        let (lo, hi) = g.range();
        assert!(lo <= -999.0 && hi >= 300.0, "{lo}..{hi}");
        let s = Isosurface::new(&g, &IsoOptions::above(-300.0), "<ct>").unwrap();
        crate::testing::check_conservative(&s, |p| s.contains(p), 4, 3);
    }
}
