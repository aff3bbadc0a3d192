//! The builder: from a [`Solid`] to a volume or shell [`Tree`].
//!
//! It recurses only into boundary cells, so work and memory grow with the
//! surface, never with the volume. Nodes are written straight into
//! per-level lists in depth-first order, which within one level is exactly
//! breadth-first order; concatenating the levels gives the final layout with
//! no pointer tree in between.
//!
//! Not here: the [`Solid`] trait and the exact test solids (`solid`), data
//! sources (`octree-sources`).

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::channel::{ChannelSpec, Channels, Colours, Normals};
use crate::error::{Error, ErrorKind};
use crate::frame::{Aabb, CellBox, Frame, MAX_DEPTH};
use crate::node::{Masks, NodeKind};
use crate::solid::{Class, Solid};
use crate::surface::{SurfaceFit, Surfaces};
use crate::tree::{Form, Root, Tree};

/// What to build.
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    /// Depth limit, at most [`MAX_DEPTH`].
    pub depth: u8,
    /// Volume or shell.
    pub form: Form,
    /// Which channels to build.
    pub channels: ChannelSpec,
    /// The frame; `None` fits the solid's bounds with `margin`.
    pub frame: Option<Frame>,
    /// Padding, as a fraction of the largest extent, when fitting the frame.
    pub margin: f64,
    /// Worker threads (1 = serial). The tree is bit-identical for any count.
    pub threads: usize,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            depth: 8,
            form: Form::Shell,
            channels: ChannelSpec::default(),
            frame: None,
            margin: 0.01,
            threads: 1,
        }
    }
}

/// Progress of a build: `done` of `total` units of work.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Units finished.
    pub done: u64,
    /// All units.
    pub total: u64,
}

/// Depth whose cells are the units of progress.
const PROGRESS_DEPTH: u8 = 3;

/// Build a tree from `solid`. `progress` is called (from any worker thread,
/// one call at a time) as work completes; `done` never decreases from one
/// call to the next and the last call has `done == total`.
///
/// With a memory limit set ([`crate::budget::set_limit`]) the build is
/// first estimated and refused when the estimate exceeds the limit, and it
/// stops when the nodes and leaves it has made pass the limit.
///
/// # Errors
/// `ErrorKind::Options` for a depth above [`MAX_DEPTH`], zero threads, a
/// solid whose bounds cannot be fitted, or a build over the memory limit
/// (the message names the depth, the estimate or count, and the limit).
pub fn build(solid: &dyn Solid, opts: &BuildOptions, progress: &(dyn Fn(Progress) + Sync)) -> Result<Tree, Error> {
    if opts.depth > MAX_DEPTH {
        return Err(Error::new(ErrorKind::Options(format!(
            "depth {} exceeds the maximum {MAX_DEPTH}",
            opts.depth
        ))));
    }
    if opts.threads == 0 {
        return Err(Error::new(ErrorKind::Options("threads must be at least 1".into())));
    }
    if opts.channels.surface.is_some() && opts.channels.normal.is_none() {
        return Err(Error::new(ErrorKind::Options(
            "the surface channel needs the normal channel (its planes use the leaves' normals)".into(),
        )));
    }
    let frame = match opts.frame {
        Some(f) => f,
        None => Frame::fit(&solid.bounds(), opts.margin).ok_or_else(|| {
            Error::new(ErrorKind::Options(format!(
                "solid bounds {:?} cannot be fitted",
                solid.bounds()
            )))
        })?,
    };
    let meter = match crate::budget::limit() {
        Some(limit) => {
            crate::budget::check_estimate(solid, &frame, opts.depth, opts.form, &opts.channels, &limit)
                .map_err(|m| Error::new(ErrorKind::Options(m)))?;
            Some(crate::budget::Meter::new(limit, &opts.channels))
        }
        None => None,
    };
    let b = Builder {
        meter,
        solid,
        frame,
        depth: opts.depth,
        shell: opts.form == Form::Shell,
        spec: opts.channels,
        done: Mutex::new(0),
        total: 8u64.pow(PROGRESS_DEPTH.min(opts.depth) as u32),
        progress,
    };
    let root = CellBox::ROOT;
    // The root is classified here; its eight children are the parallel units.
    let res = match b.classify(root) {
        Class::Outside => Res::Empty,
        Class::Inside => Res::Full,
        Class::Boundary if b.is_limit(root) => Res::Surface(b.sample(root)),
        Class::Boundary => {
            let subs = b.children_parallel(root, opts.threads);
            let mut levels = Levels::default();
            let results: Vec<Res> = subs
                .into_iter()
                .map(|(r, l)| {
                    levels.append_shifted(l, 1);
                    r
                })
                .collect();
            let mut arr = [Res::Empty; 8];
            arr.copy_from_slice(&results);
            if let Some(m) = b.meter.as_ref().filter(|m| m.is_over()) {
                return Err(Error::new(ErrorKind::Options(m.error(opts.depth))));
            }
            let r = b.finish_node(root, arr, &mut levels, 0);
            return b.finish_tree(r, levels);
        }
    };
    b.report(0);
    b.finish_tree(res, Levels::default())
}

