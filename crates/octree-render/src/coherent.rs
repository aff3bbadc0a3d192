//! The coherence schedules: the paper's linear and area schedules (with
//! optional colour coherence) and, beyond the paper, the exact schedule.
//!
//! Each tile is one unit of work with its own trajectory store, so the image
//! does not depend on the thread count. A tile's first and last rows and
//! columns are references (tiles do not share pixels); tiles are
//! `16 * spacing + 1` pixels square so that the reference grid fits them.
//!
//! - `linear` (paper 5.1): every row by `octree_coherence::linear_plan`.
//! - `area` (paper 5.2): blocks by `octree_coherence::area_plan`.
//! - `exact`: the area plan's references, then every other pixel of a
//!   `spacing x spacing` block restarted at the fork node of the block's four
//!   corner references and accepted only when its hit is nearer than the
//!   cone clearance of the block outside that fork box
//!   (`octree_coherence::clearance`); otherwise traced from the root. Equal
//!   to full tracing by construction (`docs/COHERENCE.md`).
//! - Colour coherence (paper 5.3): a pixel whose two sources are its direct
//!   neighbours (`r = 2`) and whose colours differ by less than the
//!   tolerance in every channel gets their mean, untraced. The test comes
//!   before any traversal. A tolerance of 0 turns it off.
//!
//! Not here: the trajectory machinery itself (`octree-coherence`).

use octree_coherence::{Cone, Restart, Step, Trajectory, area_plan, clearance, linear_plan, trace_between};
use octree_core::CellBox;
use octree_trace::{Path, Stats, trace_from};

use crate::schedule::{FrameContext, Pixel, PixelResult, Provenance, Schedule, Tile, TileOut};

/// Which coherence schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Coherence {
    /// The paper's linear schedule.
    Linear,
    /// The paper's area schedule.
    Area,
    /// The exact schedule (equal to full tracing by construction).
    Exact,
}

/// A coherence schedule with its spacing and colour tolerance.
#[derive(Clone, Debug)]
pub struct CoherentSchedule {
    kind: Coherence,
    spacing: u32,
    tolerance: u8,
    name: String,
}

impl CoherentSchedule {
    /// A schedule; `spacing` (distance between references) is clamped to
    /// 2..=16, `colour_tolerance` 0 turns colour coherence off.
    pub fn new(kind: Coherence, spacing: u32, colour_tolerance: u8) -> CoherentSchedule {
        let spacing = spacing.clamp(2, 16);
        let base = match kind {
            Coherence::Linear => "linear",
            Coherence::Area => "area",
            Coherence::Exact => "exact",
        };
        let mut name = base.to_string();
        if spacing != 4 {
            name = format!("{name}-{spacing}");
        }
        if colour_tolerance > 0 {
            name = format!("{name}+colour");
        }
        CoherentSchedule {
            kind,
            spacing,
            tolerance: colour_tolerance,
            name,
        }
    }

    /// The kind.
    pub fn kind(&self) -> Coherence {
        self.kind
    }

    /// Distance between reference pixels.
    pub fn spacing(&self) -> u32 {
        self.spacing
    }
}

/// Per-tile state: the trajectory of every finished pixel.
struct TileState {
    tile: Tile,
    traj: Vec<Trajectory>,
    done: Vec<bool>,
}

impl TileState {
    fn idx(&self, px: u32, py: u32) -> usize {
        (py - self.tile.y0) as usize * self.tile.width as usize + (px - self.tile.x0) as usize
    }
    fn pos(&self, i: usize) -> (u32, u32) {
        let w = self.tile.width as usize;
        (self.tile.x0 + (i % w) as u32, self.tile.y0 + (i / w) as u32)
    }
}

/// The exact schedule's certificate for one block.
#[derive(Clone, Copy)]
struct Block {
    /// Path to the fork node of the block's corners and its depth; `None`
    /// when a corner misses or they fork at the root.
    fork: Option<(Path, usize)>,
    /// Clearance of the block's cone outside the fork box, integer units.
    clear: f64,
}

impl Schedule for CoherentSchedule {
    fn name(&self) -> &str {
        &self.name
    }

