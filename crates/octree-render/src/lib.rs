//! # octree-render
//!
//! Camera, shading, pixel schedulers, parallel frames and images.
//!
//! What this crate must never do: change a traversal's result; load scene
//! files.
#![forbid(unsafe_code)]
