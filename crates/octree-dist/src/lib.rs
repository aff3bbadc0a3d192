//! # octree-dist
//!
//! Rendering across processes (`docs/DISTRIBUTED.md`): a tree split by
//! subtrees into parts that each rank reads alone (`partition`: the
//! `octree partition` folder), each part rendered with the ordinary
//! renderer and the frames composited by nearest hit, exactly (`composite`,
//! `render`: sort-last, direct send), and lists of frames spread over ranks
//! that each hold the whole tree (`frames`: sort-first). The transport is a
//! trait (`comm::Comm`): one process (`comm::Solo`) in every build, MPI
//! (`mpi::Mpi`, rsmpi over the system's MPI) with the feature `mpi`.
//!
//! Exactness: every leaf is in one part, each part's traversal is the exact
//! one, and of several parts' hits for a pixel the one whose cell comes
//! first along the ray under the traversal's boundary rule wins
//! (`octree_trace::order`, rational, never float distances), so the
//! composite equals the single-process frame bit for bit, colour, hit leaf
//! and distance, for any number of ranks or parts, as long as a pixel's
//! colour depends only on its ray and its hit leaf (true of the shading
//! here; shadows or ambient occlusion would need other parts' leaves).
//!
//! What this crate must never do: read a whole tree on a rank that renders
//! a part, change what a traversal or the shading returns (it only calls
//! `octree-render`), compare hits by float distance, let one rank fail
//! alone (every step ends in `comm::agree`), print, or be needed with MPI
//! by the default build (the MPI transport is behind the feature `mpi`).
#![forbid(unsafe_code)]

pub mod comm;
pub mod composite;
pub mod error;
pub mod frames;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod partition;
pub mod render;

pub use comm::{Comm, Solo, agree, peak_rss_bytes};
pub use composite::{FRAGMENT_BYTES, Fragment};
pub use error::DistError;
pub use frames::{orbit, spread};
pub use partition::{LeafMap, MANIFEST, Manifest, Part, PartEntry, load_part, read_manifest};
pub use render::{Composite, Distributed, RankReport, render_distributed, render_part};
