//! # octree-render
//!
//! Everything between a traced ray and a picture: the camera (central
//! projection, one primary ray per pixel centre; [`Camera::overview`] for a
//! tree without a scene), shading (Lambert plus ambient from stored normals,
//! or from a precomputed diffuse channel: the paper's two lighting modes; the
//! lights and the channel's filling live below, in `octree-light`), the pixel-scheduler interface that coherence
//! schedules plug into ([`Schedule`], with [`FullSchedule`] as full tracing;
//! [`schedule_by_name`] the one mapping from a name and options to one),
//! parallel frames on a local thread pool, frame statistics, the paper's
//! back-to-front direct renderer for comparison, frame comparison (differing
//! pixels, PSNR) and atomic image output.
//!
//! Determinism: a frame is the same bit for bit whatever the thread count,
//! because the image is cut into a fixed grid of tiles and each tile's work
//! depends only on that tile.
//!
//! Sub-voxel hits: with `RenderOptions::surface` and a tree that carries the
//! surface channel, every schedule traces through
//! [`schedule::FrameContext::trace_ray`], which hands the traversal
//! `octree_trace::surface::Refine` as its leaf filter, so hits lie on the
//! stored planes and the exact schedule still equals full tracing.
//!
//! What this crate must never do: change a traversal's result (every hit it
//! shades comes from `octree_trace`, refined or not by `octree_trace`'s own
//! surface test), load scene files (that is `octree-scene`), or print: it
//! returns values and errors, callers report.
#![forbid(unsafe_code)]

pub mod camera;
pub mod coherent;
pub mod compare;
pub mod direct;
pub mod error;
pub mod exact;
pub mod framing;
pub mod lod;
mod math;
pub mod named;
pub mod output;
pub mod render;
pub mod schedule;
pub mod shade;

pub use camera::{Camera, MAX_IMAGE_SIDE};
pub use coherent::{Coherence, CoherentSchedule, PAPER_SPACING};
pub use compare::{Comparison, compare, compare_rgb};
pub use direct::render_direct;
pub use error::{RenderError, RenderErrorKind};
pub use exact::{EXACT_BLOCK, ExactSchedule};
pub use framing::{FRAMING_DIR, FRAMING_FOV_Y, FRAMING_UP, bounding_sphere, framing_camera, turntable};
pub use lod::{LodSchedule, NODE_ID, shade_node};
pub use named::{SCHEDULE_NAMES, SPACINGS, schedule_by_name};
/// Lights and the precomputed diffuse channel live below the renderer, in
/// `octree-light`; they are re-exported here for callers that render.
pub use octree_light::{Light, LightError, Lights, MAX_LIGHTS, precompute_diffuse};
pub use output::{write_atomic, write_depth, write_ids, write_png};
pub use render::{
    FrameStats, RenderOptions, RenderProgress, RenderedFrame, count_effective, render, render_with_progress,
};
pub use schedule::{
    FanBuffers, FrameContext, FullSchedule, MISS, PacketBuffers, Pixel, PixelRay, PixelResult, Provenance, Schedule,
    Tile, TileOut, TileRays, TileStats, TraceOrigin,
};
pub use shade::{Lighting, Shading, entry_face_normal};
