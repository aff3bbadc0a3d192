//! The pixel-scheduler interface: how a frame's pixels get their hits.
//!
//! The renderer cuts the image into a fixed grid of [`Tile`]s (the size is
//! the schedule's choice, see [`Schedule::tile_size`]) and hands each tile,
//! on some worker thread, to [`Schedule::render_tile`] with a shared
//! [`FrameContext`] and the tile's own [`TileOut`]. A schedule decides, pixel
//! by pixel, whether to trace fully from the root
//! ([`FrameContext::trace_pixel`]), to restart from a fork node (it builds
//! the ray with [`FrameContext::pixel_ray`] and calls
//! an `octree_trace::Query` from `Start::Fork` itself), or to fill a pixel by interpolation;
//! it writes every pixel of its tile and records every traversal it makes.
//!
//! Determinism contract: a schedule's output for a tile must depend only on
//! the tile (not on other tiles, thread identity or timing), so frames are
//! bit-identical for any thread count. State carried between pixels (path
//! caches) lives inside one `render_tile` call.
//!
//! [`FullSchedule`], full tracing, is the first schedule (each pixel's ray
//! from the root, through the frame's top grid, `octree_trace::Start::Grid`);
//! the coherence schedules of `octree-coherence` come later.
//!
//! Not here: threads and timing (see `render`), shading rules (see `shade`).

use octree_core::{Frame, ROOT_EDGE, Tree};
use octree_trace::{Hit, IndexRay, Query, Resume, Simd, Start, Stats, TopGrid, WorldRay};

use crate::camera::Camera;
use crate::math::slab_entry;
use crate::shade::Shading;

/// Hit-leaf id of a pixel whose ray hits nothing.
pub const MISS: u32 = u32::MAX;

/// A rectangle of pixels: columns `x0 .. x0 + width`, rows `y0 .. y0 + height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Tile {
    /// First column.
    pub x0: u32,
    /// First row (row 0 is the top of the image).
    pub y0: u32,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

impl Tile {
    /// Whether pixel `(px, py)` lies in this tile.
    #[inline]
    pub fn contains(&self, px: u32, py: u32) -> bool {
        px >= self.x0 && px - self.x0 < self.width && py >= self.y0 && py - self.y0 < self.height
    }

    /// Number of pixels.
    pub fn n_pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// The fixed grid of tiles of `size` covering a `width x height` image,
    /// row-major from the top left; tiles on the right and bottom edges are
    /// clipped. A zero size component counts as the whole image side.
    pub fn grid(width: u32, height: u32, size: [u32; 2]) -> Vec<Tile> {
        let tw = if size[0] == 0 { width } else { size[0].min(width) };
        let th = if size[1] == 0 { height } else { size[1].min(height) };
        let mut tiles = Vec::new();
        let mut y0 = 0;
        while y0 < height {
            let mut x0 = 0;
            while x0 < width {
                tiles.push(Tile {
                    x0,
                    y0,
                    width: tw.min(width - x0),
                    height: th.min(height - y0),
                });
                x0 += tw;
            }
            y0 += th;
        }
        tiles
    }
}

/// How a pixel got its value (kept per pixel for checking and statistics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Provenance {
    /// The schedule never wrote this pixel (a schedule bug; shown as
    /// background).
    #[default]
    NotWritten = 0,
    /// Traced in full from the root.
    Traced = 1,
    /// Traced from a fork node of a common path.
    Restarted = 2,
    /// A restart found nothing in the fork subtree; traced again from the root.
    FellBack = 3,
    /// Filled by interpolating neighbours (colour coherence); not traced.
    Interpolated = 4,
    /// Drawn by the back-to-front direct renderer (no ray traced).
    Drawn = 5,
    /// A miss proven without tracing: the exact schedule's cone over the
    /// pixel's block meets no occupied leaf.
    Culled = 6,
}

/// Where a traversal started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceOrigin {
    /// At the root.
    Root,
    /// At a fork node.
    Fork,
}

