//! Progressive `.oct` files: the tree stored as a pyramid of levels, so
//! that a prefix of the file is a valid coarser tree and loading to a depth
//! reads only that prefix (`docs/FORMAT.md`, section 9).
//!
//! Layout: a 24-byte index header (magic `\x89OCP\r\n\x1a\n`, version,
//! level count), one 16-byte index entry per level (its depth and byte
//! length), the index's CRC-32, then the levels back to back in increasing
//! depth, each a complete version-1 `.oct` image of the tree truncated to
//! that depth (`Tree::truncated`, with node aggregates). The last level is
//! the whole tree. Every level goes through the version-1 reader, so it is
//! validated completely; nothing here trusts a length it has not checked
//! against the index and the file size.
//!
//! The price is disk: a level holds its coarser levels' nodes again; on
//! the molecule the file is 1.5 times the plain one (`docs/FORMAT.md`,
//! section 9).
//!
//! Not here: the version-1 codec (`v1`, which knows nothing of this
//! container), truncation (`lod`).

use std::fs;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::bytes::crc32;
use super::v1::HeaderFacts;
use crate::error::{Error, ErrorKind};
use crate::frame::MAX_DEPTH;
use crate::lod::ColourFilter;
use crate::tree::Tree;

/// The first eight bytes of a progressive `.oct` file.
pub const PROGRESSIVE_MAGIC: [u8; 8] = *b"\x89OCP\r\n\x1a\n";
/// The progressive container's version.
pub const PROGRESSIVE_VERSION: u32 = 1;
const INDEX_HEADER: usize = 16;
const ENTRY: usize = 16;

/// One level of a progressive file: where its image lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Level {
    /// The image's tree depth.
    pub depth: u8,
    /// Offset of the image from the start of the file.
    pub offset: u64,
    /// Bytes of the image.
    pub len: u64,
}

