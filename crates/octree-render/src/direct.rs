//! The direct renderer of the paper's comparison: a back-to-front traversal
//! of the octree for the current eye, each boundary leaf drawn over its
//! projected footprint with the painter's algorithm (nearer leaves,
//! drawn later, overwrite farther ones).
//!
//! Order: in a node, the eye's octant `e` relative to the node's centre is
//! the nearest child; children are visited by decreasing Hamming distance
//! of their index from `e` (`e ^ 7` first, `e` last), which is a valid
//! visibility order for the disjoint octants of one node under central
//! projection.
//!
//! Footprint: the convex hull of the cell's eight projected corners, filled
//! at pixel centres. For an eye outside the cell, the hull is exactly the
//! set of pixels whose primary ray meets the cell, so without ties the image
//! equals the ray caster's; differences come from pixel centres on a cell's
//! silhouette and from leaves that reach behind the eye plane, which are
//! skipped (they matter only with the eye inside the scene box).
//!
//! Single-threaded, as in the paper. Not here: ray casting (see `render`).

use glam::DVec3;
use std::time::Instant;

use octree_core::{CellBox, Child, NodeKind, Root, Tree, child_index};

use crate::camera::Camera;
use crate::error::RenderError;
use crate::math::slab_entry;
use crate::render::{FrameStats, RenderOptions, RenderedFrame};
use crate::schedule::{FrameContext, MISS, Provenance};
use crate::shade::Shading;

/// Children of a node in far-to-near order, for each eye octant.
const FAR_TO_NEAR: [[u8; 8]; 8] = far_to_near();

const fn far_to_near() -> [[u8; 8]; 8] {
    let mut t = [[0u8; 8]; 8];
    let mut e = 0;
    while e < 8 {
        let mut k = 0;
        let mut dist = 4;
        while dist > 0 {
            dist -= 1;
            let mut c = 0;
            while c < 8 {
                if ((c ^ e) as u8).count_ones() == dist {
                    t[e][k] = c as u8;
                    k += 1;
                }
                c += 1;
            }
        }
        e += 1;
    }
    t
}

struct Canvas<'a> {
    tree: &'a Tree,
    camera: &'a Camera,
    shading: &'a Shading,
    eye_int: [f64; 3],
    rgb: Vec<u8>,
    ids: Vec<u32>,
    depth: Option<Vec<f32>>,
    drawn: u64,
    hull: Vec<[f64; 2]>,
}

/// Render `tree` back to front. Honours `opts.want_depth` and
/// `opts.want_ids` (the depth of a pixel is its ray's entry distance into
/// the drawn leaf); `opts.threads` is ignored: this renderer is serial.
///
/// # Errors
/// `RenderErrorKind::Tree` when the shading needs a channel the tree lacks.
pub fn render_direct(
    tree: &Tree,
    camera: &Camera,
    shading: &Shading,
    opts: &RenderOptions,
) -> Result<RenderedFrame, RenderError> {
    shading.check(tree)?;
    let (w, h) = (camera.width(), camera.height());
    let n = w as usize * h as usize;
    let start = Instant::now();
    let mut cv = Canvas {
        tree,
        camera,
        shading,
        eye_int: tree.frame().to_integer(camera.eye()),
        rgb: shading.background.repeat(n),
        ids: vec![MISS; n],
        depth: opts.want_depth.then(|| vec![f32::INFINITY; n]),
        drawn: 0,
        hull: Vec::with_capacity(9),
    };
    match tree.root() {
        Root::Empty => {}
        Root::Leaf(kind) => cv.draw(0, kind, CellBox::ROOT),
        Root::Node => cv.visit(0, CellBox::ROOT),
    }
    let seconds = start.elapsed().as_secs_f64();
    let how = cv
        .ids
        .iter()
        .map(|&i| {
            if i == MISS {
                Provenance::NotWritten
            } else {
                Provenance::Drawn
            }
        })
        .collect();
    let hits = cv.ids.iter().filter(|&&i| i != MISS).count() as u64;
    let ctx = FrameContext::new(tree, camera, shading);
    let mut stats = FrameStats {
        schedule: "direct".into(),
        width: w,
        height: h,
        threads: 1,
        pixels: n as u64,
        hits,
        leaves_drawn: cv.drawn,
        seconds,
        effective_rays: crate::render::count_effective(&ctx),
        ..FrameStats::default()
    };
    stats.finish();
    Ok(RenderedFrame {
        width: w,
        height: h,
        rgb: cv.rgb,
        depth: cv.depth,
        ids: opts.want_ids.then_some(cv.ids),
        how,
        stats,
    })
}