/// A pixel's primary ray, in both frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelRay {
    /// World units, unit direction: `t` is the distance from the eye.
    pub world: WorldRay,
    /// The tree's integer frame, same `t`; `None` if the conversion rejected
    /// the ray (a direction that underflows in the frame): such a pixel
    /// shows the background.
    pub index: Option<IndexRay>,
}

/// The outcome of one traversal for one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelResult {
    /// The ray traced.
    pub ray: PixelRay,
    /// The first leaf hit, if any.
    pub hit: Option<Hit>,
    /// The traversal's counters.
    pub stats: Stats,
}

impl PixelResult {
    /// The result for `ray` before any traversal: no hit, no counters.
    #[inline(always)]
    pub fn untraced(ray: PixelRay) -> PixelResult {
        PixelResult {
            ray,
            hit: None,
            stats: Stats::default(),
        }
    }
}

/// One finished pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pixel {
    /// RGB colour.
    pub colour: [u8; 3],
    /// Hit leaf index, or [`MISS`].
    pub leaf: u32,
    /// Hit distance from the eye (world units), `f32::INFINITY` for a miss.
    pub depth: f32,
    /// How the pixel was computed.
    pub how: Provenance,
}

/// Counters of one tile (summed over the frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TileStats {
    /// Traversals started at the root (including fallbacks).
    pub root_traces: u64,
    /// Traversals started at a fork node.
    pub fork_restarts: u64,
    /// Pixels whose restart failed and which were traced again from the root.
    pub fallbacks: u64,
    /// Pixels filled by interpolation.
    pub interpolated: u64,
    /// Pixels whose value is a hit.
    pub hits: u64,
    /// Intermediate nodes visited, over all traversals.
    pub nodes_visited: u64,
    /// Leaves tested, over all traversals.
    pub leaves_tested: u64,
    /// Sum of the fork depths of the restarts (for the mean).
    pub fork_depth_sum: u64,
    /// Pixels proven to miss without a traversal.
    pub culled: u64,
}

impl TileStats {
    /// Add another tile's counters.
    pub fn add(&mut self, o: &TileStats) {
        self.root_traces += o.root_traces;
        self.fork_restarts += o.fork_restarts;
        self.fallbacks += o.fallbacks;
        self.interpolated += o.interpolated;
        self.hits += o.hits;
        self.nodes_visited += o.nodes_visited;
        self.leaves_tested += o.leaves_tested;
        self.fork_depth_sum += o.fork_depth_sum;
        self.culled += o.culled;
    }
}

/// A tile's buffers, row-major within the tile: colour, leaf, depth, how.
pub(crate) type TileBuffers<'a> = (&'a [[u8; 3]], &'a [u32], &'a [f32], &'a [Provenance]);

/// What a tile's schedule writes: per-pixel colour, hit leaf, depth and
/// provenance (row-major within the tile), and counters.
#[derive(Clone, Debug)]
pub struct TileOut {
    tile: Tile,
    colour: Vec<[u8; 3]>,
    leaf: Vec<u32>,
    depth: Vec<f32>,
    how: Vec<Provenance>,
    stats: TileStats,
    /// The last leaf [`TileOut::put`] shaded, and its colour
    /// ([`FrameContext::resolve_after`]).
    last: Shaded,
}

/// A leaf and the colour it was shaded with ([`MISS`]: none yet).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shaded {
    leaf: u32,
    colour: [u8; 3],
}

impl Shaded {
    /// Nothing shaded yet.
    const NONE: Shaded = Shaded {
        leaf: MISS,
        colour: [0; 3],
    };
}

impl TileOut {
    /// Empty buffers for `tile`, every pixel [`Provenance::NotWritten`].
    pub fn new(tile: Tile, background: [u8; 3]) -> TileOut {
        let n = tile.n_pixels();
        TileOut {
            tile,
            colour: vec![background; n],
            leaf: vec![MISS; n],
            depth: vec![f32::INFINITY; n],
            how: vec![Provenance::NotWritten; n],
            stats: TileStats::default(),
            last: Shaded::NONE,
        }
    }

