//! The exact schedule: equal to full tracing by construction, faster than
//! it (`docs/COHERENCE.md` has the argument and the figures).
//!
//! Per `block x block` pixels, the clearance `Z` of the cone over the
//! block's pixel rays (`octree_coherence::clearance`): no point of any of
//! its rays at axial depth below `Z` lies in an occupied leaf. Per pixel the
//! ray's point `P` just before depth `Z`, the branch of nodes holding it
//! (`octree_coherence::Locator`, cached between pixels), and the traversal
//! resumed there ([`FrameContext::resume_ray`], which refines on the
//! surface planes when the frame does), which finds the first hit after
//! `P`: the full trace's hit. A block whose cone meets no occupied leaf is a
//! miss without rays. It has no colour coherence: it never guesses a pixel.
//!
//! Where the packet kernel has a SIMD path (`octree_trace::Simd`), the
//! blocks the cones do not prove empty are traced in packets from the root
//! instead (full tracing's hits, so the same frame), because a resumed ray
//! alone measured slower than a packet lane (`docs/COHERENCE.md`). The
//! scalar path resumes as above.
//!
//! Not here: the paper's schedules (`coherent`), cones and clearances
//! (`octree-coherence`).

use octree_coherence::{Cone, Locator, clearance};
use octree_trace::{Simd, Stats};

use crate::schedule::{
    FrameContext, PacketScratch, PixelResult, Provenance, Schedule, Tile, TileOut, trace_in_packets,
};

/// The exact schedule's default block side. Measured at 1600x1200, one
/// thread (`octree render SCENE --schedule exact --spacing S`, fastest of
/// 3): molecule 0.212 / 0.181 / 0.178 s for S = 4 / 8 / 16 (full 0.422),
/// city 0.352 / 0.298 / 0.303 (full 0.566), MRI 0.243 / 0.203 / 0.208
/// (full 0.449): a cone per 8x8 block costs a quarter of the searches of
/// 4x4 and proves almost as much. On issue 12's iso512 frame (callgrind,
/// 2026-12-23): 3,525 M instructions with 4x4 blocks against 3,040 M with
/// 8x8 (traversal nodes a pixel 2.21 against 2.75, cone-search nodes 1.10
/// against 0.30); splitting only the blocks whose left or upper neighbour's
/// pixels took more than 3, 5, 8 or 12 node visits each into four 4x4 cones:
/// 3,217 / 3,115 / 3,056 / 3,042 M (the city (9,9): 3,062 / 2,993 / 2,935 /
/// 2,922 M against 2,911 M). Not kept.
pub const EXACT_BLOCK: u32 = 8;

/// The exact schedule with its block side.
#[derive(Clone, Debug)]
pub struct ExactSchedule {
    block: u32,
    name: String,
}

impl ExactSchedule {
    /// A schedule with blocks of `block x block` pixels, clamped to 2..=16.
    pub fn new(block: u32) -> ExactSchedule {
        let block = block.clamp(2, 16);
        let name = if block == EXACT_BLOCK {
            "exact".to_string()
        } else {
            format!("exact-{block}")
        };
        ExactSchedule { block, name }
    }

    /// The block side.
    pub fn block(&self) -> u32 {
        self.block
    }
}

impl Default for ExactSchedule {
    fn default() -> ExactSchedule {
        ExactSchedule::new(EXACT_BLOCK)
    }
}

impl Schedule for ExactSchedule {
    fn name(&self) -> &str {
        &self.name
    }

    fn tile_size(&self) -> [u32; 2] {
        // Blocks do not share pixels: tiles of 16 x 16 blocks.
        [16 * self.block, 16 * self.block]
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        let tree = ctx.tree();
        let cam = ctx.camera();
        let frame = tree.frame();
        let eye = frame.to_integer(cam.eye());
        let dirf = |x: f64, y: f64| frame.dir_to_integer(cam.direction(x, y));
        let mut loc = Locator::new(tree);
        let rays = ctx.tile_rays(tile);
        let mut scratch = PacketScratch::default();
        let s = self.block;
        let (xe, ye) = (tile.x0 + tile.width, tile.y0 + tile.height);
        let margin = octree_coherence::beam::MARGIN;
        for by in (tile.y0..ye).step_by(s as usize) {
            let y1 = (by + s).min(ye) - 1;
            for bx in (tile.x0..xe).step_by(s as usize) {
                let x1 = (bx + s).min(xe) - 1;
                // A single row or column spans no area: widen it by a hair.
                let (ex, ey) = (if x1 == bx { 0.01 } else { 0.0 }, if y1 == by { 0.01 } else { 0.0 });
                let c = |p: u32, e: f64| p as f64 + 0.5 + e;
                let cone = Cone::new(
                    eye,
                    [
                        dirf(c(bx, -ex), c(by, -ey)),
                        dirf(c(x1, ex), c(by, -ey)),
                        dirf(c(x1, ex), c(y1, ey)),
                        dirf(c(bx, -ex), c(y1, ey)),
                    ],
                );
                // The cone's search is work of the schedule: its nodes count.
                let clear = cone.map(|k| {
                    let mut cs = Stats::default();
                    let z = clearance(tree, &k, &mut cs);
                    out.record_work(&cs);
                    (k, z)
                });
                if clear.is_some_and(|(_, z)| z == f64::INFINITY) {
                    // The cone meets no occupied leaf: every pixel misses,
                    // and no ray needs to be made.
                    for py in by..=y1 {
                        for px in bx..=x1 {
                            out.write(px, py, ctx.background(Provenance::Culled));
                        }
                    }
                    continue;
                }
                if ctx.simd() != Simd::Scalar {
                    // The block's rays through the packet kernel: full
                    // tracing's hits (see the module doc).
                    trace_in_packets(ctx, &rays, [bx, by, x1 + 1, y1 + 1], &mut scratch, out);
                    continue;
                }
                for py in by..=y1 {
                    for px in bx..=x1 {
                        // Made in place and filled (`FrameContext::trace_into`).
                        let mut res = PixelResult::untraced(rays.pixel_ray(px, py));
                        let ray = &res.ray;
                        let (Some(r), Some((cone, z))) = (ray.index.as_ref(), clear) else {
                            // No cone (degenerate corners) or no integer ray.
                            ctx.trace_into(&mut res);
                            out.put(ctx, px, py, &res, Provenance::Traced);
                            continue;
                        };
                        // P: the ray's point just before depth Z (the margins
                        // cover the fixed-point ray's offset from this one).
                        let w = ray.world.dir();
                        let t = (cone.distance_at_depth(w, z) - margin).max(0.0);
                        let p = [0, 1, 2].map(|a| eye[a] + t * w[a]);
                        let at = match loc.resume_at(p, margin) {
                            Some(at) => Some(at),
                            // P outside the cube: the ray's first point
                            // inside it, a hair in (no certificate needed).
                            None => match octree_coherence::entry_point(eye, w) {
                                Some((p, spread)) => loc.resume_near_entry(p, spread, margin),
                                None => None,
                            },
                        };
                        let stats = &mut res.stats;
                        let (hit, how) = match at {
                            Some(at) => {
                                out.record_fork_depth(at.nodes.len() - 1);
                                (ctx.resume_ray(r, &at, stats), Provenance::Restarted)
                            }
                            // A tree of one leaf, or no point near the entry.
                            None => (ctx.trace_ray(r, stats), Provenance::Traced),
                        };
                        res.hit = hit;
                        out.put(ctx, px, py, &res, how);
                    }
                }
            }
        }
    }
}
