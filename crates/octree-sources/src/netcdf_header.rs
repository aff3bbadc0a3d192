//! A check of a netCDF-3 header's counts before the `netcdf3` crate reads
//! it: that crate sizes its lists by the counts the header declares (a
//! mutated 58 KB file declared a dimension list that made it ask for 68 GB
//! and abort), so every count and every variable's size is held against the
//! bytes the file has, first.
//!
//! The layout (netCDF classic and 64-bit offset formats, "CDF" 1 or 2):
//! `magic numrecs dim_list gatt_list var_list`, each list `tag nelems
//! items`; a name is `nelems` then its bytes padded to 4; an attribute is
//! `name nc_type nelems values` (padded); a variable is `name nelems
//! dimids vatt_list nc_type vsize begin` (begin 4 or 8 bytes).
//!
//! Not here: reading values (the `netcdf3` crate does, once this passes).

use std::io::Read;

/// Bytes of one value of netCDF type `t` (1 byte .. 6 double), or `None`.
fn type_size(t: u32) -> Option<u64> {
    match t {
        1 | 2 => Some(1),
        3 => Some(2),
        4 | 5 => Some(4),
        6 => Some(8),
        _ => None,
    }
}

struct Walk<R> {
    r: R,
    pos: u64,
    len: u64,
}

impl<R: Read> Walk<R> {
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let mut b = [0u8; 4];
        self.r
            .read_exact(&mut b)
            .map_err(|_| format!("the header ends inside {what} (byte {})", self.pos))?;
        self.pos += 4;
        Ok(u32::from_be_bytes(b))
    }

    fn skip(&mut self, n: u64, what: &str) -> Result<(), String> {
        self.room(n, what)?;
        let got =
            std::io::copy(&mut (&mut self.r).take(n), &mut std::io::sink()).map_err(|e| format!("{what}: {e}"))?;
        if got != n {
            return Err(format!("the header ends inside {what} (byte {})", self.pos + got));
        }
        self.pos += n;
        Ok(())
    }

    /// `n` more bytes must fit in the file.
    fn room(&self, n: u64, what: &str) -> Result<(), String> {
        if n > self.len.saturating_sub(self.pos) {
            return Err(format!(
                "{what} declares {n} bytes at byte {}, past the end of the {}-byte file",
                self.pos, self.len
            ));
        }
        Ok(())
    }

    /// A list's count, each item at least `min_item` bytes.
    fn count(&mut self, what: &str, min_item: u64) -> Result<u32, String> {
        let n = self.u32(what)?;
        self.room(u64::from(n) * min_item, &format!("{what} of {n} entries"))?;
        Ok(n)
    }

    fn name(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        self.skip(u64::from(n).div_ceil(4) * 4, what)
    }

    /// A list header: ABSENT (0, 0) or the tag and a count.
    fn list(&mut self, what: &str, tag: u32, min_item: u64) -> Result<u32, String> {
        let t = self.u32(what)?;
        if t != 0 && t != tag {
            return Err(format!("{what}: tag {t:#x}, expected {tag:#x} or 0"));
        }
        let n = self.count(what, min_item)?;
        if t == 0 && n != 0 {
            return Err(format!("{what}: absent but with {n} entries"));
        }
        Ok(n)
    }

    fn attrs(&mut self, what: &str) -> Result<(), String> {
        let n = self.list(what, 0x0C, 12)?;
        for i in 0..n {
            let a = format!("{what} entry {i}");
            self.name(&a)?;
            let t = self.u32(&a)?;
            let size = type_size(t).ok_or_else(|| format!("{a}: unknown type {t}"))?;
            let k = self.u32(&a)?;
            self.skip((u64::from(k) * size).div_ceil(4) * 4, &a)?;
        }
        Ok(())
    }
}

/// Check the netCDF-3 header read from `r` (a file of `len` bytes): every
/// list count and every variable's declared size fit in the file.
///
/// # Errors
/// A message naming the part of the header at fault.
pub fn check(r: impl Read, len: u64) -> Result<(), String> {
    let mut w = Walk { r, pos: 0, len };
    let magic = w.u32("the magic number")?;
    let offset_bytes = match magic {
        0x4344_4601 => 4,
        0x4344_4602 => 8,
        _ => return Err("not a netCDF-3 file (magic number)".into()),
    };
    let numrecs = u64::from(w.u32("numrecs")?);
    let n_dims = w.list("the dimension list", 0x0A, 8)?;
    let mut dims = Vec::with_capacity(n_dims as usize);
    for i in 0..n_dims {
        let d = format!("dimension {i}");
        w.name(&d)?;
        dims.push(u64::from(w.u32(&d)?));
    }
    w.attrs("the global attribute list")?;
    let n_vars = w.list("the variable list", 0x0B, 16 + 4 + offset_bytes)?;
    for i in 0..n_vars {
        let v = format!("variable {i}");
        w.name(&v)?;
        let rank = w.count(&format!("{v}'s dimension list"), 4)?;
        let mut size = 1u64;
        for _ in 0..rank {
            let id = w.u32(&v)? as usize;
            let d = *dims
                .get(id)
                .ok_or_else(|| format!("{v}: dimension id {id}, the file has {} dimensions", dims.len()))?;
            // The record dimension (length 0) counts numrecs records.
            size = size.saturating_mul(if d == 0 { numrecs } else { d });
        }
        w.attrs(&format!("{v}'s attribute list"))?;
        let t = w.u32(&v)?;
        let ts = type_size(t).ok_or_else(|| format!("{v}: unknown type {t}"))?;
        let bytes = size.saturating_mul(ts);
        if bytes > len {
            return Err(format!(
                "{v} declares {bytes} bytes of values, more than the {len}-byte file"
            ));
        }
        w.u32(&v)?; // vsize
        w.skip(offset_bytes, &v)?; // begin
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> Vec<u8> {
        std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/data/levitus_sea_of_japan.nc"
        ))
        .unwrap()
    }

    #[test]
    fn the_fixture_passes() {
        let b = fixture();
        check(&b[..], b.len() as u64).unwrap();
    }

    #[test]
    fn counts_beyond_the_file_are_refused() {
        let b = fixture();
        // The dimension list's count (bytes 12..16) set to 2^31.
        let mut m = b.clone();
        m[12..16].copy_from_slice(&0x8000_0000u32.to_be_bytes());
        let e = check(&m[..], m.len() as u64).unwrap_err();
        assert!(e.contains("dimension list") && e.contains("past the end"), "{e}");
        // Truncated inside the header.
        let e = check(&b[..40], 40).unwrap_err();
        assert!(e.contains("header ends") || e.contains("past the end"), "{e}");
    }

    /// The mutation the stable fuzz replay found: `read_levitus` aborted
    /// ("memory allocation of 68182605952 bytes failed" in netcdf3's
    /// `parse_dims_list`); now an error naming the file and the list.
    #[test]
    fn read_levitus_refuses_a_dimension_count_bomb() {
        let mut m = fixture();
        m[12..16].copy_from_slice(&0x7fff_fff0u32.to_be_bytes());
        let p = std::env::temp_dir().join(format!("octant-nc-bomb-{}.nc", std::process::id()));
        std::fs::write(&p, &m).unwrap();
        let e = crate::levitus::read_levitus(&p, &crate::levitus::SEA_OF_JAPAN)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        std::fs::remove_file(&p).ok();
        assert!(
            e.contains("octant-nc-bomb") && e.contains("netCDF-3 header") && e.contains("dimension list"),
            "{e}"
        );
    }
}
