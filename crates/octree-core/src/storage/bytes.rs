//! Bytes: a cursor whose every read is bounds-checked (a short input is an
//! `ErrorKind::Truncated`, never a panic), little-endian helpers and
//! CRC-32, shared by the version-1 codec and the progressive container.
//!
//! Not here: what the bytes mean (`v1`, `progressive`).

use crate::error::{Error, ErrorKind};

/// A cursor over input bytes whose every read is bounds-checked.
pub(super) struct Reader<'a> {
    bytes: &'a [u8],
    pub(super) pos: usize,
}

impl<'a> Reader<'a> {
    pub(super) fn new(bytes: &'a [u8]) -> Reader<'a> {
        Reader { bytes, pos: 0 }
    }

    pub(super) fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// The next `n` bytes.
    ///
    /// # Errors
    /// `ErrorKind::Truncated` naming `what` if fewer remain.
    pub(super) fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], Error> {
        let s = self
            .bytes
            .get(self.pos..)
            .and_then(|rest| rest.get(..n))
            .ok_or_else(|| truncated(what))?;
        self.pos += n;
        Ok(s)
    }

    pub(super) fn u8(&mut self, what: &str) -> Result<u8, Error> {
        Ok(self.take(1, what)?.first().copied().unwrap_or_default())
    }

    pub(super) fn u16(&mut self, what: &str) -> Result<u16, Error> {
        let s = self.take(2, what)?;
        Ok(u16::from_le_bytes([s[0], s[1]]))
    }

    pub(super) fn u32(&mut self, what: &str) -> Result<u32, Error> {
        Ok(le_u32(self.take(4, what)?))
    }

    pub(super) fn u64(&mut self, what: &str) -> Result<u64, Error> {
        Ok(le_u64(self.take(8, what)?))
    }

    pub(super) fn f64(&mut self, what: &str) -> Result<f64, Error> {
        Ok(f64::from_bits(self.u64(what)?))
    }
}

/// Little-endian `u32` from the first four bytes of `s` (zero-padded if
/// shorter; callers pass exactly four).
pub(super) fn le_u32(s: &[u8]) -> u32 {
    let mut a = [0u8; 4];
    for (d, &b) in a.iter_mut().zip(s) {
        *d = b;
    }
    u32::from_le_bytes(a)
}

/// Little-endian `u64` from the first eight bytes of `s` (zero-padded if
/// shorter; callers pass exactly eight).
pub(super) fn le_u64(s: &[u8]) -> u64 {
    let mut a = [0u8; 8];
    for (d, &b) in a.iter_mut().zip(s) {
        *d = b;
    }
    u64::from_le_bytes(a)
}

pub(super) fn truncated(what: &str) -> Error {
    Error::new(ErrorKind::Truncated { what: what.into() })
}

/// CRC-32 as in zlib, PNG and gzip (CRC-32/ISO-HDLC: reflected polynomial
/// `0xEDB88320`, initial value and final XOR `0xFFFFFFFF`). Byte-at-a-time
/// with a 1 KiB table built at compile time: a few hundred MB/s, against
/// compressed sections of a few MB.
#[derive(Clone, Copy)]
pub(super) struct Crc32(u32);

const CRC_TABLE: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

impl Crc32 {
    pub(super) fn new() -> Crc32 {
        Crc32(!0)
    }

    pub(super) fn update(mut self, bytes: &[u8]) -> Crc32 {
        for &b in bytes {
            self.0 = CRC_TABLE[((self.0 ^ b as u32) & 0xFF) as usize] ^ (self.0 >> 8);
        }
        self
    }

    pub(super) fn finish(self) -> u32 {
        !self.0
    }
}

/// CRC-32 of `bytes` (see [`Crc32`]).
pub fn crc32(bytes: &[u8]) -> u32 {
    Crc32::new().update(bytes).finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_check_value() {
        // The standard check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
