//! # octree-light
//!
//! Lighting that a tree carries: directional lights with an ambient term
//! ([`Lights`], Lambert plus ambient for a unit normal) and the precomputed
//! diffuse channel they fill ([`precompute_diffuse`], the paper's lighting
//! mode B). It stands on `octree-core` alone, so that building a lit tree
//! (`octree-scene`'s `Scene::build`) needs nothing of the renderer;
//! `octree-render` reads the same [`Lights`] at render time (mode A) and
//! re-exports them.
//!
//! What this crate must never do: trace rays, make pixels or colours, spawn
//! threads, depend on any Octant crate but `octree-core`, or panic on bad
//! input (every fault is a [`LightError`]).
#![forbid(unsafe_code)]

mod diffuse;
pub mod error;
mod lights;

pub use diffuse::precompute_diffuse;
pub use error::LightError;
pub use lights::{Light, Lights, MAX_LIGHTS};