    fn tile_size(&self) -> [u32; 2] {
        let side = 16 * self.spacing + 1;
        [side, side]
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        let n = tile.n_pixels();
        let mut st = TileState {
            tile,
            traj: vec![Trajectory::default(); n],
            done: vec![false; n],
        };
        let (w, h, s) = (tile.width as usize, tile.height as usize, self.spacing as usize);
        let plan: Vec<Step> = match self.kind {
            Coherence::Linear => {
                let row = linear_plan(w, s);
                (0..h)
                    .flat_map(|y| {
                        row.iter().map(move |p| Step {
                            at: y * w + p.at,
                            from: p.from.map(|(a, b)| (y * w + a, y * w + b)),
                            r: p.r,
                        })
                    })
                    .collect()
            }
            Coherence::Area => area_plan(w, h, s),
            // Every block needs its four corners before its first pixel: all
            // references first, then the rest in area order.
            Coherence::Exact => {
                let (refs, rest): (Vec<Step>, Vec<Step>) =
                    area_plan(w, h, s).into_iter().partition(|p| p.from.is_none());
                refs.into_iter().chain(rest).collect()
            }
        };
        // Blocks of the exact schedule, computed when first needed.
        let (nbx, nby) = (
            w.saturating_sub(1).div_ceil(s).max(1),
            h.saturating_sub(1).div_ceil(s).max(1),
        );
        let mut blocks: Vec<Option<Block>> = vec![None; nbx * nby];
        for step in &plan {
            let (px, py) = st.pos(step.at);
            let Some((a, b)) = step.from else {
                self.reference(ctx, &mut st, out, px, py);
                continue;
            };
            if self.tolerance > 0 && step.r == 2 && self.interpolate(&mut st, out, step.at, a, b) {
                continue;
            }
            match self.kind {
                Coherence::Exact => {
                    let (lx, ly) = ((px - tile.x0) as usize, (py - tile.y0) as usize);
                    let (bx, by) = ((lx / s).min(nbx - 1), (ly / s).min(nby - 1));
                    let bi = by * nbx + bx;
                    if blocks[bi].is_none() {
                        blocks[bi] = Some(self.block(ctx, &st, bx, by, out));
                    }
                    let block = blocks[bi].as_ref().expect("just computed");
                    self.exact_pixel(ctx, &mut st, out, px, py, block);
                }
                _ => self.between(ctx, &mut st, out, px, py, a, b),
            }
        }
    }
}

impl CoherentSchedule {
    /// Trace a reference pixel from the root and store its trajectory.
    fn reference(&self, ctx: &FrameContext<'_>, st: &mut TileState, out: &mut TileOut, px: u32, py: u32) {
        let ray = ctx.pixel_ray(px, py);
        let mut stats = Stats::default();
        let i = st.idx(px, py);
        st.traj[i] = match &ray.index {
            Some(r) => Trajectory::trace(ctx.tree(), r, &mut stats),
            None => Trajectory::default(),
        };
        st.done[i] = true;
        let res = PixelResult {
            ray,
            hit: st.traj[i].hit,
            stats,
        };
        out.put(ctx, px, py, &res, Provenance::Traced);
    }

    /// Colour coherence: the mean of the two sources when they differ by
    /// less than the tolerance. The pixel inherits source `a`'s trajectory.
    fn interpolate(&self, st: &mut TileState, out: &mut TileOut, at: usize, a: usize, b: usize) -> bool {
        let (pa, pb, pat) = (st.pos(a), st.pos(b), st.pos(at));
        let (ca, cb) = (out.colour(pa.0, pa.1), out.colour(pb.0, pb.1));
        if (0..3).any(|k| ca[k].abs_diff(cb[k]) >= self.tolerance) {
            return false;
        }
        let colour = [0, 1, 2].map(|k| ((ca[k] as u16 + cb[k] as u16).div_ceil(2)) as u8);
        let leaf = out.leaf(pa.0, pa.1);
        let depth = st.traj[a].hit.map_or(f32::INFINITY, |h| h.t as f32);
        out.write(
            pat.0,
            pat.1,
            Pixel {
                colour,
                leaf,
                depth,
                how: Provenance::Interpolated,
            },
        );
        st.traj[at] = st.traj[a];
        st.done[at] = true;
        true
    }

    /// The paper's intermediate pixel: restart at the fork node of `a`, `b`.
    #[allow(clippy::too_many_arguments)] // The tile's whole state for one pixel.
    fn between(
        &self,
        ctx: &FrameContext<'_>,
        st: &mut TileState,
        out: &mut TileOut,
        px: u32,
        py: u32,
        a: usize,
        b: usize,
    ) {
        let ray = ctx.pixel_ray(px, py);
        let i = st.idx(px, py);
        let mut stats = Stats::default();
        let Some(r) = ray.index else {
            st.traj[i] = Trajectory::default();
            st.done[i] = true;
            out.put(ctx, px, py, &PixelResult { ray, hit: None, stats }, Provenance::Traced);
            return;
        };
        let mut t = Trajectory::default();
        let how = match trace_between(ctx.tree(), &r, &st.traj[a], &st.traj[b], &mut t, &mut stats) {
            Restart::Root => Provenance::Traced,
            Restart::Fork { depth } => {
                out.record_fork_depth(depth as usize);
                Provenance::Restarted
            }
            Restart::Fallback { depth } => {
                out.record_fork_depth(depth as usize);
                // The failed restart counts as a traversal from a fork node.
                out.record(
                    &PixelResult {
                        ray,
                        hit: None,
                        stats: Stats::default(),
                    },
                    crate::schedule::TraceOrigin::Fork,
                );
                Provenance::FellBack
            }
        };
        st.traj[i] = t;
        st.done[i] = true;
        out.put(ctx, px, py, &PixelResult { ray, hit: t.hit, stats }, how);
    }