impl Tree {
    /// The tree as a progressive `.oct` file: one level per depth from 0 to
    /// the tree's depth, the last one this tree. Truncation computes node
    /// aggregates with `filter` when the tree has none; the levels then
    /// store none either (only the tree's own attributes).
    pub fn to_progressive_bytes(&self, filter: ColourFilter) -> Vec<u8> {
        // Truncation needs aggregates; the levels keep them only when the
        // tree had them (a level's new leaves carry theirs as leaf values).
        let keep = self.aggregates().is_some();
        let full = if keep {
            self.clone()
        } else {
            self.clone().with_aggregates(filter)
        };
        let images: Vec<Vec<u8>> = (0..=full.depth())
            .map(|d| {
                let mut t = full.truncated(d);
                if !keep {
                    t.set_aggregates(None);
                }
                t.to_bytes()
            })
            .collect();
        let mut out = Vec::new();
        out.extend_from_slice(&PROGRESSIVE_MAGIC);
        out.extend_from_slice(&PROGRESSIVE_VERSION.to_le_bytes());
        out.push(images.len() as u8);
        out.extend_from_slice(&[0; 3]);
        for (d, img) in images.iter().enumerate() {
            let mut e = [0u8; ENTRY];
            e[0] = d as u8;
            e[8..16].copy_from_slice(&(img.len() as u64).to_le_bytes());
            out.extend_from_slice(&e);
        }
        let crc = crc32(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        for img in &images {
            out.extend_from_slice(img);
        }
        out
    }

    /// Write a progressive file atomically (as [`Tree::save`] does).
    ///
    /// # Errors
    /// [`ErrorKind::Io`], with the path.
    pub fn save_progressive(&self, path: &Path, filter: ColourFilter) -> Result<u64, Error> {
        let bytes = self.to_progressive_bytes(filter);
        super::file::write_atomic(path, &bytes).map_err(|e| Error::from(e).with_path(path))?;
        Ok(bytes.len() as u64)
    }

    /// Load the `.oct` file at `path` only to `depth` (progressive
    /// loading), and say how many bytes of the file were read.
    ///
    /// A progressive file: only its index and the level of the largest depth
    /// not above `depth` are read (the file's prefix up to that level's end
    /// holds every coarser level; the levels before it are skipped, not
    /// read). The result equals `Tree::load(path)?.truncated(depth)` (with
    /// node aggregates only when the stored tree had them). A version-1 file
    /// is read whole and then truncated.
    ///
    /// # Errors
    /// Any error of [`Tree::load`], and for a progressive file a bad index
    /// (`Truncated`, `Checksum { section: "index" }`, `Corrupt`), each
    /// naming `path`.
    pub fn load_to_depth(path: &Path, depth: u8) -> Result<(Tree, u64), Error> {
        let at = |e: Error| e.with_path(path);
        let (mut f, file_len, levels) = open_index(path)?;
        let Some(levels) = levels else {
            drop(f);
            let t = Tree::load(path)?;
            let t = if depth < t.depth() { t.truncated(depth) } else { t };
            return Ok((t, file_len));
        };
        let level = levels
            .iter()
            .rev()
            .find(|l| l.depth <= depth)
            .copied()
            .unwrap_or(levels[0]);
        // Every other level's header (84 bytes each) is read and checked:
        // its CRC, and that it records the index's depth and length. Their
        // sections are not read (that would read the whole file); `Tree::load`
        // checks every CRC of every level.
        f.seek(SeekFrom::Start(level.offset)).map_err(|e| at(Error::from(e)))?;
        let mut img = vec![0u8; level.len as usize];
        f.read_exact(&mut img).map_err(|e| at(Error::from(e)))?;
        let own = check_level_header(&img, level, None).map_err(at)?;
        for l in levels.iter().filter(|l| l.offset != level.offset) {
            let mut head = vec![0u8; (super::v1::HEADER_LEN as u64).min(l.len) as usize];
            f.seek(SeekFrom::Start(l.offset)).map_err(|e| at(Error::from(e)))?;
            f.read_exact(&mut head).map_err(|e| at(Error::from(e)))?;
            check_level_header(&head, *l, Some(own)).map_err(at)?;
        }
        let t = read_level(&img, level).map_err(at)?;
        let index_len = (INDEX_HEADER + ENTRY * levels.len() + 4) as u64;
        Ok((t, index_len + level.len))
    }

    /// The levels of the progressive file at `path` (`None` for a
    /// version-1 file).
    ///
    /// # Errors
    /// As [`Tree::load_to_depth`].
    pub fn progressive_levels(path: &Path) -> Result<Option<Vec<Level>>, Error> {
        Ok(open_index(path)?.2)
    }
}

/// Open `path`, read its magic and, for a progressive file, its checked
/// index: the file (positioned after what was read), its length, and the
/// levels (`None` for any other file). Errors name `path`.
fn open_index(path: &Path) -> Result<(fs::File, u64, Option<Vec<Level>>), Error> {
    let at = |e: Error| e.with_path(path);
    let mut f = fs::File::open(path).map_err(|e| at(Error::from(e)))?;
    let file_len = f.metadata().map_err(|e| at(Error::from(e)))?.len();
    let mut magic = [0u8; 8];
    if read_up_to(&mut f, &mut magic).map_err(at)? < 8 || magic != PROGRESSIVE_MAGIC {
        return Ok((f, file_len, None));
    }
    let levels = read_index(&mut f, file_len).map_err(at)?;
    Ok((f, file_len, Some(levels)))
}

/// One level's image: a version-1 file (a nested container is not a
/// level) whose tree has the index's depth.
fn read_level(img: &[u8], level: Level) -> Result<Tree, Error> {
    let t = super::v1::decode(img)?;
    if t.depth() != level.depth {
        return Err(Error::corrupt(
            format!("level {}", level.depth),
            format!("holds a tree of depth {}", t.depth()),
        ));
    }
    Ok(t)
}

/// A level's header (its first bytes, at most [`HEADER_LEN`](super::HEADER_LEN))
/// checked, its depth and length equal to the index's, and, given `like`
/// (another level's facts), its form and frame equal to that level's: every
/// level of one file is the same tree cut at its depth. Errors name the
/// level.
fn check_level_header(head: &[u8], level: Level, like: Option<HeaderFacts>) -> Result<HeaderFacts, Error> {
    let name = format!("level {}", level.depth);
    let facts = super::v1::check_header(head).map_err(|e| in_level(e, &name))?;
    if let Some(l) = like {
        if facts.form != l.form {
            return Err(Error::corrupt(
                name,
                format!(
                    "is a {:?} tree where the file's other levels are {:?}",
                    facts.form, l.form
                ),
            ));
        }
        if facts.frame != l.frame {
            return Err(Error::corrupt(
                name,
                "has another frame (scale, offset) than the file's other levels",
            ));
        }
    }
    let (depth, len) = (facts.depth, facts.len);
    if depth != level.depth || len != level.len {
        return Err(Error::corrupt(
            name,
            format!(
                "holds a tree of depth {depth} in {len} bytes where the index says depth {} in {}",
                level.depth, level.len
            ),
        ));
    }
    Ok(facts)
}

/// `e` with the level it is in: a checksum names the level's section.
fn in_level(e: Error, name: &str) -> Error {
    match e.kind() {
        ErrorKind::Checksum { section } => Error::new(ErrorKind::Checksum {
            section: format!("{section} of {name}"),
        }),
        ErrorKind::Corrupt { field, reason } => Error::corrupt(format!("{field} of {name}"), reason.clone()),
        _ => e,
    }
}

/// Whether `bytes` start like a progressive file.
pub fn is_progressive(bytes: &[u8]) -> bool {
    bytes.starts_with(&PROGRESSIVE_MAGIC)
}

/// The whole tree (the last level) of a progressive file in memory.
pub(crate) fn last_level(bytes: &[u8]) -> Result<Tree, Error> {
    let mut cur = std::io::Cursor::new(bytes);
    cur.set_position(8);
    let levels = read_index(&mut cur, bytes.len() as u64)?;
    let slice = |l: &Level| &bytes[l.offset as usize..(l.offset + l.len) as usize];
    // Every coarser level is checked too (header, lengths, every section's
    // CRC; nothing decompressed), so damage anywhere in the file is found.
    let (last, coarser) = levels.split_last().expect("at least one level");
    let own = check_level_header(slice(last), *last, None)?;
    for l in coarser {
        let img = slice(l);
        check_level_header(img, *l, Some(own))?;
        super::v1::check_crcs(img).map_err(|e| in_level(e, &format!("level {}", l.depth)))?;
    }
    read_level(slice(last), *last)
}

fn read_up_to(f: &mut impl Read, buf: &mut [u8]) -> Result<usize, Error> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::from(e)),
        }
    }
    Ok(n)
}

