//! The coherence schedules: the paper's linear and area schedules (with
//! optional colour coherence) and, beyond the paper, the exact schedule.
//!
//! Each tile is one unit of work with its own state, so the image does not
//! depend on the thread count. For the paper's schedules a tile's first and
//! last rows and columns are references (tiles do not share pixels); their
//! tiles are `16 * spacing + 1` pixels square so that the reference grid
//! fits them, the exact schedule's `16 * spacing`.
//!
//! - `linear` (paper 5.1): every row by `octree_coherence::linear_plan`.
//! - `area` (paper 5.2): blocks by `octree_coherence::area_plan`.
//! - `exact`: no references. Per `spacing x spacing` block, the clearance of
//!   the cone over its rays (`octree_coherence::clearance`); a block whose
//!   cone meets nothing is a miss without rays; every other pixel resumes
//!   its ray at its point just before the clearance
//!   (`octree_coherence::Locator`, `octree_trace::trace_resume`). Equal to
//!   full tracing by construction (`docs/COHERENCE.md`).
//! - Colour coherence (paper 5.3): a pixel whose two sources are its direct
//!   neighbours (`r = 2`) and whose colours differ by less than the
//!   tolerance in every channel gets their mean, untraced. The test comes
//!   before any traversal. A tolerance of 0 turns it off.
//!
//! Not here: the trajectory machinery itself (`octree-coherence`).

use octree_coherence::{Cone, Locator, Restart, Step, Trajectory, area_plan, clearance, linear_plan, trace_between};
use octree_trace::Stats;

use crate::schedule::{FrameContext, Pixel, PixelResult, Provenance, Schedule, Tile, TileOut};

/// The paper's reference spacing (section 5): its linear and area
/// schedules' default.
pub const PAPER_SPACING: u32 = 4;

/// The exact schedule's default block side. Measured at 1600x1200, one
/// thread (`octree render SCENE --schedule exact --spacing S`, fastest of
/// 3): molecule 0.212 / 0.181 / 0.178 s for S = 4 / 8 / 16 (full 0.422),
/// city 0.352 / 0.298 / 0.303 (full 0.566), MRI 0.243 / 0.203 / 0.208
/// (full 0.449): a cone per 8x8 block costs a quarter of the searches of
/// 4x4 and proves almost as much.
pub const EXACT_BLOCK: u32 = 8;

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

