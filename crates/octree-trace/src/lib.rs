//! # octree-trace
//!
//! Exact integer ray traversal of octrees: the paper's discrete ray casting
//! (main direction, state byte from three projections, child order from a
//! table), one walk generic over what stops it (first hit, a leaf filter,
//! level of detail, a resume point), asked through one entry point
//! (`Query`: where a walk starts, what stops it, whether its branch is
//! recorded; the surface test's refinement inside), the top of a tree as a
//! dense grid that a ray crosses by an exact integer line walk before the
//! walk takes over below it (`TopGrid`, `Start::Grid`: the scalar path's
//! full tracing), the packet kernel that takes 16 rays of one set-up (8
//! without AVX-512) down the tree together, each lane's integer state in
//! SIMD registers and each ray's own answer (`trace_packet`: the query
//! from the root for many rays; its paths, AVX-512,
//! AVX2 and a portable form, chosen at run time: `Simd`), a fan of pixel
//! rays from one eye made eight at a time on the same paths (`fan`, the
//! same rays bit for bit as one at a time), the sub-voxel surface test as a leaf
//! filter (`surface`, float, on the exact walk's candidate leaves), a float
//! parametric traversal as the classic baseline, and an exact brute-force
//! reference for tests (feature `reference`).
//!
//! A ray is held as its two points on the root's main planes in `2^-14`
//! integer units: a ray given exactly through an edge or a corner of a cell
//! is answered for that rounded ray (`integer` module docs).
//!
//! What this crate must never do: allocate per ray, fail while tracing (bad
//! data is rejected when a tree is loaded, bad rays when they are made),
//! shade, know about pixels or threads, or use `unsafe` outside the packet
//! kernel's SIMD module (`integer::simd`, private), where each block is an
//! intrinsic behind its path's CPU check.
// `unsafe` is denied everywhere but the packet kernel's SIMD module
// (`integer::simd`), which allows it for its intrinsics.
#![deny(unsafe_code)]

pub mod fan;
pub mod float;
pub mod hit;
pub mod integer;
pub mod order;
pub mod ray;
#[cfg(feature = "reference")]
pub mod reference;
pub mod surface;
#[cfg(feature = "reference")]
pub mod testing;

pub use hit::{Hit, Path, Stats};
pub use integer::{BoxRay, LeafFilter, Lod, LodHit, LodTarget, trace, trace_lod};
pub use integer::{GRID_MAX_DEPTH, PACKET_LANES, Query, Resume, Simd, Start, Stop, TopGrid, trace_packet};
pub use ray::{FRAC_BITS, IndexRay, ONE, ROOT_TICKS, RayError, WorldRay, main_axis, other_axes};
