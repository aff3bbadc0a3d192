//! What the distributed steps need from a transport: ranks, and three
//! collectives on byte buffers. [`Solo`] is one process (the tests and a
//! build without MPI); `crate::mpi::Mpi` is MPI (feature `mpi`).
//!
//! Every rank must make the same calls in the same order; a rank that fails
//! does not leave the sequence but reports through [`agree`], which every
//! rank calls at the same points, so that all ranks stop together with the
//! failing ranks and their reasons named.
//!
//! Not here: what the bytes mean (`composite`, `render`).

use crate::error::DistError;

/// A group of ranks that can exchange bytes. Rank 0 is the root.
pub trait Comm {
    /// This process's rank, `0..size()`.
    fn rank(&self) -> usize;
    /// Ranks in the group.
    fn size(&self) -> usize;
    /// Every rank's `mine`, on every rank, in rank order.
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>>;
    /// Send `out[j]` to rank `j` (`out.len() == size()`); returns what each
    /// rank sent to this one, in rank order.
    /// (Buffers are taken by value so that one process hands them back
    /// without a copy.)
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>>;
    /// Every rank's `mine` on rank 0 (`Some`, in rank order); `None` on the
    /// others.
    fn gather(&self, mine: Vec<u8>) -> Option<Vec<Vec<u8>>>;
}

/// One process: rank 0 of 1.
#[derive(Clone, Copy, Debug, Default)]
pub struct Solo;

impl Comm for Solo {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        vec![mine.to_vec()]
    }
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        out
    }
    fn gather(&self, mine: Vec<u8>) -> Option<Vec<Vec<u8>>> {
        Some(vec![mine])
    }
}

/// Every rank's outcome of a step, on every rank: `Ok` where all ranks
/// succeeded, else an error naming each failing rank and its reason (the
/// same message on every rank).
///
/// # Errors
/// As above.
pub fn agree<T>(comm: &dyn Comm, mine: Result<T, DistError>) -> Result<T, DistError> {
    let status = match &mine {
        Ok(_) => Vec::new(),
        Err(e) => {
            let mut b = vec![1u8];
            b.extend_from_slice(e.message().as_bytes());
            b
        }
    };
    let all = comm.all_gather(&status);
    let failed: Vec<String> = all
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.is_empty())
        .map(|(r, s)| format!("rank {r} of {}: {}", comm.size(), String::from_utf8_lossy(&s[1..])))
        .collect();
    if failed.is_empty() {
        mine
    } else {
        Err(DistError::new(failed.join("; ")))
    }
}

/// This process's peak resident memory in bytes (`VmHWM` of
/// `/proc/self/status`), where the system says.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