impl Coherence {
    /// The spacing a schedule of this kind uses unless told otherwise: the
    /// paper's for linear and area, [`EXACT_BLOCK`] for exact.
    pub fn default_spacing(self) -> u32 {
        match self {
            Coherence::Linear | Coherence::Area => PAPER_SPACING,
            Coherence::Exact => EXACT_BLOCK,
        }
    }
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
    /// A schedule; `spacing` (distance between references, the block side
    /// of `Exact`) is clamped to 2..=16, `colour_tolerance` 0 turns colour
    /// coherence off (`Exact` has none: the tolerance is ignored).
    pub fn new(kind: Coherence, spacing: u32, colour_tolerance: u8) -> CoherentSchedule {
        let spacing = spacing.clamp(2, 16);
        // Colour coherence guesses pixels; the exact schedule never does.
        let colour_tolerance = if kind == Coherence::Exact { 0 } else { colour_tolerance };
        let base = match kind {
            Coherence::Linear => "linear",
            Coherence::Area => "area",
            Coherence::Exact => "exact",
        };
        let mut name = base.to_string();
        if spacing != kind.default_spacing() {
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

impl Schedule for CoherentSchedule {
    fn name(&self) -> &str {
        &self.name
    }

    fn tile_size(&self) -> [u32; 2] {
        // The paper's schedules share their edge pixels between blocks, the
        // exact schedule's blocks do not.
        let side = match self.kind {
            Coherence::Exact => 16 * self.spacing,
            _ => 16 * self.spacing + 1,
        };
        [side, side]
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        if self.kind == Coherence::Exact {
            return self.render_exact(ctx, tile, out);
        }
        // The trajectory store is reused between the tiles of a thread: it is
        // large (a trajectory holds a whole branch), and every entry is
        // written before it is read (`done`), so it needs no clearing.
        let mut traj = SCRATCH.with(|c| c.take());
        let n = tile.n_pixels();
        if traj.len() < n {
            traj.resize(n, Trajectory::default());
        }
        let mut st = TileState {
            tile,
            traj,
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
            Coherence::Exact => unreachable!("handled above"),
        };
        for step in &plan {
            let (px, py) = st.pos(step.at);
            let Some((a, b)) = step.from else {
                self.reference(ctx, &mut st, out, px, py);
                continue;
            };
            if self.tolerance > 0 && step.r == 2 && self.interpolate(&mut st, out, step.at, a, b) {
                continue;
            }
            self.between(ctx, &mut st, out, px, py, a, b);
        }
        SCRATCH.with(|c| c.replace(st.traj));
    }
}

thread_local! {
    /// Per-thread trajectory store of the paper's schedules.
    static SCRATCH: std::cell::RefCell<Vec<Trajectory>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl CoherentSchedule {
    /// Trace a reference pixel from the root and store its trajectory.
    fn reference(&self, ctx: &FrameContext<'_>, st: &mut TileState, out: &mut TileOut, px: u32, py: u32) {
        let ray = ctx.pixel_ray(px, py);
        let mut stats = Stats::default();
        let i = st.idx(px, py);
        st.traj[i] = match &ray.index {
            Some(r) => Trajectory::trace(ctx.tree(), r, ctx.surface(), &mut stats),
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
        let how = match trace_between(
            ctx.tree(),
            &r,
            &st.traj[a],
            &st.traj[b],
            ctx.surface(),
            &mut t,
            &mut stats,
        ) {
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

    /// The exact schedule on one tile (`docs/COHERENCE.md`). Blocks of
    /// `spacing x spacing` pixels; per block the clearance `Z` of the cone
    /// over its pixel rays (`octree_coherence::clearance`): no point of any
    /// of its rays at axial depth below `Z` lies in an occupied leaf. Per
    /// pixel the ray's point `P` just before depth `Z`, the branch of nodes
    /// holding it (`Locator`, cached between pixels), and the traversal
    /// resumed there (`octree_trace::trace_resume`), which finds the first
    /// hit after `P`: the full trace's hit. A block whose cone meets no
    /// occupied leaf is a miss without tracing.
    fn render_exact(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        let tree = ctx.tree();
        let cam = ctx.camera();
        let frame = tree.frame();
        let eye = frame.to_integer(cam.eye());
        let scale = frame.scale();
        let dirf = |x: f64, y: f64| cam.direction(x, y).map(|c| c * scale);
        let mut loc = Locator::new(tree);
        let s = self.spacing;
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
                for py in by..=y1 {
                    for px in bx..=x1 {
                        let ray = ctx.pixel_ray(px, py);
                        let mut stats = Stats::default();
                        let (Some(r), Some((cone, z))) = (ray.index, clear) else {
                            // No cone (degenerate corners) or no integer ray.
                            let hit = ray.index.as_ref().and_then(|r| ctx.trace_ray(r, &mut stats));
                            out.put(ctx, px, py, &PixelResult { ray, hit, stats }, Provenance::Traced);
                            continue;
                        };
                        // P: the ray's point just before depth Z (the margins
                        // cover the fixed-point ray's offset from this one).
                        let w = ray.world.dir();
                        let t = (cone.distance_at_depth(w, z) - margin).max(0.0);
                        let p = [0, 1, 2].map(|a| eye[a] + t * w[a]);
                        let (hit, how) = match loc.resume_at(p, margin) {
                            Some(at) => {
                                out.record_fork_depth(at.nodes.len() - 1);
                                (ctx.resume_ray(&r, &at, &mut stats), Provenance::Restarted)
                            }
                            // P outside the cube (or a tree of one leaf).
                            None => (ctx.trace_ray(&r, &mut stats), Provenance::Traced),
                        };
                        out.put(ctx, px, py, &PixelResult { ray, hit, stats }, how);
                    }
                }
            }
        }
    }
}