    /// The tile.
    pub fn tile(&self) -> Tile {
        self.tile
    }

    /// Buffer index of image pixel `(px, py)`.
    ///
    /// # Panics
    /// If the pixel is outside the tile.
    #[inline]
    fn index(&self, px: u32, py: u32) -> usize {
        assert!(
            self.tile.contains(px, py),
            "pixel ({px}, {py}) is outside {:?}",
            self.tile
        );
        (py - self.tile.y0) as usize * self.tile.width as usize + (px - self.tile.x0) as usize
    }

    /// Count one traversal (call once per query traced).
    #[inline]
    pub fn record(&mut self, res: &PixelResult, origin: TraceOrigin) {
        match origin {
            TraceOrigin::Root => self.stats.root_traces += 1,
            TraceOrigin::Fork => self.stats.fork_restarts += 1,
        }
        self.stats.nodes_visited += res.stats.nodes_visited;
        self.stats.leaves_tested += res.stats.leaves_tested;
    }

    /// Count work that is not a traversal of a pixel's ray (a certificate's
    /// search): its nodes and leaves, no ray.
    #[inline]
    pub fn record_work(&mut self, stats: &Stats) {
        self.stats.nodes_visited += stats.nodes_visited;
        self.stats.leaves_tested += stats.leaves_tested;
    }

    /// Count the depth of the fork node a restart started at.
    #[inline]
    pub fn record_fork_depth(&mut self, depth: usize) {
        self.stats.fork_depth_sum += depth as u64;
    }

    /// Set image pixel `(px, py)` (in image coordinates, inside the tile).
    /// Counts hits, fallbacks and interpolations from `pixel`.
    ///
    /// # Panics
    /// If the pixel is outside the tile.
    #[inline]
    pub fn write(&mut self, px: u32, py: u32, pixel: Pixel) {
        let i = self.index(px, py);
        self.colour[i] = pixel.colour;
        self.leaf[i] = pixel.leaf;
        self.depth[i] = pixel.depth;
        self.how[i] = pixel.how;
        if pixel.leaf != MISS {
            self.stats.hits += 1;
        }
        match pixel.how {
            Provenance::FellBack => self.stats.fallbacks += 1,
            Provenance::Interpolated => self.stats.interpolated += 1,
            Provenance::Culled => self.stats.culled += 1,
            _ => {}
        }
    }

    /// Record `res` as one traversal from the root (or from a fork node when
    /// `how` is [`Provenance::Restarted`]) and write its shaded pixel.
    #[inline]
    pub fn put(&mut self, ctx: &FrameContext<'_>, px: u32, py: u32, res: &PixelResult, how: Provenance) {
        let origin = if how == Provenance::Restarted {
            TraceOrigin::Fork
        } else {
            TraceOrigin::Root
        };
        self.record(res, origin);
        let pixel = ctx.resolve_after(res, how, &mut self.last);
        self.write(px, py, pixel);
    }

    /// Colour written at `(px, py)` so far.
    pub fn colour(&self, px: u32, py: u32) -> [u8; 3] {
        self.colour[self.index(px, py)]
    }

    /// Hit leaf written at `(px, py)` so far ([`MISS`] if none).
    pub fn leaf(&self, px: u32, py: u32) -> u32 {
        self.leaf[self.index(px, py)]
    }

    /// Hit distance written at `(px, py)` so far (`+inf` if none).
    pub fn depth(&self, px: u32, py: u32) -> f32 {
        self.depth[self.index(px, py)]
    }

    /// Provenance of `(px, py)` so far.
    pub fn how(&self, px: u32, py: u32) -> Provenance {
        self.how[self.index(px, py)]
    }

    /// The counters so far.
    pub fn stats(&self) -> &TileStats {
        &self.stats
    }

    /// The buffers, row-major within the tile: (colour, leaf, depth, how).
    pub(crate) fn buffers(&self) -> TileBuffers<'_> {
        (&self.colour, &self.leaf, &self.depth, &self.how)
    }
}