    /// The certificate of block `(bx, by)` of the tile: the fork node of its
    /// four corner references and the clearance of its cone outside it.
    fn block(&self, ctx: &FrameContext<'_>, st: &TileState, bx: usize, by: usize, out: &mut TileOut) -> Block {
        let tile = st.tile;
        let s = self.spacing;
        let x0 = tile.x0 + bx as u32 * s;
        let y0 = tile.y0 + by as u32 * s;
        let x1 = (x0 + s).min(tile.x0 + tile.width - 1);
        let y1 = (y0 + s).min(tile.y0 + tile.height - 1);
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
        let none = Block { fork: None, clear: 0.0 };
        if corners.iter().any(|&(x, y)| !st.done[st.idx(x, y)]) {
            return none;
        }
        // The fork of the corners that hit. Corners that miss change nothing
        // in the argument (it rests on the cone and the fork box only), so a
        // block on a silhouette still restarts.
        let trajs = corners.map(|(x, y)| &st.traj[st.idx(x, y)]);
        let mut hitting = trajs.iter().filter(|t| t.hit.is_some());
        let Some(first) = hitting.next() else { return none };
        let common = hitting.fold(first.path.len as usize, |n, t| n.min(first.path.common_len(&t.path)));
        if common == 0 {
            return none;
        }
        let depth = common - 1;
        let path = first.path;
        let fork_cell: CellBox = path.cells[depth];
        // The cone over the block's pixel centres, in the integer frame.
        let cam = ctx.camera();
        let frame = ctx.tree().frame();
        let eye = frame.to_integer(cam.eye());
        let dir = |x: u32, y: u32| cam.direction(x as f64 + 0.5, y as f64 + 0.5).map(|c| c * frame.scale());
        // A single row or column spans no area: widen it by a hair.
        let (ex, ey) = (if x1 == x0 { 0.01 } else { 0.0 }, if y1 == y0 { 0.01 } else { 0.0 });
        let dirf = |x: f64, y: f64| cam.direction(x, y).map(|c| c * frame.scale());
        let cx = |x: u32, e: f64| x as f64 + 0.5 + e;
        let cone = Cone::new(
            eye,
            [
                dirf(cx(x0, -ex), cx(y0, -ey)),
                dirf(cx(x1, ex), cx(y0, -ey)),
                dirf(cx(x1, ex), cx(y1, ey)),
                dirf(cx(x0, -ex), cx(y1, ey)),
            ],
        );
        let Some(cone) = cone else { return none };
        // Only hits up to a little beyond the farthest corner can be
        // accepted, so the search stops there.
        let voxel = (1u32 << (14 - ctx.tree().depth() as u32)) as f64;
        let far = corners
            .iter()
            .zip(trajs.iter())
            .map(|(&(x, y), t)| {
                let d = dir(x, y);
                t.hit.map_or(0.0, |h| h.t) * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .fold(0.0, f64::max);
        let cap = far * 1.01 + 4.0 * voxel;
        let mut stats = Stats::default();
        let clear = clearance(ctx.tree(), &cone, Some(fork_cell), cap, &mut stats);
        // The cone traversal is work of the schedule: count its nodes.
        out.record(
            &PixelResult {
                ray: ctx.pixel_ray(x0, y0),
                hit: None,
                stats,
            },
            crate::schedule::TraceOrigin::Fork,
        );
        Block {
            fork: Some((path, depth)),
            clear,
        }
    }

    /// An exact-schedule pixel: restart at the block's fork node, accept the
    /// hit if it is nearer than the clearance, else trace from the root.
    fn exact_pixel(
        &self,
        ctx: &FrameContext<'_>,
        st: &mut TileState,
        out: &mut TileOut,
        px: u32,
        py: u32,
        block: &Block,
    ) {
        let ray = ctx.pixel_ray(px, py);
        let i = st.idx(px, py);
        let mut stats = Stats::default();
        st.done[i] = true;
        // Trace straight into the store: no trajectory is copied.
        let t = &mut st.traj[i];
        let Some(r) = ray.index else {
            *t = Trajectory::default();
            out.put(ctx, px, py, &PixelResult { ray, hit: None, stats }, Provenance::Traced);
            return;
        };
        let mut how = Provenance::Traced;
        if let Some((path, depth)) = &block.fork {
            out.record_fork_depth(*depth);
            t.hit = trace_from(ctx.tree(), &r, path, *depth, &mut t.path, &mut stats);
            let d = r.dir();
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if let Some(h) = t.hit
                && h.t * len < block.clear - octree_coherence::beam::MARGIN
            {
                out.put(
                    ctx,
                    px,
                    py,
                    &PixelResult { ray, hit: t.hit, stats },
                    Provenance::Restarted,
                );
                return;
            }
            out.record(
                &PixelResult { ray, hit: None, stats },
                crate::schedule::TraceOrigin::Fork,
            );
            stats = Stats::default();
            how = Provenance::FellBack;
        }
        t.hit = octree_trace::trace_path(ctx.tree(), &r, &mut t.path, &mut stats);
        out.put(ctx, px, py, &PixelResult { ray, hit: t.hit, stats }, how);
    }
}
