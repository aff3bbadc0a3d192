//! The MPI transport (feature `mpi`): [`Comm`] over `MPI_COMM_WORLD`
//! through rsmpi.
//!
//! Byte buffers of any length: each collective first exchanges the lengths
//! (`MPI_Allgather`, `MPI_Alltoall`, `MPI_Gather` of one `i32`), then the
//! bytes (the `v` forms). A buffer over 2^31 - 1 bytes cannot be counted by
//! MPI; `render` keeps chunks far below (22 bytes per hit pixel sent).
//!
//! Not here: what is sent (`render`, `composite`).

use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::{Count, environment::Universe};

use crate::comm::Comm;
use crate::error::DistError;

/// `MPI_COMM_WORLD`, initialised on creation and finalised on drop.
pub struct Mpi {
    world: SimpleCommunicator,
    // Declared last, dropped last: finalises MPI after the communicator.
    _universe: Universe,
}

impl Mpi {
    /// Initialise MPI (once per process).
    ///
    /// # Errors
    /// MPI was initialised before in this process.
    pub fn init() -> Result<Mpi, DistError> {
        let universe = mpi::initialize().ok_or_else(|| DistError::new("MPI is already initialised in this process"))?;
        let world = universe.world();
        Ok(Mpi {
            world,
            _universe: universe,
        })
    }
}

/// A buffer holding `bytes` whose pointer is a real allocation even when
/// empty: the dangling pointer of an empty `Vec<u8>` is `0x1`, which is
/// OpenMPI's `MPI_IN_PLACE`, and an empty send or receive buffer at that
/// address is read as "in place" (`MPI_ERR_ARG`).
fn owned(bytes: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(bytes.len().max(1));
    v.extend_from_slice(bytes);
    v
}

/// `v` itself, or an allocated empty buffer for an unallocated one (see
/// [`owned`]).
fn allocated(v: Vec<u8>) -> Vec<u8> {
    if v.capacity() == 0 { Vec::with_capacity(1) } else { v }
}

/// `n` zero bytes, allocated even when `n == 0` (see [`owned`]).
fn zeroed(n: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(n.max(1));
    v.resize(n, 0);
    v
}

fn count(n: usize) -> Count {
    Count::try_from(n).expect("a buffer under 2^31 bytes (module docs)")
}

fn displs(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        })
        .collect()
}

fn split(buf: &[u8], counts: &[Count]) -> Vec<Vec<u8>> {
    let mut out = Vec::with_capacity(counts.len());
    let mut at = 0usize;
    for &c in counts {
        out.push(buf[at..at + c as usize].to_vec());
        at += c as usize;
    }
    out
}

impl Comm for Mpi {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let n = self.size();
        let mut counts = vec![0 as Count; n];
        self.world.all_gather_into(&count(mine.len()), &mut counts[..]);
        let d = displs(&counts);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let mut buf = zeroed(total);
        let mine = owned(mine);
        {
            let mut part = PartitionMut::new(&mut buf[..], &counts[..], &d[..]);
            self.world.all_gather_varcount_into(&mine[..], &mut part);
        }
        split(&buf, &counts)
    }

    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let n = self.size();
        assert_eq!(out.len(), n, "one buffer per rank");
        let send_counts: Vec<Count> = out.iter().map(|b| count(b.len())).collect();
        let mut recv_counts = vec![0 as Count; n];
        self.world.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let send = allocated(out.concat());
        let sd = displs(&send_counts);
        let rd = displs(&recv_counts);
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut buf = zeroed(total);
        {
            let s = Partition::new(&send[..], &send_counts[..], &sd[..]);
            let mut r = PartitionMut::new(&mut buf[..], &recv_counts[..], &rd[..]);
            self.world.all_to_all_varcount_into(&s, &mut r);
        }
        split(&buf, &recv_counts)
    }

    fn gather(&self, mine: Vec<u8>) -> Option<Vec<Vec<u8>>> {
        let root = self.world.process_at_rank(0);
        let c = count(mine.len());
        if self.rank() == 0 {
            let mut counts = vec![0 as Count; self.size()];
            root.gather_into_root(&c, &mut counts[..]);
            let d = displs(&counts);
            let total: usize = counts.iter().map(|&c| c as usize).sum();
            let mut buf = zeroed(total);
            let mine = allocated(mine);
            {
                let mut part = PartitionMut::new(&mut buf[..], &counts[..], &d[..]);
                root.gather_varcount_into_root(&mine[..], &mut part);
            }
            Some(split(&buf, &counts))
        } else {
            root.gather_into(&c);
            root.gather_varcount_into(&allocated(mine)[..]);
            None
        }
    }
}