/// Depth of the grid every frame's rays from the root start below
/// ([`octree_trace::TopGrid`]).
const GRID_DEPTH: u8 = 4;

/// What every tile of a frame shares: the tree, the camera, the shading.
#[derive(Clone)]
pub struct FrameContext<'a> {
    tree: &'a Tree,
    camera: &'a Camera,
    shading: &'a Shading,
    surface: bool,
    /// The top of the tree as a grid: every ray traced from the root starts
    /// below it ([`octree_trace::Start::Grid`]).
    grid: TopGrid<'a>,
    /// Whether a hit's colour depends on its leaf alone (a stored normal or
    /// a precomputed diffuse term, not the face the ray entered by).
    colour_per_leaf: bool,
    /// The packet kernel's path for full tracing ([`Simd::Scalar`]: one
    /// ray at a time through the grid).
    simd: Simd,
    /// The intensity of every 16-bit normal code ([`Shading::oct16_table`]),
    /// for frames of at least [`OCT16_TABLE_PIXELS`] pixels.
    intensities: Option<std::sync::Arc<[f32]>>,
}

/// Pixels from which a frame makes [`Shading::oct16_table`] (65,536 normal
/// decodes and light sums, paid inside the frame); a smaller frame has too
/// few hits to repay it and decodes each hit's normal instead. The colours
/// are the same either way; the threshold only moves time.
pub const OCT16_TABLE_PIXELS: u64 = 1 << 19;

impl<'a> FrameContext<'a> {
    /// A context. The shading must have passed [`Shading::check`] for `tree`.
    pub fn new(tree: &'a Tree, camera: &'a Camera, shading: &'a Shading) -> FrameContext<'a> {
        FrameContext {
            tree,
            camera,
            shading,
            surface: false,
            grid: TopGrid::new(tree, GRID_DEPTH),
            colour_per_leaf: shading.colour_per_leaf(tree),
            simd: Simd::active(),
            intensities: (camera.width() as u64 * camera.height() as u64 >= OCT16_TABLE_PIXELS)
                .then(|| shading.oct16_table(tree))
                .flatten()
                .map(Into::into),
        }
    }

    /// With full tracing on the packet kernel's path `simd` instead of the
    /// process's ([`Simd::active`]); [`Simd::Scalar`] traces one ray at a
    /// time through the grid. Every path gives the same hits, so the same
    /// image; the node counts differ (see [`FullSchedule`]).
    ///
    /// # Panics
    /// If this CPU lacks `simd` ([`Simd::available`]).
    pub fn with_simd(mut self, simd: Simd) -> FrameContext<'a> {
        assert!(simd.available(), "this CPU lacks the {} path", simd.name());
        self.simd = simd;
        self
    }

    /// The packet kernel's path full tracing takes.
    pub fn simd(&self) -> Simd {
        self.simd
    }

    /// [`FrameContext::trace_into`] of every result of `res` through the
    /// packet kernel on [`FrameContext::simd`]: the same hits (refined
    /// alike) as one at a time, each ray's counters those of its single walk
    /// from the root. Consecutive rays form the packets (the path's lanes at
    /// a time), so `res` should hold neighbouring pixels together; `buf`
    /// holds the kernel's inputs and outputs between calls.
    pub fn trace_packets_into(&self, res: &mut [PixelResult], buf: &mut PacketBuffers) {
        buf.rays.clear();
        buf.which.clear();
        for (i, r) in res.iter_mut().enumerate() {
            r.hit = None;
            if let Some(ray) = r.ray.index {
                buf.rays.push(ray);
                buf.which.push(i);
            }
        }
        let n = buf.rays.len();
        buf.hits.clear();
        buf.hits.resize(n, None);
        buf.stats.clear();
        buf.stats.resize(n, Stats::default());
        octree_trace::trace_packet(
            self.simd,
            self.tree,
            &buf.rays,
            self.surface,
            &mut buf.hits,
            &mut buf.stats,
        );
        for k in 0..n {
            let r = &mut res[buf.which[k]];
            r.hit = buf.hits[k];
            r.stats.nodes_visited += buf.stats[k].nodes_visited;
            r.stats.leaves_tested += buf.stats[k].leaves_tested;
        }
    }

