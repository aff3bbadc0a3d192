//! # octree-core
//!
//! The foundation of Octant: voxel octrees in the paper's 2^14 integer cube,
//! in two forms, *volume* (every node kind, for boolean operations) and
//! *shell* (boundary leaves only, for rendering), with attribute channels
//! built only when a scene asks for them, a builder from any [`Solid`], and
//! the checked, compressed `.oct` file format.
//!
//! Conventions: the root is `[0, 2^14)^3`; a cell at
//! depth `d` has edge `2^(14 - d)` and is half-open on every axis; child
//! index = `x<<2 | y<<1 | z`. "Depth" counts down from the root (0 = root,
//! 14 = unit voxels). Where the builder and the tree speak of "levels" they
//! mean depths (a level is the set of nodes at one depth), never heights.
//!
//! What this crate must never do: trace rays, shade, spawn a thread pool or
//! know about pixels; depend on any other Octant crate; panic on bad bytes
//! (every fault in a file is a typed [`Error`]).

#![forbid(unsafe_code)]

pub mod budget;
pub mod build;
pub mod channel;
pub mod csg;
pub mod error;
pub mod frame;
pub mod lod;
mod member_index;
pub mod node;
pub mod solid;
pub mod storage;
pub mod surface;
pub mod tree;

pub use build::{BuildOptions, Progress, build};
pub use channel::{ChannelSpec, Channels, ColourEncoding, Colours, NormalEncoding, Normals};
pub use csg::{Op, combine};
pub use error::{Error, ErrorKind};
pub use frame::{Aabb, CellBox, Frame, MAX_DEPTH, ROOT_EDGE, ROOT_LOG2, child_index, child_index_at};
pub use lod::{Aggregates, ColourFilter};
pub use node::{Child, Masks, Node, NodeKind};
pub use solid::{BoxSolid, Class, Solid, Sphere, Surface, Union};
pub use storage::progressive::{self, Level};
pub use storage::write_atomic;
pub use surface::{SurfaceEncoding, SurfaceFit, Surfaces};
pub use tree::{Form, KindCounts, Memory, Root, Tree};
