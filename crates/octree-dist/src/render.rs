//! Sort-last rendering: each rank renders the parts it holds, the frames
//! are composited by nearest hit with direct send, and rank 0 assembles the
//! image.
//!
//! Steps, each ending in [`agree`] so that a failure anywhere stops every
//! rank together:
//! 1. every rank reads the manifest and its parts (`partition::parts_of_rank`;
//!    a rank past the number of parts holds none and is idle);
//! 2. each rank renders its parts (`render_part`) and merges them into one
//!    layer of [`Fragment`]s;
//! 3. the `A = min(ranks, parts)` active ranks each own a chunk of rows of
//!    the image (`composite::chunk`); every active rank sends each other
//!    owner the *hits* of its layer in that owner's chunk (one `all_to_all`:
//!    direct send, sparse), and the owner merges them into its own layer's
//!    chunk (`composite::merge_hits`; misses never win, so the owner's own
//!    misses carry the background);
//! 4. rank 0 gathers the hits of the merged chunks (`gather`) and lays them
//!    over its own layer, then gathers the ranks' reports.
//!
//! Bytes sent by an active rank: 22 bytes (`composite::HIT_BYTES`) per pixel
//! its parts hit outside its own chunk, and 22 per hit pixel of its merged
//! chunk (to rank 0, which sends none).
//!
//! Not here: reading flags or writing files (the CLI), the transport
//! (`comm`).

use std::path::Path;
use std::time::Instant;

use octree_core::Tree;
use octree_render::{Camera, FrameStats, RenderOptions, Schedule, Shading, render};
use serde::{Deserialize, Serialize};

use crate::comm::{Comm, agree, peak_rss_bytes};
use crate::composite::{Fragment, Rays, chunk, decode_hits, encode_hits, merge, merge_hits};
use crate::error::DistError;
use crate::partition::{Manifest, Part, load_part, parts_of_rank, read_manifest};

/// Render one part: its frame as fragments, hit leaves renumbered into the
/// whole tree, and the frame's statistics.
///
/// # Errors
/// As `octree_render::render` (a shading that needs a channel the tree
/// lacks, a thread pool that cannot be built).
pub fn render_part(
    part: &Part,
    camera: &Camera,
    shading: &Shading,
    schedule: &dyn Schedule,
    opts: &RenderOptions,
) -> Result<(Vec<Fragment>, FrameStats), DistError> {
    let opts = RenderOptions {
        want_depth: true,
        want_ids: true,
        ..*opts
    };
    let frame = render(&part.tree, camera, shading, schedule, &opts)?;
    let ids = frame.ids.as_ref().expect("asked for ids");
    // The cells of the leaves hit, found in one walk of the leaves (which
    // come in leaf order): memory per leaf hit, not per leaf of the part.
    let mut hit: Vec<u32> = ids.iter().copied().filter(|&l| l != octree_render::MISS).collect();
    hit.sort_unstable();
    hit.dedup();
    let mut cells = vec![([0u16; 3], 0u8); hit.len()];
    let mut next = 0;
    part.tree.for_each_leaf(|cell, _, leaf| {
        if next < hit.len() && hit[next] == leaf {
            cells[next] = (cell.origin().map(|c| c as u16), cell.depth());
            next += 1;
        }
    });
    let cell_of = |leaf: u32| cells[hit.binary_search(&leaf).expect("a hit leaf is a leaf of the part")];
    let depth = frame.depth.as_ref().expect("asked for depth");
    let frags = (0..ids.len())
        .map(|i| {
            let rgb = [frame.rgb[3 * i], frame.rgb[3 * i + 1], frame.rgb[3 * i + 2]];
            match ids[i] {
                octree_render::MISS => Fragment::miss(rgb),
                leaf => {
                    let (origin, cell_depth) = cell_of(leaf);
                    Fragment {
                        rgb,
                        leaf: part.leaf_map.global(leaf),
                        origin,
                        cell_depth,
                        depth: depth[i],
                    }
                }
            }
        })
        .collect();
    Ok((frags, frame.stats))
}

/// The camera and shading for a part's tree (the CLI's view of an `.oct`).
pub type ViewOf<'a> = dyn Fn(&Tree) -> Result<(Camera, Shading), DistError> + 'a;