    /// With `on`, hits lie on the tree's surface planes where it has a
    /// surface channel (`octree_trace::surface`): a leaf whose plane the ray
    /// misses inside the cell is passed, and a hit's `t` is the plane's.
    /// Without the channel this changes nothing.
    pub fn with_surface(mut self, on: bool) -> FrameContext<'a> {
        self.surface = on && self.tree.channels().surface.is_some();
        self
    }

    /// Whether hits are refined on surface planes.
    pub fn surface(&self) -> bool {
        self.surface
    }

    /// The first hit of `ray` from the root, on the surface planes when
    /// [`FrameContext::surface`]. Every schedule traces through this (or
    /// [`FrameContext::resume_ray`]), so every schedule refines alike. The
    /// trace starts below the frame's grid of the top of the tree
    /// ([`octree_trace::Start::Grid`]: `octree_trace::trace`'s hit, fewer
    /// node visits).
    #[inline]
    pub fn trace_ray(&self, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
        Query::new()
            .start(Start::Grid(&self.grid))
            .surface(self.surface)
            .run(self.tree, ray, stats)
    }

    /// The first hit of `ray` resumed at `at` ([`octree_trace::Start::Resume`]), on the surface
    /// planes when [`FrameContext::surface`].
    #[inline]
    pub fn resume_ray(&self, ray: &IndexRay, at: &Resume<'_>, stats: &mut Stats) -> Option<Hit> {
        Query::new()
            .start(Start::Resume(*at))
            .surface(self.surface)
            .run(self.tree, ray, stats)
    }

    /// The tree.
    pub fn tree(&self) -> &'a Tree {
        self.tree
    }

    /// The camera.
    pub fn camera(&self) -> &'a Camera {
        self.camera
    }

    /// The shading.
    pub fn shading(&self) -> &'a Shading {
        self.shading
    }

    /// The primary ray of pixel `(px, py)` in world and integer frames. O(1).
    #[inline]
    pub fn pixel_ray(&self, px: u32, py: u32) -> PixelRay {
        let world = self.camera.ray(px, py);
        PixelRay {
            world,
            index: world.to_index(self.tree.frame()).ok(),
        }
    }

    /// The pixel rays of one tile: [`FrameContext::pixel_ray`] with each
    /// column's and row's screen coordinate computed once (the same rays bit
    /// for bit, two divisions fewer per pixel).
    pub fn tile_rays(&self, tile: Tile) -> TileRays<'a> {
        TileRays {
            camera: self.camera,
            frame: self.tree.frame(),
            x0: tile.x0,
            y0: tile.y0,
            cols: (tile.x0..tile.x0 + tile.width)
                .map(|px| self.camera.column(self.camera.screen_x(px as f64 + 0.5)))
                .collect(),
            rows: (tile.y0..tile.y0 + tile.height)
                .map(|py| self.camera.screen_y(py as f64 + 0.5))
                .collect(),
            eye: self.tree.frame().to_integer(self.camera.eye()),
        }
    }

    /// Trace pixel `(px, py)` in full from the root ([`FrameContext::trace_ray`]).
    /// Does not record anything: pass the result to [`TileOut::put`].
    #[inline]
    pub fn trace_pixel(&self, px: u32, py: u32) -> PixelResult {
        self.trace_pixel_ray(self.pixel_ray(px, py))
    }

    /// [`FrameContext::trace_pixel`] of a ray already made.
    #[inline]
    pub fn trace_pixel_ray(&self, ray: PixelRay) -> PixelResult {
        let mut res = PixelResult::untraced(ray);
        self.trace_into(&mut res);
        res
    }

    /// Trace `res`'s ray in full from the root and set its hit and counters.
    /// The schedules' per-pixel form: a result made in place around the
    /// ray (`PixelResult::untraced(rays.pixel_ray(..))`) and filled here
    /// copies nothing, where moving a ray into a result was a `memcpy` call
    /// per pixel (callgrind, iso512 full frame: 4,627 M -> 4,595 M).
    #[inline]
    pub fn trace_into(&self, res: &mut PixelResult) {
        res.hit = res.ray.index.as_ref().and_then(|r| self.trace_ray(r, &mut res.stats));
    }

    /// The shaded pixel for a traversal's result.
    #[inline]
    pub fn resolve(&self, res: &PixelResult, how: Provenance) -> Pixel {
        let mut none = Shaded::NONE;
        self.resolve_after(res, how, &mut none)
    }

    /// [`FrameContext::resolve`] after the pixel whose leaf and colour
    /// `last` holds, which it updates: when the frame's colour is a function
    /// of the leaf alone ([`Shading::colour_per_leaf`]) a hit on `last`'s
    /// leaf takes `last`'s colour, the same bits without shading again
    /// (adjacent pixels often hit the same voxel).
    #[inline]
    pub(crate) fn resolve_after(&self, res: &PixelResult, how: Provenance, last: &mut Shaded) -> Pixel {
        match (&res.hit, &res.ray.index) {
            (Some(h), Some(r)) => Pixel {
                colour: if self.colour_per_leaf && h.leaf == last.leaf {
                    last.colour
                } else {
                    let colour = self.shading.shade_leaf_in(
                        self.tree,
                        h.leaf,
                        h.kind,
                        &h.cell,
                        r.origin(),
                        r.dir(),
                        self.intensities.as_deref(),
                    );
                    if self.colour_per_leaf {
                        *last = Shaded { leaf: h.leaf, colour };
                    }
                    colour
                },
                leaf: h.leaf,
                depth: h.t as f32,
                how,
            },
            _ => self.background(how),
        }
    }

    /// The pixel of a miss, without a ray.
    #[inline]
    pub fn background(&self, how: Provenance) -> Pixel {
        Pixel {
            colour: self.shading.background,
            leaf: MISS,
            depth: f32::INFINITY,
            how,
        }
    }

    /// Whether pixel `(px, py)`'s ray meets the scene box (the closed root
    /// cube) at some `t >= 0`: an *effective ray* of the paper's Table 1.
    /// The test takes the ray's direction before normalising (the same ray;
    /// a square root and three divisions a pixel less).
    pub fn is_effective(&self, px: u32, py: u32) -> bool {
        let frame = self.tree.frame();
        let d = self.camera.unnormalised(px, py).to_array();
        meets_cube(frame.to_integer(self.camera.eye()), frame.dir_to_integer(d))
    }
}