/// Read and check the index after the magic: version, count, entries, CRC,
/// and that the levels tile the rest of the file exactly, in increasing
/// depth, the last one the whole tree.
fn read_index(f: &mut impl Read, file_len: u64) -> Result<Vec<Level>, Error> {
    let truncated = |what: &str| Error::new(ErrorKind::Truncated { what: what.into() });
    let mut head = [0u8; INDEX_HEADER];
    head[..8].copy_from_slice(&PROGRESSIVE_MAGIC);
    if read_up_to(f, &mut head[8..])? < INDEX_HEADER - 8 {
        return Err(truncated("progressive index"));
    }
    let version = u32::from_le_bytes(head[8..12].try_into().expect("4 bytes"));
    if version != PROGRESSIVE_VERSION {
        return Err(Error::new(ErrorKind::Version(version)));
    }
    let count = head[12] as usize;
    if count == 0 || count > MAX_DEPTH as usize + 1 {
        return Err(Error::corrupt("level count", format!("{count} (must be 1..=15)")));
    }
    if head[13..16] != [0; 3] {
        return Err(Error::corrupt("index reserved bytes", "not zero"));
    }
    let mut entries = vec![0u8; ENTRY * count + 4];
    if read_up_to(f, &mut entries)? < entries.len() {
        return Err(truncated("progressive index"));
    }
    let (body, crc_bytes) = entries.split_at(ENTRY * count);
    let crc = crc32(&[&head[..], body].concat());
    if crc != u32::from_le_bytes(crc_bytes.try_into().expect("4 bytes")) {
        return Err(Error::new(ErrorKind::Checksum {
            section: "index".into(),
        }));
    }
    let mut offset = (INDEX_HEADER + ENTRY * count + 4) as u64;
    let mut levels = Vec::with_capacity(count);
    for (k, e) in body.chunks_exact(ENTRY).enumerate() {
        let depth = e[0];
        if e[1..8] != [0; 7] {
            return Err(Error::corrupt(format!("level {k}"), "reserved bytes not zero"));
        }
        if depth > MAX_DEPTH || levels.last().is_some_and(|l: &Level| l.depth >= depth) {
            return Err(Error::corrupt(
                format!("level {k}"),
                format!("depth {depth} is not above the previous level's, or beyond {MAX_DEPTH}"),
            ));
        }
        let len = u64::from_le_bytes(e[8..16].try_into().expect("8 bytes"));
        let end = offset
            .checked_add(len)
            .ok_or_else(|| Error::corrupt(format!("level {k}"), "length overflows"))?;
        if end > file_len {
            return Err(truncated(&format!("level {k} (depth {depth})")));
        }
        levels.push(Level { depth, offset, len });
        offset = end;
    }
    if offset != file_len {
        return Err(Error::corrupt(
            "file length",
            format!("{} bytes after the last level", file_len - offset),
        ));
    }
    Ok(levels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Sphere, build};

    fn tree() -> Tree {
        let s = Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [200, 80, 40],
        };
        let opts = BuildOptions {
            depth: 6,
            form: Form::Shell,
            channels: ChannelSpec {
                normal: Some(NormalEncoding::Oct16),
                colour: Some(ColourEncoding::Rgb8),
                diffuse: false,
                surface: None,
            },
            ..Default::default()
        };
        build(&s, &opts, &|_| {}).expect("builds")
    }

    #[test]
    fn prefix_levels_equal_the_truncated_tree_and_read_less() {
        let t = tree();
        let dir = std::env::temp_dir().join(format!("octant-progressive-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.oct");
        let total = t.save_progressive(&p, ColourFilter::Mean).unwrap();
        let with_agg = t.clone().with_aggregates(ColourFilter::Mean);
        let level = |d: u8| {
            let mut x = with_agg.truncated(d);
            x.set_aggregates(None);
            x
        };
        let mut last_read = 0;
        for d in 0..=7u8 {
            let (got, read) = Tree::load_to_depth(&p, d).unwrap();
            assert_eq!(got, level(d), "depth {d}");
            assert!(read > last_read || d >= 6, "depth {d}: {read} bytes");
            assert!(read < total || d >= 6);
            last_read = read;
        }
        // Loading the file whole gives the whole tree.
        assert_eq!(Tree::load(&p).unwrap(), t);
        // A tree with aggregates keeps them in every level.
        let q = dir.join("a.oct");
        with_agg.save_progressive(&q, ColourFilter::Mean).unwrap();
        for d in 0..=6u8 {
            assert_eq!(
                Tree::load_to_depth(&q, d).unwrap().0,
                with_agg.truncated(d),
                "depth {d}"
            );
        }
        // A prefix of the file still yields every level inside it.
        let bytes = fs::read(&p).unwrap();
        let levels = Tree::progressive_levels(&p).unwrap().unwrap();
        let l3 = levels[3];
        let prefix = &bytes[..(l3.offset + l3.len) as usize];
        let img = &prefix[l3.offset as usize..];
        assert_eq!(Tree::from_bytes(img).unwrap(), level(3));
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_bad_index_is_an_error_not_a_panic() {
        let t = tree();
        let bytes = t.to_progressive_bytes(ColourFilter::Mean);
        let dir = std::env::temp_dir().join(format!("octant-progressive-bad-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.oct");
        // Every truncation and a flipped byte in the index.
        for cut in [9, 15, 20, 40, 100, bytes.len() - 1] {
            fs::write(&p, &bytes[..cut]).unwrap();
            assert!(Tree::load_to_depth(&p, 3).is_err(), "cut at {cut}");
            assert!(Tree::load(&p).is_err(), "cut at {cut}");
        }
        for at in [8, 12, 13, 16, 24, 30] {
            let mut b = bytes.clone();
            b[at] ^= 0x40;
            fs::write(&p, &b).unwrap();
            assert!(Tree::load_to_depth(&p, 3).is_err(), "flip at {at}");
        }
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_level_must_be_a_version_1_image() {
        let t = tree();
        let inner = t.to_progressive_bytes(ColourFilter::Mean);
        // A container of one level whose image is itself a container.
        let mut out = Vec::new();
        out.extend_from_slice(&PROGRESSIVE_MAGIC);
        out.extend_from_slice(&PROGRESSIVE_VERSION.to_le_bytes());
        out.extend_from_slice(&[1, 0, 0, 0]);
        let mut e = [0u8; ENTRY];
        e[0] = t.depth();
        e[8..16].copy_from_slice(&(inner.len() as u64).to_le_bytes());
        out.extend_from_slice(&e);
        let crc = crc32(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(&inner);
        let err = Tree::from_bytes(&out).expect_err("a nested container is not a level");
        assert!(matches!(err.kind(), ErrorKind::NotOct), "{err}");
        let dir = std::env::temp_dir().join(format!("octant-progressive-nested-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("nested.oct");
        fs::write(&p, &out).unwrap();
        assert!(Tree::load_to_depth(&p, 2).is_err());
        fs::remove_dir_all(&dir).ok();
    }
}
