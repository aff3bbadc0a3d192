//! The `.oct` file format: a [`Tree`] to and from bytes, and atomic saving
//! and loading of files.
//!
//! One module per layer, each using only those after it: this front door
//! (a tree to bytes and files, and back, whichever container the bytes
//! hold); `progressive` (the pyramid of levels, `docs/FORMAT.md` section 9),
//! built of `v1` images (the version-1 codec, sections 1 to 8); `bytes`
//! (the bounds-checked reader and CRC-32) and `file` (atomic writes) under
//! both. No module imports one above it.
//!
//! Not here: which files a program reads or where it keeps them (the caller
//! picks the path); memory mapping.

use std::fs;
use std::path::Path;

use crate::error::Error;
use crate::tree::Tree;

mod bytes;
mod file;
pub mod progressive;
mod v1;

pub use bytes::crc32;
pub use v1::{FORMAT_VERSION, HEADER_LEN, MAGIC, MAX_DECODED_BYTES, MAX_EXPANSION, SECTION_HEADER_LEN, ZSTD_LEVEL};

pub use file::write_atomic;
use v1::{decode, encode};

impl Tree {
    /// The tree as an `.oct` file (`docs/FORMAT.md`), compressed at
    /// [`ZSTD_LEVEL`]. The bytes depend only on the tree: equal trees give
    /// equal bytes.
    ///
    /// # Panics
    /// Only if zstd fails on an in-memory buffer (out of memory).
    pub fn to_bytes(&self) -> Vec<u8> {
        encode(self, ZSTD_LEVEL)
    }

    /// A tree from the bytes of an `.oct` file, validated completely.
    ///
    /// Memory: at most the decoded size of the sections (bounded by
    /// [`MAX_DECODED_BYTES`] and by [`MAX_EXPANSION`] times the input length)
    /// plus the tree itself.
    ///
    /// # Errors
    /// [`ErrorKind::NotOct`] for a wrong magic, [`ErrorKind::Version`] for an
    /// unknown version, [`ErrorKind::Truncated`] for bytes that end early,
    /// [`ErrorKind::Checksum`] for a header or section whose CRC does not
    /// match, [`ErrorKind::Corrupt`] for any field or structure that cannot
    /// be right (trailing bytes, lengths that disagree with the header, bad
    /// zstd data, broken tree invariants).
    pub fn from_bytes(bytes: &[u8]) -> Result<Tree, Error> {
        if progressive::is_progressive(bytes) {
            // A progressive file (`progressive`): its last level is the tree.
            return progressive::last_level(bytes);
        }
        decode(bytes)
    }

    /// Write the tree to `path` atomically: the bytes go to a new temporary
    /// file in the same folder, which is flushed to disk (`fsync`) and then
    /// renamed over `path`. On failure the temporary file is removed and
    /// whatever was at `path` is untouched. Returns the bytes written.
    ///
    /// # Errors
    /// [`ErrorKind::Io`], with [`Error::path`] naming `path`.
    pub fn save(&self, path: &Path) -> Result<u64, Error> {
        let bytes = self.to_bytes();
        write_atomic(path, &bytes).map_err(|e| Error::from(e).with_path(path))?;
        Ok(bytes.len() as u64)
    }

    /// Read and validate the `.oct` file at `path`.
    ///
    /// # Errors
    /// [`ErrorKind::Io`] if the file cannot be read, or any error of
    /// [`Tree::from_bytes`]; either way [`Error::path`] names `path`.
    pub fn load(path: &Path) -> Result<Tree, Error> {
        let bytes = fs::read(path).map_err(|e| Error::from(e).with_path(path))?;
        Tree::from_bytes(&bytes).map_err(|e| e.with_path(path))
    }
}