/// A composited frame (on rank 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Composite {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8, row-major from the top-left.
    pub rgb: Vec<u8>,
    /// Hit leaf per pixel, an index into the whole tree (`MISS` for a miss).
    pub ids: Vec<u32>,
    /// Hit distance per pixel (`f32::INFINITY` for a miss).
    pub depth: Vec<f32>,
}

impl Composite {
    /// The frame of one layer.
    fn from_layer(width: u32, height: u32, frags: &[Fragment]) -> Composite {
        Composite {
            width,
            height,
            rgb: frags.iter().flat_map(|f| f.rgb).collect(),
            ids: frags.iter().map(|f| f.leaf).collect(),
            depth: frags.iter().map(|f| f.depth).collect(),
        }
    }

    /// Pixel `i` shows `f`.
    fn put(&mut self, i: usize, f: &Fragment) {
        self.rgb[3 * i..3 * i + 3].copy_from_slice(&f.rgb);
        self.ids[i] = f.leaf;
        self.depth[i] = f.depth;
    }
}

/// What one rank did (gathered on rank 0 for the report).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RankReport {
    /// The rank.
    pub rank: usize,
    /// The parts it held.
    pub parts: Vec<usize>,
    /// Leaves in them.
    pub leaves: u64,
    /// Bytes of part files read.
    pub bytes_read: u64,
    /// Seconds reading its parts.
    pub load_seconds: f64,
    /// Seconds rendering its parts.
    pub render_seconds: f64,
    /// Seconds compositing (exchange and merge, to the end of the gather).
    pub composite_seconds: f64,
    /// Bytes it sent to other ranks while compositing.
    pub bytes_sent: u64,
    /// Peak resident memory, bytes (Linux), at the end of the frame.
    pub peak_rss_bytes: Option<u64>,
    /// Each of its parts' frames.
    pub frames: Vec<PartFrame>,
}

/// One part's frame, in short.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PartFrame {
    /// Traversals started.
    pub rays: u64,
    /// Pixels showing one of its leaves.
    pub hits: u64,
    /// Nodes visited.
    pub nodes_visited: u64,
    /// Seconds.
    pub seconds: f64,
}

impl PartFrame {
    fn of(s: &FrameStats) -> PartFrame {
        PartFrame {
            rays: s.rays,
            hits: s.hits,
            nodes_visited: s.nodes_visited,
            seconds: s.seconds,
        }
    }
}

/// The result of [`render_distributed`].
#[derive(Clone, Debug)]
pub struct Distributed {
    /// The manifest (every rank).
    pub manifest: Manifest,
    /// The composited frame, on rank 0 only.
    pub frame: Option<Composite>,
    /// Every rank's report, on rank 0 only.
    pub ranks: Vec<RankReport>,
    /// Seconds from the start of rendering to the assembled frame (rank 0).
    pub frame_seconds: f64,
}

