//! Sort-first frames: a list of cameras (an orbit) spread over the ranks,
//! each holding the whole tree; frame `i` is rendered by rank `i mod N`, in
//! rounds of `N` frames, and every round ends in [`agree`], so a failing
//! frame stops every rank at the end of its round and rank 0 can show one
//! progress line.
//!
//! Not here: which tree or files (the CLI), the transport (`comm`).

use octree_render::Camera;

use crate::comm::{Comm, agree};
use crate::error::DistError;

/// Frame `i` of an orbit of `n` frames around `camera`: its eye turned by
/// `360 i / n` degrees about the line through its target along its up
/// vector, at the same distance, looking at the same target
/// (`octree_render::framing::orbit` with a yaw of `2 pi i / n`).
///
/// # Errors
/// `n == 0` or `i >= n`, or a camera that cannot be made (as
/// `Camera::new`).
pub fn orbit(camera: &Camera, i: usize, n: usize) -> Result<Camera, DistError> {
    let (Ok(i), Ok(n)) = (u32::try_from(i), u32::try_from(n)) else {
        return Err(DistError::new(format!("orbit frame {i} of {n}")));
    };
    Ok(octree_render::turntable(camera, i, n)?)
}

/// Render frames `0..n` across the ranks of `comm`: `work(i)` renders frame
/// `i` on the rank that owns it; after each round `progress(done, n)` is
/// called on rank 0. Returns the frames this rank rendered.
///
/// # Errors
/// On every rank alike, at the end of the first round in which any rank's
/// `work` failed: the failing ranks and their reasons.
pub fn spread(
    comm: &dyn Comm,
    n: usize,
    work: &mut dyn FnMut(usize) -> Result<(), DistError>,
    progress: &dyn Fn(usize, usize),
) -> Result<Vec<usize>, DistError> {
    let (rank, size) = (comm.rank(), comm.size());
    let mut mine = Vec::new();
    for round in 0..n.div_ceil(size) {
        let i = round * size + rank;
        let res = if i < n {
            mine.push(i);
            work(i)
        } else {
            Ok(())
        };
        agree(comm, res)?;
        if rank == 0 {
            progress(((round + 1) * size).min(n), n);
        }
    }
    Ok(mine)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comm::Solo;

    #[test]
    fn orbit_turns_about_the_target() {
        let cam = Camera::new([10.0, 2.0, 0.0], [0.0, 2.0, 0.0], [0.0, 1.0, 0.0], 40.0, 8, 6).unwrap();
        assert_eq!(orbit(&cam, 0, 4).unwrap(), cam);
        let q = orbit(&cam, 1, 4).unwrap();
        let e = q.eye();
        assert!(
            (e[0]).abs() < 1e-9 && (e[1] - 2.0).abs() < 1e-12 && (e[2] + 10.0).abs() < 1e-9,
            "{e:?}"
        );
        assert_eq!(q.target(), cam.target());
        assert!(orbit(&cam, 4, 4).is_err());
        assert!(orbit(&cam, 0, 0).is_err());
    }

    #[test]
    fn one_rank_renders_every_frame_and_stops_at_a_failure() {
        let mut seen = Vec::new();
        let done = std::cell::Cell::new(0);
        let got = spread(
            &Solo,
            3,
            &mut |i| {
                seen.push(i);
                Ok(())
            },
            &|d, _| done.set(d),
        )
        .unwrap();
        assert_eq!((got, seen, done.get()), (vec![0, 1, 2], vec![0, 1, 2], 3));
        let err = spread(
            &Solo,
            3,
            &mut |i| {
                if i == 1 {
                    Err(DistError::new("disk full"))
                } else {
                    Ok(())
                }
            },
            &|_, _| {},
        )
        .unwrap_err();
        assert_eq!(err.message(), "rank 0 of 1: disk full");
    }
}
