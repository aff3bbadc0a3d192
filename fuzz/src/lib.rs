//! Helpers for the `.oct` loader's fuzz target and its seed writer.
//!
//! Random mutations almost never survive the CRCs, so the target also loads
//! two repaired copies of each input: one whose lengths and checksums are
//! recomputed ([`reseal`]), and one whose section payloads are taken as
//! *decoded* bytes and compressed afresh ([`recompress`]), which lets the
//! fuzzer mutate node masks and channel values directly. The layout follows
//! `docs/FORMAT.md`.
//!
//! Not here: any check of the result (the target does that).

#![forbid(unsafe_code)]

use octree_core::storage::{HEADER_LEN, MAGIC, SECTION_HEADER_LEN, crc32};

const OFF_FILE_LEN: usize = 72;
const OFF_HEADER_CRC: usize = 80;

fn u64_at(b: &[u8], off: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[off..off + 8]);
    u64::from_le_bytes(a)
}

/// Sections of `data` as (header bytes 0..4 = tag, decoded length, stored
/// bytes), walking stored lengths and clamping the last to the end.
fn sections(data: &[u8]) -> Vec<([u8; 4], u64, &[u8])> {
    let mut out = Vec::new();
    let mut pos = HEADER_LEN;
    while pos + SECTION_HEADER_LEN <= data.len() {
        let h = &data[pos..pos + SECTION_HEADER_LEN];
        let start = pos + SECTION_HEADER_LEN;
        let stored_len = u64_at(h, 12).min((data.len() - start) as u64) as usize;
        let mut tag = [0u8; 4];
        tag.copy_from_slice(&h[..4]);
        out.push((tag, u64_at(h, 4), &data[start..start + stored_len]));
        pos = start + stored_len;
    }
    out
}

/// Lay out a file from its header and (tag, decoded length, stored bytes)
/// sections, with every length and CRC made consistent.
fn seal(header: &[u8], sections: &[([u8; 4], u64, Vec<u8>)]) -> Vec<u8> {
    let mut b = header[..HEADER_LEN].to_vec();
    for (tag, decoded_len, stored) in sections {
        let mut h = Vec::with_capacity(SECTION_HEADER_LEN + stored.len());
        h.extend_from_slice(tag);
        h.extend_from_slice(&decoded_len.to_le_bytes());
        h.extend_from_slice(&(stored.len() as u64).to_le_bytes());
        h.extend_from_slice(stored);
        let crc = crc32(&h);
        b.extend_from_slice(&h[..20]);
        b.extend_from_slice(&crc.to_le_bytes());
        b.extend_from_slice(stored);
    }
    let len = b.len() as u64;
    b[OFF_FILE_LEN..OFF_FILE_LEN + 8].copy_from_slice(&len.to_le_bytes());
    let crc = crc32(&b[..OFF_HEADER_CRC]);
    b[OFF_HEADER_CRC..HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
    b
}

/// `data` with the file length, each section's stored length (clamped to
/// the bytes present) and every CRC recomputed; `None` if it does not start
/// with a magic and a whole header.
pub fn reseal(data: &[u8]) -> Option<Vec<u8>> {
    if data.len() < HEADER_LEN || data[..8] != MAGIC {
        return None;
    }
    let s: Vec<_> = sections(data).into_iter().map(|(t, d, s)| (t, d, s.to_vec())).collect();
    Some(seal(data, &s))
}

/// `data` read as a header plus sections whose stored bytes are the decoded
/// payloads: each is compressed (zstd level 1) and the lengths and CRCs are
/// made consistent. `None` as for [`reseal`].
pub fn recompress(data: &[u8]) -> Option<Vec<u8>> {
    if data.len() < HEADER_LEN || data[..8] != MAGIC {
        return None;
    }
    let s: Vec<_> = sections(data)
        .into_iter()
        .map(|(t, _, raw)| {
            (
                t,
                raw.len() as u64,
                zstd::bulk::compress(raw, 1).expect("in-memory zstd"),
            )
        })
        .collect();
    Some(seal(data, &s))
}

/// A valid `.oct` file turned into the input of [`recompress`]: sections
/// stored decoded. `None` if a section does not decompress.
pub fn decompressed(oct: &[u8]) -> Option<Vec<u8>> {
    if oct.len() < HEADER_LEN {
        return None;
    }
    let mut s = Vec::new();
    for (t, d, stored) in sections(oct) {
        let raw = zstd::bulk::decompress(stored, d as usize).ok()?;
        s.push((t, raw.len() as u64, raw));
    }
    Some(seal(oct, &s))
}