/// Render the partition at `input` across the ranks of `comm`; `view`
/// gives the camera and shading of a part (every part has the whole tree's
/// frame and channels, so every rank gets the same view); `pre` is this
/// rank's outcome of the checks before (the root's output planning), shared
/// with the first step.
///
/// # Errors
/// On every rank alike: the failing ranks and their reasons (a manifest or
/// part that cannot be read, a view or frame that cannot be made), or a
/// compositing fault.
pub fn render_distributed(
    comm: &dyn Comm,
    input: &Path,
    view: &ViewOf<'_>,
    schedule: &dyn Schedule,
    opts: &RenderOptions,
    pre: Result<(), DistError>,
) -> Result<Distributed, DistError> {
    let (rank, size) = (comm.rank(), comm.size());
    let mut report = RankReport {
        rank,
        ..RankReport::default()
    };
    // 1. The manifest and this rank's parts.
    let load_start = Instant::now();
    let loaded = pre.and_then(|_| {
        let m = read_manifest(input)?;
        let range = parts_of_rank(rank, size, m.parts.len());
        let parts = range.map(|i| load_part(input, &m, i)).collect::<Result<Vec<_>, _>>()?;
        let view = match parts.first() {
            Some(p) => Some(view(&p.tree)?),
            None => None,
        };
        Ok((m, parts, view))
    });
    let (manifest, parts, view) = agree(comm, loaded)?;
    report.load_seconds = load_start.elapsed().as_secs_f64();
    report.parts = parts.iter().map(|p| p.index).collect();
    report.leaves = parts.iter().map(|p| p.tree.n_leaves() as u64).sum();
    report.bytes_read = parts.iter().map(|p| p.bytes_read).sum();
    let active = size.min(manifest.parts.len());

    // 2. Render this rank's parts into one layer.
    let start = Instant::now();
    let layer = (|| -> Result<Option<(Vec<Fragment>, u32, u32)>, DistError> {
        let Some((camera, shading)) = &view else {
            return Ok(None);
        };
        let rays_tree = &parts[0].tree;
        let rays = Rays::new(rays_tree, camera, shading);
        let mut layer: Option<Vec<Fragment>> = None;
        for p in &parts {
            let (frags, stats) = render_part(p, camera, shading, schedule, opts)?;
            report.frames.push(PartFrame::of(&stats));
            match &mut layer {
                None => layer = Some(frags),
                Some(acc) => merge(acc, &frags, 0, &rays)?,
            }
        }
        Ok(layer.map(|l| (l, camera.width(), camera.height())))
    })();
    let layer = agree(comm, layer)?;
    report.render_seconds = start.elapsed().as_secs_f64();

    // 3. Direct send among the active ranks, hits only: each owner starts
    // from its own layer's chunk (misses never win, so the background
    // colours are its own) and merges the hits the others send.
    let comp_start = Instant::now();
    let out: Vec<Vec<u8>> = (0..size)
        .map(|j| match &layer {
            Some((l, _, _)) if j < active && j != rank => encode_hits(&l[chunk(l.len(), active, j)]),
            _ => Vec::new(),
        })
        .collect();
    report.bytes_sent = out.iter().map(|b| b.len() as u64).sum();
    let (pixels, size_wh) = match &layer {
        Some((l, w, h)) => (l.len(), Some((*w, *h))),
        None => (0, None),
    };
    let mine = chunk(pixels, active, rank);
    // Keep this rank's chunk, and on rank 0 the base of the frame (its own
    // layer: every pixel the composite misses, it misses too).
    let (own, base) = match layer {
        Some((l, w, h)) => {
            let own = l[mine.clone()].to_vec();
            let base = (rank == 0).then(|| Composite::from_layer(w, h, &l));
            (Some(own), base)
        }
        None => (None, None),
    };
    let received = comm.all_to_all(out);
    let merged = (|| -> Result<Vec<u8>, DistError> {
        let (Some(mut acc), Some((camera, shading))) = (own, &view) else {
            return Ok(Vec::new());
        };
        let rays = Rays::new(&parts[0].tree, camera, shading);
        for (r, bytes) in received.iter().enumerate().take(active) {
            if r != rank {
                merge_hits(&mut acc, &decode_hits(bytes, mine.len())?, mine.start, &rays)?;
            }
        }
        Ok(encode_hits(&acc))
    })();
    drop(received);
    let merged = agree(comm, merged)?;
    if rank != 0 {
        report.bytes_sent += merged.len() as u64;
    }
    // 4. Rank 0 lays the merged hits over its base.
    let chunks = comm.gather(merged);
    let frame = match (chunks, base, size_wh) {
        (Some(chunks), Some(mut frame), Some(_)) => {
            for (r, bytes) in chunks.iter().enumerate().take(active) {
                let c = chunk(pixels, active, r);
                for (i, f) in decode_hits(bytes, c.len())? {
                    frame.put(c.start + i, &f);
                }
            }
            Some(frame)
        }
        _ => None,
    };
    report.composite_seconds = comp_start.elapsed().as_secs_f64();
    let frame_seconds = start.elapsed().as_secs_f64();
    report.peak_rss_bytes = peak_rss_bytes();
    let text = serde_json::to_vec(&report).expect("a report serialises");
    let ranks = match comm.gather(text) {
        Some(reports) => reports
            .iter()
            .map(|r| serde_json::from_slice(r).map_err(|e| DistError::new(format!("a rank's report: {e}"))))
            .collect::<Result<Vec<RankReport>, _>>()?,
        None => Vec::new(),
    };
    Ok(Distributed {
        manifest,
        frame,
        ranks,
        frame_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_of_active_ranks_tile_the_layer() {
        // Owners 0..A take consecutive chunks: what rank 0 concatenates.
        let pixels = 800 * 600;
        for a in 1..=5 {
            let total: usize = (0..a).map(|j| chunk(pixels, a, j).len()).sum();
            assert_eq!(total, pixels);
        }
    }
}