/// Whether the ray `o + t d` (integer frame) meets the closed root cube at
/// some `t >= 0`.
#[inline]
fn meets_cube(o: [f64; 3], d: [f64; 3]) -> bool {
    slab_entry(o, d, [0.0; 3], [ROOT_EDGE as f64; 3]).is_some()
}

/// What [`TileRays::pixel_rays_into`] hands the fan of rays, kept between
/// calls so that a tile allocates it once.
#[derive(Default)]
pub struct FanBuffers {
    dirs: Vec<[f64; 3]>,
    units: Vec<[f64; 3]>,
    rays: Vec<Result<IndexRay, octree_trace::RayError>>,
}

/// What [`FrameContext::trace_packets_into`] hands the packet kernel, kept
/// between calls so that a tile allocates it once.
#[derive(Default)]
pub struct PacketBuffers {
    rays: Vec<IndexRay>,
    which: Vec<usize>,
    hits: Vec<Option<Hit>>,
    stats: Vec<Stats>,
}

/// The pixel rays of one tile ([`FrameContext::tile_rays`]).
pub struct TileRays<'a> {
    camera: &'a Camera,
    frame: &'a Frame,
    x0: u32,
    y0: u32,
    /// Per column [`Camera::column`], per row [`Camera::screen_y`].
    cols: Vec<glam::DVec3>,
    rows: Vec<f64>,
    /// The eye in the tree's frame.
    eye: [f64; 3],
}