impl Canvas<'_> {
    fn visit(&mut self, node: u32, cell: CellBox) {
        let nd = *self.tree.node(node);
        let half = (cell.edge() / 2) as f64;
        let o = cell.origin().map(f64::from);
        let e = self.eye_int;
        let near = child_index(e[0] >= o[0] + half, e[1] >= o[1] + half, e[2] >= o[2] + half);
        for &c in &FAR_TO_NEAR[near as usize] {
            match nd.child(c) {
                Child::Empty => {}
                Child::Node(m) => self.visit(m, cell.child(c)),
                Child::Leaf { leaf, kind } => {
                    if kind.is_boundary() {
                        self.draw(leaf, kind, cell.child(c));
                    }
                }
            }
        }
    }

    /// Fill the projected footprint of one leaf.
    fn draw(&mut self, leaf: u32, kind: NodeKind, cell: CellBox) {
        let frame = *self.tree.frame();
        let o = cell.origin().map(f64::from);
        let edge = cell.edge() as f64;
        let mut pts = [[0.0f64; 2]; 8];
        for (k, p) in pts.iter_mut().enumerate() {
            let corner = [0, 1, 2].map(|a| o[a] + edge * (((k >> (2 - a)) & 1) as f64));
            match self.camera.project(frame.to_world(corner)) {
                Some(q) => *p = [q[0], q[1]],
                None => return,
            }
        }
        convex_hull(&pts, &mut self.hull);
        if self.hull.len() < 3 {
            return;
        }
        let (w, h) = (self.camera.width() as f64, self.camera.height() as f64);
        let ymin = self.hull.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let ymax = self.hull.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        let row0 = (ymin - 0.5).ceil().max(0.0);
        let row1 = (ymax - 0.5).floor().min(h - 1.0);
        if row0 > row1 {
            return;
        }
        self.drawn += 1;
        let centre = [0, 1, 2].map(|a| o[a] + edge * 0.5);
        let colour = self.shading.shade_leaf(
            self.tree,
            leaf,
            kind,
            &cell,
            self.eye_int,
            (DVec3::from(centre) - DVec3::from(self.eye_int)).to_array(),
        );
        let world_box = frame.cell_to_world(&cell);
        let width = self.camera.width() as usize;
        for py in row0 as u32..=row1 as u32 {
            let yc = py as f64 + 0.5;
            let mut xl = f64::INFINITY;
            let mut xr = f64::NEG_INFINITY;
            let m = self.hull.len();
            for i in 0..m {
                let (p, q) = (self.hull[i], self.hull[(i + 1) % m]);
                if (p[1] <= yc && yc <= q[1]) || (q[1] <= yc && yc <= p[1]) {
                    if p[1] == q[1] {
                        xl = xl.min(p[0].min(q[0]));
                        xr = xr.max(p[0].max(q[0]));
                    } else {
                        let x = p[0] + (yc - p[1]) * (q[0] - p[0]) / (q[1] - p[1]);
                        xl = xl.min(x);
                        xr = xr.max(x);
                    }
                }
            }
            let c0 = (xl - 0.5).ceil().max(0.0);
            let c1 = (xr - 0.5).floor().min(w - 1.0);
            if c0.is_nan() || c1.is_nan() || c0 > c1 {
                continue;
            }
            for px in c0 as u32..=c1 as u32 {
                let i = py as usize * width + px as usize;
                self.rgb[3 * i..3 * i + 3].copy_from_slice(&colour);
                self.ids[i] = leaf;
                if let Some(depth) = &mut self.depth {
                    let r = self.camera.ray(px, py);
                    depth[i] = slab_entry(r.origin(), r.dir(), world_box.min, world_box.max)
                        .map_or(f32::INFINITY, |t| t as f32);
                }
            }
        }
    }
}

/// Convex hull of `pts` (Andrew's monotone chain), counter-clockwise in a
/// y-up sense, into `out`. O(n log n) for n = 8.
fn convex_hull(pts: &[[f64; 2]; 8], out: &mut Vec<[f64; 2]>) {
    let mut p = *pts;
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    out.clear();
    for &q in &p {
        while out.len() >= 2 && cross(out[out.len() - 2], out[out.len() - 1], q) <= 0.0 {
            out.pop();
        }
        out.push(q);
    }
    let lower = out.len() + 1;
    for &q in p.iter().rev().skip(1) {
        while out.len() >= lower && cross(out[out.len() - 2], out[out.len() - 1], q) <= 0.0 {
            out.pop();
        }
        out.push(q);
    }
    out.pop();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FullSchedule, compare, render};
    use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, NormalEncoding, Sphere, build};

    #[test]
    fn order_table_is_far_to_near() {
        for e in 0..8u8 {
            let row = FAR_TO_NEAR[e as usize];
            assert_eq!(row[0], e ^ 7);
            assert_eq!(row[7], e);
            let mut sorted = row;
            sorted.sort();
            assert_eq!(sorted, [0, 1, 2, 3, 4, 5, 6, 7]);
            for k in 1..8 {
                assert!((row[k - 1] ^ e).count_ones() >= (row[k] ^ e).count_ones());
            }
        }
    }

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let pts = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.2, 0.3],
            [0.0, 0.0],
            [1.0, 1.0],
        ];
        let mut h = Vec::new();
        convex_hull(&pts, &mut h);
        assert_eq!(h.len(), 4, "{h:?}");
    }

    #[test]
    fn direct_matches_ray_casting_almost_everywhere() {
        let s = Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [90, 160, 220],
        };
        let opts = BuildOptions {
            depth: 6,
            channels: ChannelSpec {
                normal: Some(NormalEncoding::Oct16),
                colour: Some(ColourEncoding::Rgb8),
                diffuse: false,
                surface: None,
            },
            ..BuildOptions::default()
        };
        let tree = build(&s, &opts, &|_| {}).unwrap();
        let cam = Camera::new([1.2, 1.5, 3.5], [0.0; 3], [0.0, 1.0, 0.0], 45.0, 120, 90).unwrap();
        let shading = Shading::default();
        let ro = RenderOptions {
            threads: 1,
            want_depth: false,
            want_ids: true,
            surface: false,
            simd: None,
        };
        let rc = render(&tree, &cam, &shading, &FullSchedule, &ro).unwrap();
        let dr = render_direct(&tree, &cam, &shading, &ro).unwrap();
        let c = compare(&rc, &dr).unwrap();
        assert!(dr.stats.leaves_drawn > 0);
        assert!(
            rc.stats.hits > 500 && dr.stats.hits > 500,
            "{:?} {:?}",
            rc.stats,
            dr.stats
        );
        let mism = c.leaf_mismatches.unwrap();
        // Only silhouette ties may differ.
        assert!(mism * 200 <= c.pixels, "{c:?}");
    }
}
