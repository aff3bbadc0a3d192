//! The builder's memory budget: an estimate of a build's peak before it
//! starts, and a running count while it builds, both against a limit.
//!
//! The limit is process-wide ([`set_limit`]; none by default, so a library
//! user sees no change): the command line sets it once, from
//! `--memory-limit` or the machine's available memory, and every build of
//! the process (a scene's, each `Csg` operand's) answers to it. With a limit
//! set, [`crate::build`]
//! - first builds a *probe* of the solid at [`PROBE_DEPTH`] (classification
//!   only, no channels; a 4^-(depth - 7) fraction of the work for a
//!   surface; builds from depth [`ESTIMATED_FROM`] on), measures how the boundary grows from one level to the next,
//!   extrapolates the node and leaf counts to the requested depth, and
//!   refuses with the estimate when it exceeds the limit;
//! - then counts the bytes of the nodes and leaf records as they are made,
//!   and stops with an error (rather than an allocation abort) when they pass
//!   the limit.
//!
//! Bytes are counted with [`NODE_BYTES`] and [`leaf_bytes`]: what a node and
//! a leaf hold at the build's peak (the per-level lists with their growth
//! slack, the final node array and the encoded channels), calibrated against
//! the measured peak RSS of `octree build` (see [`leaf_bytes`]).
//!
//! Not here: reading the machine's memory (the command line does that).

use std::sync::Mutex;

use crate::channel::ChannelSpec;
use crate::frame::{CellBox, Frame};
use crate::solid::{Class, Solid};
use crate::tree::Form;

/// Peak bytes per intermediate node: 4 bytes of masks in a level list, 4
/// more when the levels are joined, the final 12-byte [`crate::Node`], and
/// 4 of slack for the lists' growth.
pub const NODE_BYTES: u64 = 24;

/// Depth of the probe build.
pub const PROBE_DEPTH: u8 = 7;

/// The shallowest build that is estimated: three levels below the probe, so
/// that the probe costs at most about 1/64 of the build of a surface (the
/// molecule at depth 9 took 5% longer with a probe at depth 7). Shallower
/// builds are only counted as they build.
pub const ESTIMATED_FROM: u8 = PROBE_DEPTH + 3;

/// Peak bytes per leaf for the channels in `spec`: the 24-byte leaf record
/// of the level lists, 4 of slack for their growth, and the encoded
/// channels. Measured: a unit sphere at depth 10 (1.58 M nodes, 4.75 M
/// leaves, Oct16 normals and RGB colours) peaks at 150.6 MB RSS in `octree
/// build`; these figures say 195 MB.
pub fn leaf_bytes(spec: &ChannelSpec) -> u64 {
    let mut b = 28;
    if let Some(n) = spec.normal {
        b += n.bytes() as u64;
    }
    if spec.colour.is_some() {
        b += 3;
    }
    if spec.diffuse {
        b += 1;
    }
    if let Some(s) = spec.surface {
        b += s.bytes() as u64;
    }
    b
}

/// A memory limit and where it came from (for messages, e.g. "--memory-limit"
/// or "MemAvailable in /proc/meminfo").
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Limit {
    /// Bytes.
    pub bytes: u64,
    /// Where the figure came from, and how to change it.
    pub source: String,
}

static LIMIT: Mutex<Option<Limit>> = Mutex::new(None);

/// Set (or clear, with `None`) the memory limit of every later build in
/// this process.
pub fn set_limit(limit: Option<Limit>) {
    *LIMIT.lock().unwrap_or_else(|p| p.into_inner()) = limit;
}

/// The memory limit now in force, if any.
pub fn limit() -> Option<Limit> {
    LIMIT.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// `bytes` as a short figure in binary units ("37.2 GiB").
pub fn human(bytes: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", units[u])
    }
}

/// A build's estimated size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Intermediate nodes.
    pub nodes: f64,
    /// Leaves.
    pub leaves: f64,
    /// Bytes at the peak (`nodes * NODE_BYTES + leaves * leaf_bytes`).
    pub bytes: f64,
    /// Boundary cells per boundary cell of the level above, measured at the
    /// probe's deepest levels (clamped to 1..=8).
    pub growth: f64,
}

/// Counts gathered by the probe.
#[derive(Default)]
struct Probe {
    /// Intermediate nodes of the probe tree.
    nodes: u64,
    /// Leaves that are final (outside the probe's reach: full cells, cells at
    /// their local depth limit).
    leaves: u64,
    /// Boundary cells at the probe depth that the real build subdivides,
    /// by the number of levels still below them.
    growing: [u64; 16],
    /// Boundary cells at the level above the probe depth.
    above: u64,
}