impl TileRays<'_> {
    /// The primary ray of pixel `(px, py)` of the tile, equal to
    /// [`FrameContext::pixel_ray`].
    ///
    /// # Panics
    /// If the pixel lies outside the tile.
    #[inline]
    pub fn pixel_ray(&self, px: u32, py: u32) -> PixelRay {
        let col = self.cols[(px - self.x0) as usize];
        let sy = self.rows[(py - self.y0) as usize];
        let world = self.camera.ray_at_column(col, sy);
        // `WorldRay::to_index` with the eye converted once per tile.
        let dir = self.frame.dir_to_integer(world.dir());
        PixelRay {
            world,
            index: IndexRay::from_float(self.eye, dir).ok(),
        }
    }

    /// [`TileRays::pixel_ray`] of each pixel of `pixels` (of the tile), in
    /// order, made [`octree_trace::fan::FAN_LANES`] at a time on the path
    /// `simd` (`octree_trace::fan`): the same rays bit for bit, their
    /// divisions and square roots side by side. Each ray is appended to
    /// `out` as an untraced [`PixelResult`].
    pub fn pixel_rays_into(&self, simd: Simd, pixels: &[(u32, u32)], fan: &mut FanBuffers, out: &mut Vec<PixelResult>) {
        fan.dirs.clear();
        for &(px, py) in pixels {
            let col = self.cols[(px - self.x0) as usize];
            let sy = self.rows[(py - self.y0) as usize];
            fan.dirs.push(self.camera.unnormalised_at_column(col, sy).to_array());
        }
        let n = pixels.len();
        fan.units.clear();
        fan.units.resize(n, [0.0; 3]);
        fan.rays.clear();
        fan.rays.resize(n, Err(octree_trace::RayError::ZeroDirection));
        octree_trace::fan::fan(
            simd,
            self.eye,
            self.frame.scale(),
            &fan.dirs,
            &mut fan.units,
            &mut fan.rays,
        );
        let eye = self.camera.eye();
        for (u, r) in fan.units.iter().zip(&fan.rays) {
            let world = WorldRay::new(eye, *u).expect("camera invariants give a finite eye and a unit direction");
            out.push(PixelResult::untraced(PixelRay { world, index: r.ok() }));
        }
    }

    /// [`FrameContext::is_effective`] of pixel `(px, py)` of the tile, bit
    /// for bit (the same ray, the eye converted once).
    #[inline]
    pub fn meets_cube(&self, px: u32, py: u32) -> bool {
        let col = self.cols[(px - self.x0) as usize];
        let sy = self.rows[(py - self.y0) as usize];
        let dir = self.camera.unnormalised_at_column(col, sy).to_array();
        meets_cube(self.eye, self.frame.dir_to_integer(dir))
    }
}

/// A pixel scheduler: decides how each pixel of a tile gets its value.
///
/// Contract: `render_tile` writes every pixel of `tile` through `out` and
/// records every traversal it makes ([`TileOut::record`] or
/// [`TileOut::put`]); its result depends only on `ctx` and `tile`.
pub trait Schedule: Sync {
    /// Short name for statistics and `--schedule` (e.g. `"full"`).
    fn name(&self) -> &str;

    /// Tile width and height in pixels (the parallel unit). Coherence
    /// schedules pick sizes that fit their blocks (e.g. multiples of 4 plus
    /// one shared row); `0` means the whole image side.
    fn tile_size(&self) -> [u32; 2] {
        [64, 16]
    }

    /// Compute every pixel of `tile` into `out`.
    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut);
}

