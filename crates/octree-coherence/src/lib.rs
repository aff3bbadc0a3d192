//! # octree-coherence
//!
//! Trajectory coherence: reference-ray path caches, common paths and restart
//! at fork nodes.
//!
//! What this crate must never do: know about pixels' colours or shading,
//! spawn threads.
#![forbid(unsafe_code)]