/// Estimate the size of building `solid` in `frame` to `depth` by a probe
/// build at [`PROBE_DEPTH`]; `None` when `depth` is below [`ESTIMATED_FROM`].
pub fn estimate(solid: &dyn Solid, frame: &Frame, depth: u8, form: Form, spec: &ChannelSpec) -> Option<Estimate> {
    if depth < ESTIMATED_FROM {
        return None;
    }
    let mut p = Probe::default();
    probe(solid, frame, depth, form, CellBox::ROOT, &mut p);
    let at_probe: u64 = p.growing.iter().sum();
    let growth = if p.above == 0 {
        4.0
    } else {
        (at_probe as f64 / p.above as f64).clamp(1.0, 8.0)
    };
    let (mut nodes, mut leaves) = (p.nodes as f64, p.leaves as f64);
    for (h, &n) in p.growing.iter().enumerate() {
        // A growing cell becomes a subtree of `h` levels of nodes over
        // growth^h boundary leaves.
        let g = growth.powi(h as i32);
        leaves += n as f64 * g;
        nodes += n as f64
            * if growth > 1.0 {
                (g - 1.0) / (growth - 1.0)
            } else {
                h as f64
            };
    }
    if form == Form::Volume {
        // Interior leaves beside the boundary: about as many again.
        leaves *= 2.0;
    }
    let bytes = nodes * NODE_BYTES as f64 + leaves * leaf_bytes(spec) as f64;
    Some(Estimate {
        nodes,
        leaves,
        bytes,
        growth,
    })
}

fn probe(solid: &dyn Solid, frame: &Frame, depth: u8, form: Form, cell: CellBox, p: &mut Probe) {
    let b = frame.cell_to_world(&cell);
    match solid.classify(&b) {
        Class::Outside => {}
        Class::Inside => {
            if form == Form::Volume || cell.root_face_normal().is_some() {
                p.leaves += 1;
            }
        }
        Class::Boundary => {
            let d = cell.depth();
            let limit = solid.depth_limit(&b).map_or(depth, |l| l.min(depth));
            if d >= limit {
                p.leaves += 1;
            } else if d >= PROBE_DEPTH {
                let h = usize::from(limit - d).min(p.growing.len() - 1);
                p.growing[h] += 1;
            } else {
                if d + 1 == PROBE_DEPTH {
                    p.above += 1;
                }
                p.nodes += 1;
                for c in 0..8 {
                    probe(solid, frame, depth, form, cell.child(c), p);
                }
            }
        }
    }
}

/// The running count of a build's bytes against its limit, shared by the
/// builder's workers. Each worker adds its bytes in batches of at least
/// [`Meter::BATCH`], so the shared counter is touched rarely.
pub(crate) struct Meter {
    limit: Limit,
    leaf: u64,
    used: std::sync::atomic::AtomicU64,
    over: std::sync::atomic::AtomicBool,
}

impl Meter {
    /// Bytes a worker gathers before adding them to the shared count.
    pub(crate) const BATCH: u64 = 1 << 20;

    pub(crate) fn new(limit: Limit, spec: &ChannelSpec) -> Meter {
        Meter {
            limit,
            leaf: leaf_bytes(spec),
            used: 0.into(),
            over: false.into(),
        }
    }

    /// Bytes of one node with `leaves` leaf children.
    pub(crate) fn cost(&self, leaves: usize) -> u64 {
        NODE_BYTES + leaves as u64 * self.leaf
    }

    /// Add a worker's batch (marking the build over the limit once it is).
    pub(crate) fn add(&self, bytes: u64) {
        use std::sync::atomic::Ordering::Relaxed;
        let total = self.used.fetch_add(bytes, Relaxed) + bytes;
        if total > self.limit.bytes {
            self.over.store(true, Relaxed);
        }
    }

    /// Whether the build has passed its limit (workers then stop).
    pub(crate) fn is_over(&self) -> bool {
        self.over.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The error of a build stopped at `depth`.
    pub(crate) fn error(&self, depth: u8) -> String {
        format!(
            "depth {depth}: the build passed the memory limit of {} ({}) after {} of nodes and leaves; lower the depth or raise the limit",
            human(self.limit.bytes),
            self.limit.source,
            human(self.used.load(std::sync::atomic::Ordering::Relaxed)),
        )
    }
}

/// Check the estimate of a build against the limit in force: `Err` with the
/// message when the estimate exceeds it.
pub(crate) fn check_estimate(
    solid: &dyn Solid,
    frame: &Frame,
    depth: u8,
    form: Form,
    spec: &ChannelSpec,
    limit: &Limit,
) -> Result<(), String> {
    let Some(e) = estimate(solid, frame, depth, form, spec) else {
        return Ok(());
    };
    if e.bytes > limit.bytes as f64 {
        return Err(format!(
            "depth {depth}: the tree needs an estimated {} ({:.3e} nodes, {:.3e} leaves, from a probe at depth {PROBE_DEPTH} whose boundary grows {:.2}x per level), more than the memory limit of {} ({}); lower the depth or raise the limit",
            human(e.bytes as u64),
            e.nodes,
            e.leaves,
            e.growth,
            human(limit.bytes),
            limit.source,
        ));
    }
    Ok(())
}
