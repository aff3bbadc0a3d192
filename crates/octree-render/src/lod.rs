//! View-dependent rendering: [`LodSchedule`] traces every pixel with
//! `octree_trace::trace_lod` and shades a node hit from the tree's node
//! aggregates (mean normal, aggregate colour).
//!
//! Ids: a node hit is written to the id buffer as `NODE_ID | node`, so a
//! comparison against the exact render counts it as a different voxel (the
//! honest mismatch figure). Threshold 0 delegates to [`FullSchedule`], so it
//! is the exact render bit for bit.
//!
//! Not here: the aggregates themselves (`octree_core::lod`), the traversal.

use octree_core::{CellBox, Tree};
use octree_trace::{Lod, LodHit, LodTarget, Stats, trace_lod};

use crate::camera::Camera;
use crate::error::{RenderError, RenderErrorKind};
use crate::schedule::{FrameContext, FullSchedule, MISS, Pixel, PixelResult, Provenance, Schedule, Tile, TileOut};
use crate::shade::{Shading, entry_face_normal};

/// Bit set in the id of a pixel that shows a node (the rest is the node).
pub const NODE_ID: u32 = 1 << 31;

/// Every pixel traced from the root, stopping at nodes smaller than
/// `threshold` pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LodSchedule {
    /// Projected size in pixels below which a node is shaded as one; 0 is
    /// exact.
    pub threshold: f64,
}

impl LodSchedule {
    /// Check that `tree` can be rendered at this threshold.
    ///
    /// # Errors
    /// `RenderErrorKind::Tree` for a positive threshold on a tree without
    /// aggregates (build them with `Tree::with_aggregates`), or a threshold
    /// that is negative or not finite.
    pub fn check(&self, tree: &Tree) -> Result<(), RenderError> {
        if !(self.threshold.is_finite() && self.threshold >= 0.0) {
            return Err(RenderError::new(RenderErrorKind::Tree(format!(
                "LOD threshold {} must be finite and >= 0",
                self.threshold
            ))));
        }
        if self.threshold > 0.0 && tree.aggregates().is_none() {
            return Err(RenderError::new(RenderErrorKind::Tree(
                "a LOD threshold needs node aggregates (Tree::with_aggregates)".into(),
            )));
        }
        Ok(())
    }

    /// The traversal rule for `camera`: one pixel subtends `fov_y / height`.
    pub fn lod(&self, camera: &Camera) -> Lod {
        Lod {
            pixel_angle: camera.fov_y().to_radians() / camera.height() as f64,
            threshold: self.threshold,
        }
    }
}

impl Schedule for LodSchedule {
    fn name(&self) -> &str {
        "lod"
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        if self.threshold <= 0.0 || ctx.tree().aggregates().is_none() {
            return FullSchedule.render_tile(ctx, tile, out);
        }
        let lod = self.lod(ctx.camera());
        for py in tile.y0..tile.y0 + tile.height {
            for px in tile.x0..tile.x0 + tile.width {
                let ray = ctx.pixel_ray(px, py);
                let mut stats = Stats::default();
                let hit = ray
                    .index
                    .as_ref()
                    .and_then(|r| trace_lod(ctx.tree(), r, &lod, &mut stats));
                // Counted as one root traversal, with no leaf hit for shading.
                let res = PixelResult { ray, hit: None, stats };
                out.record(&res, crate::schedule::TraceOrigin::Root);
                let pixel = match (hit, &ray.index) {
                    (Some(h), Some(r)) => shade(ctx, &h, r.origin(), r.dir()),
                    _ => Pixel {
                        colour: ctx.shading().background,
                        leaf: MISS,
                        depth: f32::INFINITY,
                        how: Provenance::Traced,
                    },
                };
                out.write(px, py, pixel);
            }
        }
    }
}

fn shade(ctx: &FrameContext<'_>, h: &LodHit, origin: [f64; 3], dir: [f64; 3]) -> Pixel {
    let (colour, id) = match h.target {
        LodTarget::Leaf { leaf, kind } => (
            ctx.shading().shade_leaf(ctx.tree(), leaf, kind, &h.cell, origin, dir),
            leaf,
        ),
        LodTarget::Node(node) => (
            shade_node(ctx.shading(), ctx.tree(), node, &h.cell, origin, dir),
            NODE_ID | node,
        ),
    };
    Pixel {
        colour,
        leaf: id,
        depth: h.t as f32,
        how: Provenance::Traced,
    }
}

/// The colour of node `node` (cell `cell`) from its aggregates: its
/// aggregate colour (or the object colour) lit by its mean normal (or the
/// entry face's normal without normals). Precomputed lighting has no
/// per-node value, so it also lights from the mean normal. O(lights).
///
/// # Panics
/// If the tree has no aggregates.
pub fn shade_node(
    shading: &Shading,
    tree: &Tree,
    node: u32,
    cell: &CellBox,
    origin: [f64; 3],
    dir: [f64; 3],
) -> [u8; 3] {
    let a = tree.aggregates().expect("LodSchedule checks for aggregates");
    let base = a.colour(node).unwrap_or(shading.object_colour);
    let n = a.normal(node).unwrap_or_else(|| entry_face_normal(cell, origin, dir));
    let intensity = shading.lights.intensity(n);
    base.map(|c| crate::shade::channel(c as f32 * intensity))
}