/// The outcome of building one cell.
#[derive(Clone, Copy, Debug)]
enum Res {
    Empty,
    Full,
    Surface(LeafRec),
    /// An intermediate node, already written to the level lists.
    Node,
}

/// Attributes gathered for one leaf while building.
#[derive(Clone, Copy, Debug, Default)]
struct LeafRec {
    normal: [f32; 3],
    colour: [u8; 3],
    /// The surface plane's offset code (`surface::NO_PLANE` for none).
    plane: u8,
    /// The plane's fitting error, edges.
    fit: f32,
    /// An interior voxel or term: no surface, so no colour of its own.
    interior: bool,
}

/// Per relative level: the masks of its nodes and the leaf records of the
/// leaf children of its nodes, both in depth-first (= breadth-first) order.
#[derive(Default)]
struct Levels {
    masks: Vec<Vec<Masks>>,
    leaves: Vec<Vec<LeafRec>>,
    /// Bytes made since the last report to the memory meter.
    pending: u64,
}

impl Levels {
    fn level(&mut self, rel: usize) {
        while self.masks.len() <= rel {
            self.masks.push(Vec::new());
            self.leaves.push(Vec::new());
        }
    }

    fn append_shifted(&mut self, other: Levels, shift: usize) {
        for (i, (m, l)) in other.masks.into_iter().zip(other.leaves).enumerate() {
            self.level(i + shift);
            self.masks[i + shift].extend(m);
            self.leaves[i + shift].extend(l);
        }
    }
}

struct Builder<'a> {
    /// The memory budget's running count, when a limit is set.
    meter: Option<crate::budget::Meter>,
    solid: &'a dyn Solid,
    frame: Frame,
    depth: u8,
    shell: bool,
    spec: ChannelSpec,
    /// Units done so far. A lock rather than an atomic: the callback is
    /// made while holding it, so that calls from several workers arrive in
    /// the order of their counts (at most 8^PROGRESS_DEPTH calls in all).
    done: Mutex<u64>,
    total: u64,
    progress: &'a (dyn Fn(Progress) + Sync),
}

