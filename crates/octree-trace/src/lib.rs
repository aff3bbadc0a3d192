//! # octree-trace
//!
//! Exact integer ray traversal of octrees: the paper's discrete ray casting
//! (main direction, state byte from three projections, child order from a
//! table), a float parametric traversal as the classic baseline, and an exact
//! brute-force reference for tests (feature `reference`).
//!
//! What this crate must never do: allocate per ray, fail while tracing (bad
//! data is rejected when a tree is loaded, bad rays when they are made),
//! shade, or know about pixels or threads.
#![forbid(unsafe_code)]

pub mod float;
pub mod hit;
pub mod integer;
pub mod ray;
#[cfg(feature = "reference")]
pub mod reference;
#[cfg(feature = "reference")]
pub mod testing;

pub use hit::{Hit, Path, Stats};
pub use integer::{BoxRay, LeafFilter, Lod, LodHit, LodTarget, trace, trace_from, trace_lod, trace_path};
pub use integer::{Resume, trace_from_with, trace_path_with, trace_resume, trace_resume_with, trace_with};
pub use ray::{FRAC_BITS, IndexRay, ONE, ROOT_TICKS, RayError, WorldRay, main_axis, other_axes};
