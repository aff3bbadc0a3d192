//! # octree-coherence
//!
//! Trajectory coherence (paper section 5): the trajectories of reference
//! rays, the common path of two trajectories, the restart of an intermediate
//! ray at the fork node with a fallback to a full trace, the pixel orders of
//! the linear and area schedules as index plans, and, beyond the paper, what
//! the exact schedule stands on: the clearance of a conservative cone over a
//! block of rays (no occupied leaf nearer than it along the cone's axis) and
//! a cached point location that turns the ray's point before the clearance
//! into a branch for `octree_trace::Start::Resume`, or, for a ray whose
//! certificate ends before the cube, the branch at its entry
//! (`entry_point`, `Locator::resume_near_entry`).
//!
//! What this crate must never do: know about colours, shading, images or
//! threads (the schedules that use it live in `octree-render`); change what
//! a traversal returns.
#![forbid(unsafe_code)]

pub mod beam;
pub mod fork;
pub mod locate;
pub mod plan;

pub use beam::{Cone, clearance};
pub use fork::{Restart, Trajectory, fork_depth, trace_between};
pub use locate::{Locator, entry_point};
pub use plan::{Step, area_plan, linear_plan};
