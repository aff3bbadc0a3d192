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