impl Builder<'_> {
    fn classify(&self, cell: CellBox) -> Class {
        self.solid.classify(&self.frame.cell_to_world(&cell))
    }

    fn is_limit(&self, cell: CellBox) -> bool {
        if cell.depth() >= self.depth {
            return true;
        }
        match self.solid.depth_limit(&self.frame.cell_to_world(&cell)) {
            Some(d) => cell.depth() >= d,
            None => false,
        }
    }

    fn sample(&self, cell: CellBox) -> LeafRec {
        if self.spec.normal.is_none() && self.spec.colour.is_none() {
            return LeafRec::default();
        }
        let b = self.frame.cell_to_world(&cell);
        let s = self.solid.surface(&b);
        let mut rec = LeafRec {
            normal: s.normal,
            colour: s.colour,
            ..LeafRec::default()
        };
        if let (Some(_), Some(enc)) = (self.spec.surface, self.spec.normal) {
            self.fit_plane(&b, &mut rec, enc);
        }
        rec
    }

    /// Fit the surface plane of the boundary leaf with world box `b`: the
    /// normal from the source's surface points, stored as the leaf's normal,
    /// then the offset for that normal as the channel will decode it.
    fn fit_plane(&self, b: &Aabb, rec: &mut LeafRec, enc: crate::channel::NormalEncoding) {
        use crate::surface::{encode_offset, fit_normal, fit_plane};
        // A surface that only clips a corner of the cell may miss the coarse
        // lines: then the fine ones (a cell without a plane is hit at its
        // entry, which is what the channel is there to avoid).
        let mut pts = Vec::new();
        self.solid.surface_points(b, crate::surface::LINES, &mut pts);
        if pts.len() < crate::surface::MIN_POINTS {
            pts.clear();
            self.solid.surface_points(b, crate::surface::FINE_LINES, &mut pts);
        }
        let hint = rec.normal.map(f64::from);
        let centre = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) / 2.0);
        let edge = b.max[0] - b.min[0];
        let n = fit_normal(&pts, hint, edge).unwrap_or_else(|| {
            let l = (hint[0] * hint[0] + hint[1] * hint[1] + hint[2] * hint[2]).sqrt();
            if l > 0.0 { hint.map(|c| c / l) } else { [0.0, 0.0, 1.0] }
        });
        let stored = enc.quantise(n.map(|c| c as f32));
        let nq = stored.map(f64::from);
        let f = fit_plane(&pts, nq, centre, edge).unwrap_or_else(|| {
            // No line met the surface: it clips a corner of the cell finer
            // than the fine lines' spacing. The plane through the deepest
            // corner along the normal leaves only that corner solid, so rays
            // through the rest of the cell pass on to the cells that hold
            // the surface; the surface lies within a line spacing of it.
            let deepest = (0..8)
                .map(|k| {
                    (0..3)
                        .map(|a| nq[a] * if (k >> a) & 1 == 1 { edge / 2.0 } else { -edge / 2.0 })
                        .sum::<f64>()
                })
                .fold(f64::INFINITY, f64::min);
            crate::surface::PlaneFit {
                normal: nq,
                offset: deepest / edge,
                error: 1.0 / crate::surface::FINE_LINES as f64,
            }
        });
        rec.normal = stored;
        rec.plane = encode_offset(f.offset);
        let back = crate::surface::decode_offset(rec.plane).unwrap_or(0.0);
        rec.fit = (f.error + (back - f.offset).abs()) as f32;
    }

    /// Count progress for a cell that is finished at `depth`.
    fn report(&self, depth: u8) {
        let below = PROGRESS_DEPTH.min(self.depth);
        if depth > below {
            return;
        }
        let units = 8u64.pow((below - depth) as u32);
        let mut done = self.done.lock().expect("no worker panics while reporting");
        *done += units;
        (self.progress)(Progress {
            done: (*done).min(self.total),
            total: self.total,
        });
    }

    /// Build the eight children of `cell`, each into its own levels, on up to
    /// `threads` threads. Results come back in child order.
    fn children_parallel(&self, cell: CellBox, threads: usize) -> Vec<(Res, Levels)> {
        let threads = threads.clamp(1, 8);
        if threads == 1 {
            return (0..8u8)
                .map(|c| {
                    let mut l = Levels::default();
                    let r = self.rec(cell.child(c), &mut l, 0);
                    self.flush(&mut l);
                    (r, l)
                })
                .collect();
        }
        let slots: Vec<Mutex<Option<(Res, Levels)>>> = (0..8).map(|_| Mutex::new(None)).collect();
        let next = AtomicU64::new(0);
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    loop {
                        let c = next.fetch_add(1, Ordering::Relaxed);
                        if c >= 8 {
                            break;
                        }
                        let mut l = Levels::default();
                        let r = self.rec(cell.child(c as u8), &mut l, 0);
                        self.flush(&mut l);
                        *slots[c as usize].lock().expect("no worker panics while holding a slot") = Some((r, l));
                    }
                });
            }
        });
        slots
            .into_iter()
            .map(|m| {
                m.into_inner()
                    .expect("no worker panicked")
                    .expect("every child was built")
            })
            .collect()
    }

    /// Add the bytes `out` made since its last report to the memory meter.
    fn flush(&self, out: &mut Levels) {
        if let Some(meter) = &self.meter {
            meter.add(std::mem::take(&mut out.pending));
        }
    }

    /// Build `cell` (at relative level `rel` of `out`).
    fn rec(&self, cell: CellBox, out: &mut Levels, rel: usize) -> Res {
        if self.meter.as_ref().is_some_and(|m| m.is_over()) {
            // Over the memory limit: unwind fast; `build` reports it.
            return Res::Empty;
        }
        let mut recursed = false;
        let res = match self.classify(cell) {
            Class::Outside => Res::Empty,
            Class::Inside => Res::Full,
            Class::Boundary if self.is_limit(cell) => Res::Surface(self.sample(cell)),
            Class::Boundary => {
                recursed = true;
                let mut kids = [Res::Empty; 8];
                for (c, k) in kids.iter_mut().enumerate() {
                    *k = self.rec(cell.child(c as u8), out, rel + 1);
                }
                self.finish_node(cell, kids, out, rel)
            }
        };
        // A cell that recursed was already counted through its descendants,
        // except at the progress depth itself.
        if !recursed || cell.depth() == PROGRESS_DEPTH.min(self.depth) {
            self.report(cell.depth());
        }
        res
    }

    /// Turn the results of a cell's eight children into a node (written to
    /// `out` at `rel`), or collapse them.
    fn finish_node(&self, cell: CellBox, kids: [Res; 8], out: &mut Levels, rel: usize) -> Res {
        if kids.iter().all(|k| matches!(k, Res::Full)) {
            return Res::Full;
        }
        let mut m = Masks::default();
        let mut recs = [LeafRec::default(); 8];
        let mut n_recs = 0;
        for (c, k) in kids.iter().enumerate() {
            let bit = 1u8 << c;
            let child = cell.child(c as u8);
            let leaf = match *k {
                Res::Empty => None,
                Res::Node => {
                    m.child |= bit;
                    None
                }
                Res::Surface(r) => Some((NodeKind::BoundaryVoxel, r)),
                Res::Full => self.full_leaf(child),
            };
            if let Some((kind, r)) = leaf {
                m.child |= bit;
                m.leaf |= bit;
                if kind.is_boundary() {
                    m.boundary |= bit;
                }
                if matches!(kind, NodeKind::InteriorTerm | NodeKind::BoundaryTerm) {
                    m.term |= bit;
                }
                recs[n_recs] = r;
                n_recs += 1;
            }
        }
        if m.child == 0 {
            return Res::Empty;
        }
        out.level(rel);
        out.masks[rel].push(m);
        out.leaves[rel].extend_from_slice(&recs[..n_recs]);
        if let Some(meter) = &self.meter {
            out.pending += meter.cost(n_recs);
            if out.pending >= crate::budget::Meter::BATCH {
                self.flush(out);
            }
        }
        Res::Node
    }

    /// The kind and attributes of a full cell that stays a leaf; `None` when
    /// the shell drops it.
    fn full_leaf(&self, cell: CellBox) -> Option<(NodeKind, LeafRec)> {
        if let Some(n) = cell.root_face_normal() {
            let mut r = self.sample(cell);
            r.normal = n;
            // The face on the scene box is the surface: the entry is the hit.
            r.plane = crate::surface::NO_PLANE;
            return Some((NodeKind::BoundaryTerm, r));
        }
        if self.shell {
            return None;
        }
        let kind = if self.is_limit(cell) {
            NodeKind::InteriorVoxel
        } else {
            NodeKind::InteriorTerm
        };
        Some((
            kind,
            LeafRec {
                interior: true,
                ..LeafRec::default()
            },
        ))
    }

    fn finish_tree(&self, res: Res, levels: Levels) -> Result<Tree, Error> {
        let form = if self.shell { Form::Shell } else { Form::Volume };
        let (root, leaf_levels): (Root, Vec<Vec<LeafRec>>) = match res {
            Res::Empty => (Root::Empty, Vec::new()),
            Res::Surface(r) => (Root::Leaf(NodeKind::BoundaryVoxel), vec![vec![r]]),
            Res::Full => {
                let (kind, r) = self.full_leaf(CellBox::ROOT).expect("the root touches the root faces");
                (Root::Leaf(kind), vec![vec![r]])
            }
            Res::Node => (Root::Node, levels.leaves),
        };
        let masks: Vec<Masks> = levels.masks.into_iter().flatten().collect();
        let n: usize = leaf_levels.iter().map(Vec::len).sum();
        // Interior leaves have no colour of their own. They repeat the first
        // boundary leaf's so that they add no palette entry: the volume's
        // palette (and its fall-back to RGB past 256 colours) is then that of
        // its shell, and `to_shell` equals a direct shell build.
        let fill = leaf_levels
            .iter()
            .flatten()
            .find(|r| !r.interior)
            .map_or([0; 3], |r| r.colour);
        // Encode level by level, dropping each level's records as it goes:
        // the peak is the records plus the encoded channels, not three
        // copies of the records.
        let mut normals = self.spec.normal.map(|e| Normals::with_capacity(e, n));
        let mut colours: Vec<[u8; 3]> = Vec::with_capacity(if self.spec.colour.is_some() { n } else { 0 });
        let mut planes: Vec<u8> = Vec::with_capacity(if self.spec.surface.is_some() { n } else { 0 });
        let mut fit = SurfaceFit::default();
        let mut fit_sum = 0.0f64;
        for level in leaf_levels {
            for r in &level {
                if let Some(nm) = normals.as_mut() {
                    nm.push(r.normal);
                }
                if self.spec.colour.is_some() {
                    colours.push(if r.interior { fill } else { r.colour });
                }
                if self.spec.surface.is_some() {
                    planes.push(r.plane);
                    if r.plane != crate::surface::NO_PLANE {
                        fit.planes += 1;
                        fit.max = fit.max.max(r.fit);
                        fit_sum += r.fit as f64;
                    }
                }
            }
        }
        fit.mean = if fit.planes > 0 {
            (fit_sum / fit.planes as f64) as f32
        } else {
            0.0
        };
        let channels = Channels {
            normal: normals,
            colour: self.spec.colour.map(|e| Colours::encode(e, &colours)),
            diffuse: self.spec.diffuse.then(|| vec![0; n]),
            surface: self.spec.surface.map(|_| Surfaces { offsets: planes, fit }),
        };
        drop(colours);
        Tree::from_bfs(form, self.depth, self.frame, root, &masks, channels)
    }
}
