//! The paper's coherence schedules: linear and area (with optional colour
//! coherence). The exact schedule, beyond the paper, is `exact`.
//!
//! Each tile is one unit of work with its own state, so the image does not
//! depend on the thread count. A tile's first and last rows and columns are
//! references (tiles do not share pixels); tiles are `16 * spacing + 1`
//! pixels square so that the reference grid fits them.
//!
//! - `linear` (paper 5.1): every row by `octree_coherence::linear_plan`.
//! - `area` (paper 5.2): blocks by `octree_coherence::area_plan`.
//! - Colour coherence (paper 5.3): a pixel whose two sources are its direct
//!   neighbours (`r = 2`) and whose colours differ by less than the
//!   tolerance in every channel gets their mean, untraced. The test comes
//!   before any traversal. A tolerance of 0 turns it off.
//!
//! Not here: the trajectory machinery itself (`octree-coherence`).

use octree_coherence::{Restart, Step, Trajectory, area_plan, linear_plan, trace_between};
use octree_trace::Stats;

use crate::schedule::{FrameContext, Pixel, PixelResult, Provenance, Schedule, Tile, TileOut};

/// The paper's reference spacing (section 5): its linear and area
/// schedules' default.
pub const PAPER_SPACING: u32 = 4;

/// Which of the paper's coherence schedules.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Coherence {
    /// The paper's linear schedule.
    Linear,
    /// The paper's area schedule.
    Area,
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
        };
        let mut name = base.to_string();
        if spacing != PAPER_SPACING {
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
        // References on the tiles' edges: the reference grid fits.
        [16 * self.spacing + 1, 16 * self.spacing + 1]
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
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
}
