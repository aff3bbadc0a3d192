//! `--memory-limit`: the builder's memory budget (`octree_core::budget`),
//! from the flag or from what the machine has free.
//!
//! The default is the smaller of `MemAvailable` in `/proc/meminfo` and the
//! room left under the process's address-space limit (`ulimit -v`: "Max
//! address space" in `/proc/self/limits` less `VmSize` in
//! `/proc/self/status`). Where neither can be read, no limit is set.

use octree_core::budget::{self, Limit};

use crate::error::CliError;

/// The flag, shared by the commands that build a tree.
#[derive(clap::Args, Debug)]
pub struct BudgetArgs {
    /// Memory a build may use, e.g. 512M, 8G, 1.5GiB (binary units; a bare number is bytes), or `none`.
    /// A build whose estimate (from a probe build at depth 7) exceeds it is refused before it starts,
    /// and a build that passes it stops with an error [default: the memory available now: MemAvailable
    /// of /proc/meminfo, or the room left under `ulimit -v` when lower].
    #[arg(long, value_name = "BYTES")]
    pub memory_limit: Option<String>,
}

impl BudgetArgs {
    /// Set the process's build limit from the flag or the machine.
    pub fn apply(&self) -> Result<(), CliError> {
        let limit = match self.memory_limit.as_deref() {
            Some(s) => parse(s)?.map(|bytes| Limit {
                bytes,
                source: format!("--memory-limit {s}"),
            }),
            None => machine_limit(),
        };
        budget::set_limit(limit);
        Ok(())
    }
}

/// `8G`, `512MiB`, `1.5 GB`, `1000000`, or `none`; `None` for no limit.
fn parse(s: &str) -> Result<Option<u64>, CliError> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let unit = unit.trim().to_ascii_lowercase();
    let shift = match unit.trim_end_matches("ib").trim_end_matches('b') {
        "" => 0,
        "k" => 10,
        "m" => 20,
        "g" => 30,
        "t" => 40,
        _ => {
            return Err(CliError(format!(
                "--memory-limit {s:?}: unknown unit {unit:?} (expected K, M, G, T, a bare number of bytes, or none)"
            )));
        }
    };
    let v: f64 = num
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .ok_or_else(|| {
            CliError(format!(
                "--memory-limit {s:?}: expected a positive number with an optional unit, or none"
            ))
        })?;
    let bytes = v * (1u64 << shift) as f64;
    if bytes >= u64::MAX as f64 {
        return Err(CliError(format!(
            "--memory-limit {s:?}: too large (use none for no limit)"
        )));
    }
    Ok(Some(bytes as u64))
}

/// The value of `key` (in KiB, as the kernel writes it) in a `/proc` file
/// of `key: value kB` lines.
fn kib_field(text: &str, key: &str) -> Option<u64> {
    let rest = text.lines().find_map(|l| l.strip_prefix(key))?.strip_prefix(':')?;
    rest.split_whitespace().next()?.parse().ok()
}

/// The soft "Max address space" of `/proc/self/limits`, bytes; `None` when
/// unlimited.
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

fn machine_limit() -> Option<Limit> {
    let avail = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| kib_field(&m, "MemAvailable"))
        .map(|k| Limit {
            bytes: k.saturating_mul(1024),
            source: "MemAvailable of /proc/meminfo; set --memory-limit to change it".into(),
        });
    let room = std::fs::read_to_string("/proc/self/limits")
        .ok()
        .and_then(|l| address_space_limit(&l))
        .map(|max| {
            let used = std::fs::read_to_string("/proc/self/status")
                .ok()
                .and_then(|s| kib_field(&s, "VmSize"))
                .unwrap_or(0)
                .saturating_mul(1024);
            Limit {
                bytes: max.saturating_sub(used),
                source: "the room under the address-space limit, ulimit -v; set --memory-limit to change it".into(),
            }
        });
    match (avail, room) {
        (Some(a), Some(r)) => Some(if r.bytes < a.bytes { r } else { a }),
        (a, r) => a.or(r),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_units_and_refuses_nonsense() {
        assert_eq!(parse("1000").unwrap(), Some(1000));
        assert_eq!(parse("8G").unwrap(), Some(8 << 30));
        assert_eq!(parse("512MiB").unwrap(), Some(512 << 20));
        assert_eq!(parse("1.5 GB").unwrap(), Some(3 << 29));
        assert_eq!(parse("none").unwrap(), None);
        for bad in ["", "G", "-1G", "0", "8X", "1e400", "nan", "99999999999T"] {
            let e = parse(bad).unwrap_err().0;
            assert!(e.contains("--memory-limit"), "{bad}: {e}");
        }
    }

    #[test]
    fn reads_proc_fields() {
        let meminfo = "MemTotal:       16000000 kB\nMemFree:  100 kB\nMemAvailable:   8000000 kB\n";
        assert_eq!(kib_field(meminfo, "MemAvailable"), Some(8_000_000));
        assert_eq!(kib_field(meminfo, "MemAvail"), None);
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max address space         unlimited            unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), None);
        let limits = "Max address space         4294967296           unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), Some(1 << 32));
    }
}
