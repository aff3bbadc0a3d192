//! Comparing two frames of the same size: differing pixels, PSNR, the
//! largest channel difference, and hit-leaf mismatches when both frames
//! kept their ids. Used by `--verify`, the direct-renderer comparison and
//! the golden tests.
//!
//! Not here: deciding what difference is acceptable (the caller's test).

use serde::Serialize;

use crate::error::{RenderError, RenderErrorKind};
use crate::render::RenderedFrame;

/// How two frames differ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Pixels compared.
    pub pixels: u64,
    /// Pixels whose colour differs in any channel.
    pub differing: u64,
    /// `differing` as a percentage of `pixels`.
    pub differing_pct: f64,
    /// Peak signal-to-noise ratio over all channels, dB (`None` when the
    /// images are identical: infinite).
    pub psnr_db: Option<f64>,
    /// Largest absolute difference of one channel.
    pub max_channel_diff: u8,
    /// Pixels whose hit leaf differs, when both frames have ids.
    pub leaf_mismatches: Option<u64>,
    /// `leaf_mismatches` as a percentage of `pixels`.
    pub leaf_mismatch_pct: Option<f64>,
    /// Pixels where one frame hits and the other misses, when both have ids.
    pub hit_miss_mismatches: Option<u64>,
    /// Largest difference of the hit distance where both frames hit, in
    /// voxels of the tree's depth (see [`Comparison::with_depth_error`]).
    pub depth_error_max_voxels: Option<f64>,
    /// Median of the same.
    pub depth_error_p50_voxels: Option<f64>,
    /// 99th percentile of the same.
    pub depth_error_p99_voxels: Option<f64>,
}

impl Comparison {
    /// Add the depth error of `a` against `b` (both need depth buffers),
    /// with `voxel` the edge of one voxel in world units.
    pub fn with_depth_error(mut self, a: &RenderedFrame, b: &RenderedFrame, voxel: f64) -> Comparison {
        if let (Some(da), Some(db)) = (&a.depth, &b.depth) {
            let mut errs: Vec<f64> = da
                .iter()
                .zip(db)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (*x as f64 - *y as f64).abs() / voxel)
                .collect();
            errs.sort_unstable_by(f64::total_cmp);
            if let Some(&max) = errs.last() {
                self.depth_error_max_voxels = Some(max);
                // The nearest-rank percentile: the smallest error at least a
                // fraction `p` of the pixels reach.
                let rank = |p: f64| errs[((errs.len() as f64 * p).ceil() as usize).clamp(1, errs.len()) - 1];
                self.depth_error_p50_voxels = Some(rank(0.5));
                self.depth_error_p99_voxels = Some(rank(0.99));
            }
        }
        self
    }
}

/// Compare `a` against `b`.
///
/// # Errors
/// `RenderErrorKind::Mismatch` when the sizes differ.
pub fn compare(a: &RenderedFrame, b: &RenderedFrame) -> Result<Comparison, RenderError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(RenderError::new(RenderErrorKind::Mismatch(format!(
            "{}x{} against {}x{}",
            a.width, a.height, b.width, b.height
        ))));
    }
    Ok(compare_rgb(&a.rgb, &b.rgb, a.ids.as_deref(), b.ids.as_deref()))
}

/// Compare two RGB8 buffers of equal length (and optional id buffers).
pub fn compare_rgb(a: &[u8], b: &[u8], ids_a: Option<&[u32]>, ids_b: Option<&[u32]>) -> Comparison {
    let pixels = (a.len().min(b.len()) / 3) as u64;
    let mut differing = 0u64;
    let mut sq = 0u64;
    let mut max = 0u8;
    for (pa, pb) in a.chunks_exact(3).zip(b.chunks_exact(3)) {
        let mut diff = false;
        for k in 0..3 {
            let d = pa[k].abs_diff(pb[k]);
            max = max.max(d);
            sq += d as u64 * d as u64;
            diff |= d != 0;
        }
        differing += diff as u64;
    }
    let psnr_db = (sq > 0).then(|| {
        let mse = sq as f64 / (3 * pixels.max(1)) as f64;
        10.0 * (255.0f64 * 255.0 / mse).log10()
    });
    let leaf_mismatches = match (ids_a, ids_b) {
        (Some(x), Some(y)) => Some(x.iter().zip(y).filter(|(p, q)| p != q).count() as u64),
        _ => None,
    };
    let hit_miss_mismatches = match (ids_a, ids_b) {
        (Some(x), Some(y)) => Some(
            x.iter()
                .zip(y)
                .filter(|(p, q)| (**p == crate::MISS) != (**q == crate::MISS))
                .count() as u64,
        ),
        _ => None,
    };
    let leaf_mismatch_pct = leaf_mismatches.map(|n| {
        if pixels == 0 {
            0.0
        } else {
            100.0 * n as f64 / pixels as f64
        }
    });
    Comparison {
        pixels,
        differing,
        differing_pct: if pixels == 0 {
            0.0
        } else {
            100.0 * differing as f64 / pixels as f64
        },
        psnr_db,
        max_channel_diff: max,
        leaf_mismatches,
        leaf_mismatch_pct,
        hit_miss_mismatches,
        depth_error_max_voxels: None,
        depth_error_p50_voxels: None,
        depth_error_p99_voxels: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_psnr() {
        let a = vec![10u8, 10, 10, 0, 0, 0];
        let mut b = a.clone();
        let same = compare_rgb(&a, &b, Some(&[1, 2]), Some(&[1, 2]));
        assert_eq!((same.differing, same.psnr_db, same.leaf_mismatches), (0, None, Some(0)));
        b[4] = 5;
        let c = compare_rgb(&a, &b, Some(&[1, 2]), Some(&[1, 3]));
        assert_eq!(c.differing, 1);
        assert_eq!(c.differing_pct, 50.0);
        assert_eq!(c.max_channel_diff, 5);
        assert_eq!(c.leaf_mismatches, Some(1));
        // MSE = 25 / 6.
        let want = 10.0 * (255.0f64 * 255.0 * 6.0 / 25.0).log10();
        assert!((c.psnr_db.unwrap() - want).abs() < 1e-9);
    }
}
