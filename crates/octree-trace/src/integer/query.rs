//! The one entry point of tracing: a [`Query`] says where a ray's walk
//! starts ([`Start`]: the root, the root through a frame's top grid, a fork
//! node of a reference path, a resume point), what stops it ([`Stop`]: the
//! first occupied leaf, the first leaf whose surface plane the ray meets,
//! the first leaf a caller's filter accepts) and whether the branch to the
//! hit is recorded; [`trace_packet`] is the same query for many rays from
//! the root, on the packet kernel. The surface test's refinement of `t` is
//! applied here, so no caller re-applies it.
//!
//! Level of detail answers with a node or a leaf ([`super::LodHit`]), not a
//! leaf hit, and keeps its own function ([`super::trace_lod`]).

use octree_core::{CellBox, NodeKind, Tree};

use super::packet::{Lanes, Mask, Plain};
use super::walk::First;
use super::{Filtered, LeafFilter, Resume, TopGrid, simd};
use crate::surface::Refine;
use crate::{Hit, IndexRay, Path, Simd, Stats};

/// Where a walk starts.
#[derive(Clone, Copy, Debug, Default)]
pub enum Start<'a> {
    /// At the root.
    #[default]
    Root,
    /// At the root, the top of the tree crossed by the grid's exact line
    /// walk (`TopGrid`, built for the same tree): the same hit as
    /// [`Start::Root`], fewer node visits. A ray that starts inside the cube,
    /// or a query that records its branch, walks from the root.
    Grid(&'a TopGrid<'a>),
    /// Only inside the subtree of `path.nodes[depth]` (cell
    /// `path.cells[depth]`), the ray's state there taken directly: the
    /// restart of coherence at a fork of a reference ray's path. No hit when
    /// nothing inside that subtree is hit. A recorded branch starts with
    /// `path`'s first `depth` entries.
    ///
    /// [`Query::run`] panics if `depth >= path.len`.
    Fork {
        /// The reference ray's branch.
        path: &'a Path,
        /// The depth of the node to restart in.
        depth: usize,
    },
    /// At a point `P` of the ray before which no occupied leaf meets it (the
    /// exact schedule's certificate), walking outwards from the deepest box
    /// of the branch holding `P` ([`Resume`]); given the premise, the hit is
    /// [`Start::Root`]'s.
    ///
    /// [`Query::run`] panics if the branch is empty or its nodes and boxes
    /// differ in length.
    Resume(Resume<'a>),
}

/// What stops a walk.
#[derive(Default)]
pub enum Stop<'a> {
    /// The first occupied leaf; `t` where the ray enters it.
    #[default]
    FirstLeaf,
    /// The first leaf whose stored surface plane the ray meets inside the
    /// cell, `t` on the plane (`crate::surface`); on a tree without the
    /// surface channel, [`Stop::FirstLeaf`].
    Surface,
    /// The first leaf `filter` accepts; `t` where the ray enters it.
    Filter(&'a mut dyn LeafFilter),
}

impl std::fmt::Debug for Stop<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Stop::FirstLeaf => "FirstLeaf",
            Stop::Surface => "Surface",
            Stop::Filter(_) => "Filter",
        })
    }
}

/// One ray's trace: where it starts, what stops it, and where its branch
/// goes. `Query::default()` is the plain first hit from the root
/// ([`super::trace`]).
#[derive(Debug, Default)]
pub struct Query<'a> {
    /// Where the walk starts.
    pub start: Start<'a>,
    /// What stops it.
    pub stop: Stop<'a>,
    /// Where the branch from the root to the hit is written (`len = 0` on a
    /// miss or a hit of a leaf root), when given.
    pub record: Option<&'a mut Path>,
}