/// Full tracing: every pixel traced from the root. The reference every other
/// schedule is compared against.
///
/// Where the CPU has a SIMD path of the packet kernel
/// ([`FrameContext::simd`]), pixels go through it 4 x 4 (AVX-512) or 4 x 2
/// (AVX2) at a time ([`FrameContext::trace_packets_into`]); on the scalar path
/// each pixel's ray goes through the frame's grid of the top of the tree
/// ([`octree_trace::Start::Grid`]). Both give every ray its single trace's hit
/// (with the ray's surface-plane filter when hits are refined), so the frame
/// is the same bit for bit; the node counts differ (from the root in packets,
/// below the grid on the scalar path). Figures in `docs/BENCHMARKS.md`.
#[derive(Clone, Copy, Debug, Default)]
pub struct FullSchedule;

impl Schedule for FullSchedule {
    fn name(&self) -> &str {
        "full"
    }

    fn render_tile(&self, ctx: &FrameContext<'_>, tile: Tile, out: &mut TileOut) {
        let rays = ctx.tile_rays(tile);
        if ctx.simd() == Simd::Scalar {
            for py in tile.y0..tile.y0 + tile.height {
                for px in tile.x0..tile.x0 + tile.width {
                    let mut res = PixelResult::untraced(rays.pixel_ray(px, py));
                    ctx.trace_into(&mut res);
                    out.put(ctx, px, py, &res, Provenance::Traced);
                }
            }
            return;
        }
        trace_in_packets(
            ctx,
            &rays,
            [tile.x0, tile.y0, tile.x0 + tile.width, tile.y0 + tile.height],
            &mut PacketScratch::default(),
            out,
        );
    }
}

/// Full tracing of the pixels `x0..x1` x `y0..y1` of a tile through the
/// packet kernel ([`FrameContext::trace_packets_into`]), in packets of
/// `PACKET_W x (lanes / PACKET_W)` pixels (fewer at the edges), each pixel
/// put as traced. One call of the kernel a band of packets, not a packet:
/// each call sets up the kernel's stack. `scratch` is the caller's, kept for
/// a tile so that the blocks of the exact schedule allocate nothing.
pub(crate) fn trace_in_packets<'a>(
    ctx: &FrameContext<'a>,
    rays: &TileRays<'_>,
    area: [u32; 4],
    scratch: &mut PacketScratch,
    out: &mut TileOut,
) {
    let [x0, y0, x1, y1] = area;
    let (pw, ph) = (PACKET_W, (ctx.simd().lanes() / PACKET_W as usize) as u32);
    let PacketScratch { at, res, buf, fan } = scratch;
    for by in (y0..y1).step_by(ph as usize) {
        at.clear();
        res.clear();
        for bx in (x0..x1).step_by(pw as usize) {
            for py in by..(by + ph).min(y1) {
                for px in bx..(bx + pw).min(x1) {
                    at.push((px, py));
                }
            }
        }
        rays.pixel_rays_into(ctx.simd(), at, fan, res);
        ctx.trace_packets_into(res, buf);
        for (r, &(px, py)) in res.iter().zip(at.iter()) {
            out.put(ctx, px, py, r, Provenance::Traced);
        }
    }
}

/// What [`trace_in_packets`] keeps between calls: the band's pixels, their
/// results and the kernel's buffers.
#[derive(Default)]
pub(crate) struct PacketScratch {
    at: Vec<(u32, u32)>,
    res: Vec<PixelResult>,
    buf: PacketBuffers,
    fan: FanBuffers,
}

/// A packet's width in pixels in full tracing; its height is the path's
/// lanes over this (4 x 4 for AVX-512's 16, 4 x 2 for 8).
const PACKET_W: u32 = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_image_once() {
        for (w, h, s) in [(10, 7, [4, 3]), (64, 16, [64, 16]), (5, 5, [0, 1]), (3, 2, [100, 100])] {
            let tiles = Tile::grid(w, h, s);
            let mut seen = vec![0u8; (w * h) as usize];
            for t in &tiles {
                for y in t.y0..t.y0 + t.height {
                    for x in t.x0..t.x0 + t.width {
                        seen[(y * w + x) as usize] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{w}x{h} {s:?}");
        }
    }
}
