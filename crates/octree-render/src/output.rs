//! Writing frames: RGB8 PNG, and the raw per-pixel buffers used for
//! checking. Every write goes to a temporary file in the target's folder and
//! is renamed over the target only when complete, so a reader never sees a
//! half-written file.
//!
//! Raw formats (no header; the image size comes from the command that wrote
//! them; row-major from the top-left pixel):
//! - depth: one little-endian `f32` per pixel, the hit distance from the eye
//!   in world units, `+inf` for a miss;
//! - ids: one little-endian `u32` per pixel, the hit leaf index, `u32::MAX`
//!   for a miss.
//!
//! Not here: reading images back (only tests do that).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use image::{ExtendedColorType, ImageEncoder};

use crate::error::{RenderError, RenderErrorKind};

/// Distinguishes temporary files of concurrent writes within one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `path` atomically: `fill` writes the content to a temporary file in
/// the same folder, which is then flushed, synced and renamed over `path`.
/// On any error the temporary file is removed and `path` is untouched.
///
/// # Errors
/// `RenderErrorKind::Io` naming `path`, or whatever `fill` returns.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), RenderError>,
) -> Result<(), RenderError> {
    let tmp = temp_path(path);
    let res = (|| {
        let file = File::create(&tmp).map_err(|e| RenderError::io(path, e))?;
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| RenderError::io(path, e.into_error()))?;
        file.sync_all().map_err(|e| RenderError::io(path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| RenderError::io(path, e))
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Write an RGB8 image (`3 * width * height` bytes, row-major from the top)
/// as PNG.
///
/// # Errors
/// `RenderErrorKind::Io` or `Encode` naming `path`.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), RenderError> {
    write_atomic(path, |w| {
        image::codecs::png::PngEncoder::new(w)
            .write_image(rgb, width, height, ExtendedColorType::Rgb8)
            .map_err(|e| {
                RenderError::new(RenderErrorKind::Encode {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })
            })
    })
}

/// Write per-pixel hit distances as raw little-endian `f32` (see the module
/// docs).
///
/// # Errors
/// `RenderErrorKind::Io` naming `path`.
pub fn write_depth(path: &Path, depth: &[f32]) -> Result<(), RenderError> {
    write_atomic(path, |w| {
        for d in depth {
            w.write_all(&d.to_le_bytes()).map_err(|e| RenderError::io(path, e))?;
        }
        Ok(())
    })
}

/// Write per-pixel hit leaf ids as raw little-endian `u32` (see the module
/// docs).
///
/// # Errors
/// `RenderErrorKind::Io` naming `path`.
pub fn write_ids(path: &Path, ids: &[u32]) -> Result<(), RenderError> {
    write_atomic(path, |w| {
        for i in ids {
            w.write_all(&i.to_le_bytes()).map_err(|e| RenderError::io(path, e))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("octree-render-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("ids.raw");
        write_ids(&p, &[1, u32::MAX]).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), vec![1, 0, 0, 0, 255, 255, 255, 255]);
        write_depth(&p, &[1.5]).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), 1.5f32.to_le_bytes().to_vec());
        write_png(&dir.join("a.png"), 2, 1, &[255, 0, 0, 0, 255, 0]).unwrap();
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        // A failing write leaves the old file alone.
        let err = write_atomic(&p, |_| Err(RenderError::new(RenderErrorKind::Options("boom".into()))));
        assert!(err.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), 1.5f32.to_le_bytes().to_vec());
        assert!(write_png(&dir.join("no/such/dir.png"), 1, 1, &[0, 0, 0]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