impl<'a> Query<'a> {
    /// The plain first hit from the root.
    pub fn new() -> Query<'a> {
        Query::default()
    }

    /// Starting at `start`.
    pub fn start(self, start: Start<'a>) -> Query<'a> {
        Query { start, ..self }
    }

    /// Stopping at `stop`.
    pub fn stop(self, stop: Stop<'a>) -> Query<'a> {
        Query { stop, ..self }
    }

    /// Stopping on surface planes when `on`, else at the first leaf.
    pub fn surface(self, on: bool) -> Query<'a> {
        self.stop(if on { Stop::Surface } else { Stop::FirstLeaf })
    }

    /// Recording the branch to the hit in `path`.
    pub fn record(self, path: &'a mut Path) -> Query<'a> {
        Query {
            record: Some(path),
            ..self
        }
    }

    /// The hit of `ray` in `tree` for this query, with the walk's counters
    /// added to `stats`. O(nodes visited), no allocation; never fails.
    pub fn run(self, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
        let Query { start, stop, record } = self;
        match stop {
            Stop::FirstLeaf => walk(tree, ray, start, First, record, stats),
            Stop::Surface => match Refine::new(tree, ray) {
                None => walk(tree, ray, start, First, record, stats),
                Some(mut r) => walk(tree, ray, start, Filtered(&mut r), record, stats).map(|h| r.apply(h)),
            },
            Stop::Filter(f) => walk(tree, ray, start, Filtered(f), record, stats),
        }
    }
}

/// The walk of one query in mode `mode`.
fn walk<M: super::walk::Mode>(
    tree: &Tree,
    ray: &IndexRay,
    start: Start<'_>,
    mode: M,
    record: Option<&mut Path>,
    stats: &mut Stats,
) -> Option<Hit> {
    match start {
        Start::Root => super::from_root(tree, ray, mode, record, stats),
        Start::Grid(g) => {
            debug_assert!(std::ptr::eq(g.tree(), tree), "the grid is of the traced tree");
            if record.is_some() || ray.start().is_some() {
                super::from_root(tree, ray, mode, record, stats)
            } else {
                super::grid::grid_walk(g, ray, mode, stats)
            }
        }
        Start::Fork { path, depth } => super::from_fork(tree, ray, mode, path, depth, record, stats),
        Start::Resume(at) => super::resume(tree, ray, mode, &at, record, stats),
    }
}

/// First hits of `rays` from the root ([`Query`] with [`Start::Root`] and
/// [`Stop::FirstLeaf`], or [`Stop::Surface`] when `surface`), on the packet
/// kernel's path `simd`: each ray's hit (leaf, cell, `t`) and counters equal
/// its own query's. Consecutive rays are taken the path's lanes at a time
/// (16 on AVX-512, else 8: [`Simd::lanes`]); those of a chunk that share a
/// set-up (main axis and mirroring) and start outside the cube walk
/// together, the others alone. `Simd::active()` is the process's path.
///
/// # Panics
/// If this CPU lacks `simd` ([`Simd::available`]), or `hits` or `stats`
/// differ from `rays` in length.
pub fn trace_packet(
    simd: Simd,
    tree: &Tree,
    rays: &[IndexRay],
    surface: bool,
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    assert!(
        hits.len() == rays.len() && stats.len() == rays.len(),
        "one hit and one counter per ray"
    );
    if !surface || tree.channels().surface.is_none() || tree.channels().normal.is_none() {
        simd::packets(simd, tree, rays, &mut Plain, hits, stats);
        return;
    }
    for ((rays, hits), stats) in rays
        .chunks(SURFACE_RUN)
        .zip(hits.chunks_mut(SURFACE_RUN))
        .zip(stats.chunks_mut(SURFACE_RUN))
    {
        let mut lanes = Surfaces(std::array::from_fn(|i| rays.get(i).and_then(|r| Refine::new(tree, r))));
        simd::packets(simd, tree, rays, &mut lanes, hits, stats);
        for (h, r) in hits.iter_mut().zip(&lanes.0) {
            if let (Some(hit), Some(r)) = (*h, r) {
                *h = Some(r.apply(hit));
            }
        }
    }
}

/// Rays per call of the kernel when each ray carries a surface test: a
/// multiple of every path's lanes, so the packets are the ones a single
/// call forms.
const SURFACE_RUN: usize = 64;

/// The surface tests of one run of rays, one per ray (`None` only past the
/// run's rays: the tree has the channel).
struct Surfaces<'t>([Option<Refine<'t>>; SURFACE_RUN]);

impl Lanes for Surfaces<'_> {
    const TESTS_LEAVES: bool = true;
    #[inline(always)]
    fn accept(&mut self, i: usize, leaf: u32, kind: NodeKind, cell: CellBox) -> bool {
        self.0[i].as_mut().is_none_or(|r| r.accept(leaf, kind, cell))
    }
    /// The leaf's plane decoded once for the packet, then each crossing
    /// lane's own test.
    #[inline(always)]
    fn accept_lanes(&mut self, base: usize, crossing: Mask, leaf: u32, _kind: NodeKind, cell: CellBox) -> Mask {
        let first = base + crossing.trailing_zeros() as usize;
        let plane = self.0[first].as_ref().and_then(|r| r.plane(leaf, cell));
        let mut taken = crossing;
        let mut m = crossing;
        while m != 0 {
            let l = m.trailing_zeros() as usize;
            m &= m - 1;
            let Some(r) = self.0[base + l].as_mut() else { continue };
            let take = match &plane {
                None => r.take_without_plane(),
                Some(p) => r.take(p),
            };
            if !take {
                taken &= !(1 << l);
            }
        }
        taken
    }
    fn alone(&mut self, i: usize, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
        match self.0[i].as_mut() {
            None => super::from_root(tree, ray, First, None, stats),
            // Not applied here: the caller applies every lane's refinement.
            Some(r) => super::from_root(tree, ray, Filtered(r), None, stats),
        }
    }
}

/// [`trace_packet`] with one caller's filter per ray (`filters[i]` for
/// `rays[i]`): each hit the first leaf its own filter accepts. For tests
/// only (`testing::packet_with_filters`), which prove the kernel's leaf
/// tests with filters of their own; the public form is the surface test's.
#[cfg(feature = "reference")]
pub(crate) fn trace_packet_filtered<F: LeafFilter>(
    simd: Simd,
    tree: &Tree,
    rays: &[IndexRay],
    filters: &mut [F],
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    assert_eq!(filters.len(), rays.len(), "one filter per ray");
    simd::packets(simd, tree, rays, &mut Filters(filters), hits, stats);
}

/// One caller's [`LeafFilter`] per ray.
#[cfg(feature = "reference")]
struct Filters<'f, F>(&'f mut [F]);

#[cfg(feature = "reference")]
impl<F: LeafFilter> Lanes for Filters<'_, F> {
    const TESTS_LEAVES: bool = true;
    #[inline(always)]
    fn accept(&mut self, i: usize, leaf: u32, kind: NodeKind, cell: CellBox) -> bool {
        self.0[i].accept(leaf, kind, cell)
    }
    fn alone(&mut self, i: usize, tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
        super::from_root(tree, ray, Filtered(&mut self.0[i]), None, stats)
    }
}
