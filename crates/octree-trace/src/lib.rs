//! # octree-trace
//!
//! Exact integer ray traversal of octrees.
//!
//! What this crate must never do: allocate per ray, fail while tracing, shade
//! or know about pixels or threads.
#![forbid(unsafe_code)]
