//! A city: terrain from a 16-bit heightmap with a colour texture, plus
//! buildings extruded from GeoJSON footprints, each at its own depth.
//!
//! World frame: x east, y north, z up, all in the units of the
//! [`TerrainSpec`] (metres for the fixture). The heightmap's row 0 is the
//! northern edge; sample `(i, j)` sits at the centre of its pixel, and the
//! terrain between samples is bilinear. The terrain solid is the slab
//! `{base <= z < h(x, y)}` between the outermost sample centres (half a
//! pixel inside the extent; `base` a little below the lowest sample), so it is an isosurface of `h(x, y) - z` on a grid with
//! two layers (bilinear in x, y and linear in z: exact), classified by the
//! same min/max pyramid as any field (see `field`).
//!
//! A building is a prism: its footprint (a GeoJSON Polygon or MultiPolygon,
//! holes allowed, even-odd rule) from 1 m below the lowest terrain under it
//! to its `height` above the highest terrain under it (a flat roof).
//! Footprints are found through a uniform 2D grid of polygon indices, and
//! the edges of a polygon of many edges through a grid of their own, both
//! when its rings are checked for self-intersection and when a box, a ray
//! or a nearest-wall query meets it: the work per box does not grow with
//! the vertex count of a long ring, and the answers are those of a scan
//! over all edges.
//!
//! Depths: [`City::depth_limit`] answers the building depth for boxes that
//! meet a building's surface and the terrain depth elsewhere, so the terrain
//! can be coarse and the buildings fine.
//!
//! Not here: roof shapes, bridges, vegetation; reprojection (the fixture is
//! converted once by `scripts/city_convert.py`).

use std::path::Path;

use octree_core::{Aabb, Class, Solid, Surface};
use serde_json::Value;

use crate::error::{Error, ErrorKind};
use crate::field::{Grid, IsoOptions, Isosurface};

/// Where a heightmap lies in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerrainSpec {
    /// `[xmin, ymin, xmax, ymax]` of the heightmap's outer pixel edges.
    pub extent: [f64; 4],
    /// World heights of PNG values 0 and 65535.
    pub height_range: (f64, f64),
}

impl TerrainSpec {
    /// Read `extent` and `height_range` from a JSON object (the fixture's
    /// `terrain.json`).
    ///
    /// # Errors
    /// `ErrorKind::Io`, or `ErrorKind::Format` naming the missing or
    /// malformed key; each names the file.
    pub fn read_json(path: impl AsRef<Path>) -> Result<TerrainSpec, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
        let fmt = |m: String| Error::file(path, ErrorKind::Format(m));
        let v: Value = serde_json::from_str(&text).map_err(|e| fmt(format!("bad JSON: {e}")))?;
        let nums = |key: &str, n: usize| -> Result<Vec<f64>, Error> {
            let a = v
                .get(key)
                .and_then(Value::as_array)
                .ok_or_else(|| fmt(format!("no array {key:?}")))?;
            let out: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
            if out.len() != n || a.len() != n || !out.iter().all(|x| x.is_finite()) {
                return Err(fmt(format!("{key:?} must hold {n} finite numbers")));
            }
            Ok(out)
        };
        let e = nums("extent", 4)?;
        let h = nums("height_range", 2)?;
        let spec = TerrainSpec {
            extent: [e[0], e[1], e[2], e[3]],
            height_range: (h[0], h[1]),
        };
        spec.check(&path.display().to_string())?;
        Ok(spec)
    }

    fn check(&self, name: &str) -> Result<(), Error> {
        let e = self.extent;
        if !(e[2] > e[0] && e[3] > e[1] && self.height_range.1 > self.height_range.0) {
            return Err(Error::new(
                name,
                ErrorKind::Options(format!("extent {e:?} or height range {:?} is empty", self.height_range)),
            ));
        }
        Ok(())
    }
}

/// Heights in world units, row 0 = north.
///
/// Invariant: `heights.len() == width * height`, both at least 2, all finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Heightmap {
    width: usize,
    height: usize,
    heights: Vec<f32>,
}

impl Heightmap {
    /// A heightmap from world heights (row 0 = north).
    ///
    /// # Errors
    /// `ErrorKind::Options` for fewer than 2 x 2 samples, a wrong count or a
    /// non-finite height.
    pub fn new(width: usize, height: usize, heights: Vec<f32>, source_name: &str) -> Result<Heightmap, Error> {
        if width < 2 || height < 2 || heights.len() != width * height || !heights.iter().all(|h| h.is_finite()) {
            return Err(Error::new(
                source_name,
                ErrorKind::Options(format!(
                    "heightmap {width} x {height} with {} finite samples",
                    heights.len()
                )),
            ));
        }
        Ok(Heightmap { width, height, heights })
    }

    /// Samples per row and rows.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Height of sample `(i, j)` (column, row from the north).
    pub fn at(&self, i: usize, j: usize) -> f32 {
        self.heights[j * self.width + i]
    }
}

/// Read a 16-bit grayscale PNG heightmap; value `v` is at height
/// `lo + (hi - lo) * v / 65535` for `spec.height_range = (lo, hi)`.
///
/// # Errors
/// `ErrorKind::Io`; `ErrorKind::Format` for bytes that are not a PNG;
/// `ErrorKind::Unsupported` for any PNG other than 16-bit grayscale; each
/// names the file.
pub fn read_heightmap(path: impl AsRef<Path>, spec: &TerrainSpec) -> Result<Heightmap, Error> {
    let path = path.as_ref();
    let img = open_png(path)?;
    let image::DynamicImage::ImageLuma16(g) = img else {
        return Err(Error::file(
            path,
            ErrorKind::Unsupported(format!(
                "a heightmap must be a 16-bit grayscale PNG; this one is {}",
                describe(img.color())
            )),
        ));
    };
    let (lo, hi) = spec.height_range;
    let heights = g
        .pixels()
        .map(|p| (lo + (hi - lo) * p.0[0] as f64 / 65535.0) as f32)
        .collect();
    Heightmap::new(
        g.width() as usize,
        g.height() as usize,
        heights,
        &path.display().to_string(),
    )
}

fn describe(c: image::ColorType) -> String {
    let bits = c.bits_per_pixel() / c.channel_count() as u16;
    let kind = match c.channel_count() {
        1 => "grayscale",
        2 => "grayscale with alpha",
        3 => "RGB",
        _ => "RGBA",
    };
    format!("{bits}-bit {kind}")
}

fn open_png(path: &Path) -> Result<image::DynamicImage, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| Error::file(path, ErrorKind::Format(format!("cannot decode as PNG: {e}"))))
}

/// A colour texture draped over the terrain's extent (row 0 = north).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
}

impl Texture {
    /// A texture of one colour.
    pub fn uniform(colour: [u8; 3]) -> Texture {
        Texture {
            width: 1,
            height: 1,
            rgb: vec![colour],
        }
    }

    /// The colour at fractions `(s, t)` of the extent (s east, t north),
    /// nearest texel.
    pub fn sample(&self, s: f64, t: f64) -> [u8; 3] {
        let i = ((s * self.width as f64).floor().max(0.0) as usize).min(self.width - 1);
        let j = (((1.0 - t) * self.height as f64).floor().max(0.0) as usize).min(self.height - 1);
        self.rgb[j * self.width + i]
    }
}

/// Read a PNG texture (any colour type; converted to 8-bit RGB).
///
/// # Errors
/// `ErrorKind::Io` or `ErrorKind::Format`, naming the file.
pub fn read_texture(path: impl AsRef<Path>) -> Result<Texture, Error> {
    let img = open_png(path.as_ref())?.to_rgb8();
    Ok(Texture {
        width: img.width() as usize,
        height: img.height() as usize,
        rgb: img.pixels().map(|p| p.0).collect(),
    })
}

/// One polygon: an outer ring and holes, each closed (last point = first).
pub type Polygon = Vec<Vec<[f64; 2]>>;

/// A building footprint and its height above the terrain.
#[derive(Clone, Debug, PartialEq)]
pub struct Footprint {
    /// The polygons of the footprint (one for a GeoJSON Polygon).
    pub polygons: Vec<Polygon>,
    /// Height of the flat roof above the highest terrain under it.
    pub height: f64,
}

/// Read building footprints from a GeoJSON FeatureCollection of Polygon and
/// MultiPolygon features with a numeric `height` property.
///
/// # Errors
/// `ErrorKind::Io`; `ErrorKind::Format` for JSON that is not a
/// FeatureCollection; `ErrorKind::Feature` (with the feature's index) for
/// another geometry type, a missing or non-positive height, a ring with
/// fewer than four positions, an unclosed ring or a self-intersecting ring;
/// each names the file.
pub fn read_buildings(path: impl AsRef<Path>) -> Result<Vec<Footprint>, Error> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, ErrorKind::Io(e)))?;
    parse_buildings(&text, &path.display().to_string())
}

/// Parse GeoJSON footprints; `source_name` names them in errors.
///
/// # Errors
/// As [`read_buildings`].
pub fn parse_buildings(text: &str, source_name: &str) -> Result<Vec<Footprint>, Error> {
    let fmt = |m: String| Error::new(source_name, ErrorKind::Format(m));
    let v: Value = serde_json::from_str(text).map_err(|e| fmt(format!("bad JSON: {e}")))?;
    if v.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
        return Err(fmt("the top level is not a GeoJSON FeatureCollection".into()));
    }
    let features = v
        .get("features")
        .and_then(Value::as_array)
        .ok_or_else(|| fmt("no \"features\" array".into()))?;
    let mut out = Vec::with_capacity(features.len());
    for (index, f) in features.iter().enumerate() {
        let bad = |reason: String| Error::new(source_name, ErrorKind::Feature { index, reason });
        let height = f
            .get("properties")
            .and_then(|p| p.get("height"))
            .and_then(Value::as_f64)
            .ok_or_else(|| bad("no numeric \"height\" property".into()))?;
        if !(height.is_finite() && height > 0.0) {
            return Err(bad(format!("height {height} must be positive")));
        }
        let g = f.get("geometry").ok_or_else(|| bad("no geometry".into()))?;
        let coords = g
            .get("coordinates")
            .ok_or_else(|| bad("geometry has no coordinates".into()))?;
        let polys: Vec<&Value> = match g.get("type").and_then(Value::as_str) {
            Some("Polygon") => vec![coords],
            Some("MultiPolygon") => coords
                .as_array()
                .ok_or_else(|| bad("MultiPolygon coordinates are not an array".into()))?
                .iter()
                .collect(),
            other => {
                return Err(bad(format!(
                    "geometry type {other:?}; only Polygon and MultiPolygon are read"
                )));
            }
        };
        let mut polygons = Vec::with_capacity(polys.len());
        for p in polys {
            let rings = p
                .as_array()
                .ok_or_else(|| bad("polygon is not an array of rings".into()))?;
            if rings.is_empty() {
                return Err(bad("polygon has no rings".into()));
            }
            let mut poly = Vec::with_capacity(rings.len());
            for (ri, r) in rings.iter().enumerate() {
                let ring = parse_ring(r).map_err(|m| bad(format!("ring {ri} {m}")))?;
                check_ring(&ring).map_err(|m| bad(format!("ring {ri} {m}")))?;
                poly.push(ring);
            }
            polygons.push(poly);
        }
        out.push(Footprint { polygons, height });
    }
    Ok(out)
}

fn parse_ring(r: &Value) -> Result<Vec<[f64; 2]>, String> {
    let pts = r.as_array().ok_or("is not an array of positions")?;
    pts.iter()
        .enumerate()
        .map(|(k, p)| {
            let a = p
                .as_array()
                .filter(|a| a.len() >= 2)
                .ok_or(format!("position {k} is not [x, y]"))?;
            match (a[0].as_f64(), a[1].as_f64()) {
                (Some(x), Some(y)) if x.is_finite() && y.is_finite() => Ok([x, y]),
                _ => Err(format!("position {k} is not two finite numbers")),
            }
        })
        .collect()
}

/// Check a ring: at least four positions, closed, and simple (no two
/// non-adjacent edges meet, no two adjacent edges fold back over each
/// other). The error names the first offending pair `(i, j)`, `i < j`, in
/// lexicographic order. Rings of more than [`RING_INDEX_MIN`] edges test
/// only the pairs an [`EdgeGrid`] finds near each other (about O(n) for
/// rings of short edges, the same answer as all pairs); smaller rings test
/// every pair.
fn check_ring(ring: &[[f64; 2]]) -> Result<(), String> {
    if ring.len() < 4 {
        return Err(format!("has {} positions; a closed ring needs at least 4", ring.len()));
    }
    let (first, last) = (ring[0], ring[ring.len() - 1]);
    if first != last {
        return Err(format!("is not closed: first position {first:?}, last {last:?}"));
    }
    // Drop repeated consecutive positions: they make zero-length edges.
    let mut pts: Vec<[f64; 2]> = Vec::with_capacity(ring.len());
    for &p in ring {
        if pts.last() != Some(&p) {
            pts.push(p);
        }
    }
    let n = pts.len() - 1;
    if n < 3 {
        return Err("has fewer than three distinct corners".into());
    }
    let bad = if n > RING_INDEX_MIN {
        first_bad_pair_indexed(&pts)
    } else {
        first_bad_pair_all(&pts)
    };
    match bad {
        None => Ok(()),
        Some(BadPair { i, j, overlap: true }) => Err(format!("intersects itself: edges {i} and {j} overlap")),
        Some(BadPair { i, j, overlap: false }) => Err(format!(
            "intersects itself: edges {i} and {j} meet (self-intersecting polygon)"
        )),
    }
}

/// Rings of more edges than this are checked through an [`EdgeGrid`].
const RING_INDEX_MIN: usize = 32;
/// Polygons of more edges than this classify through a [`PolyIndex`].
const POLY_INDEX_MIN: usize = 64;

/// Two edges of a ring that break simplicity: adjacent ones that overlap
/// (`overlap`) or non-adjacent ones that meet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct BadPair {
    i: usize,
    j: usize,
    overlap: bool,
}

/// The first bad pair of the closed ring `pts` (no repeated consecutive
/// positions, at least 3 edges), testing every pair. O(n^2).
fn first_bad_pair_all(pts: &[[f64; 2]]) -> Option<BadPair> {
    let n = pts.len() - 1;
    for i in 0..n {
        for j in i + 1..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let (a, b, c, d) = (pts[i], pts[i + 1], pts[j], pts[j + 1]);
            if adjacent {
                // Adjacent edges share one corner; they must not fold back over each other.
                if collinear_overlap(a, b, c, d) {
                    return Some(BadPair { i, j, overlap: true });
                }
            } else if segments_meet(a, b, c, d) {
                return Some(BadPair { i, j, overlap: false });
            }
        }
    }
    None
}

/// [`first_bad_pair_all`] through an [`EdgeGrid`]: for each `i` in turn, the
/// least `j > i` among the adjacent edges and the edges that share a grid
/// cell with edge `i`. Two edges that [`segments_meet`] lie within rounding
/// of each other, so they share a cell: the answer is the same.
fn first_bad_pair_indexed(pts: &[[f64; 2]]) -> Option<BadPair> {
    let n = pts.len() - 1;
    let segs: Vec<[[f64; 2]; 2]> = (0..n).map(|i| [pts[i], pts[i + 1]]).collect();
    let grid = EdgeGrid::new(&segs);
    // stamp[j] == i: edge j was already tested against edge i.
    let mut stamp = vec![usize::MAX; n];
    for i in 0..n {
        let [a, b] = segs[i];
        if i + 1 < n && collinear_overlap(a, b, segs[i + 1][0], segs[i + 1][1]) {
            return Some(BadPair {
                i,
                j: i + 1,
                overlap: true,
            });
        }
        let mut best = None;
        if i == 0 && collinear_overlap(a, b, segs[n - 1][0], segs[n - 1][1]) {
            best = Some(BadPair {
                i,
                j: n - 1,
                overlap: true,
            });
        }
        grid.segment_cells(a, b, |c| {
            for &j in grid.cell(c) {
                let j = j as usize;
                let limit = best.map_or(n, |p: BadPair| p.j);
                if j <= i + 1 || j >= limit || (i == 0 && j == n - 1) || stamp[j] == i {
                    continue;
                }
                stamp[j] = i;
                if segments_meet(a, b, segs[j][0], segs[j][1]) {
                    best = Some(BadPair { i, j, overlap: false });
                }
            }
        });
        if best.is_some() {
            return best;
        }
    }
    None
}

/// A uniform grid over a set of segments (at most about four cells per
/// segment, over their bounding box). Each segment is listed in every cell it
/// passes through or comes within 1/256 of a cell of, so rounding in the
/// grid's arithmetic (far smaller: cells are at least 2^-30 of the largest
/// coordinate) never loses a segment from a cell it touches.
#[derive(Clone, Debug)]
struct EdgeGrid {
    origin: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    /// Cell `c`'s segments are `items[start[c]..start[c + 1]]`.
    start: Vec<usize>,
    items: Vec<u32>,
}

impl EdgeGrid {
    fn new(segs: &[[[f64; 2]; 2]]) -> EdgeGrid {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for s in segs {
            for p in s {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let n = segs.len().max(1) as f64;
        let (sx, sy) = (hi[0] - lo[0], hi[1] - lo[1]);
        let big = lo.iter().chain(&hi).fold(0.0f64, |m, v| m.max(v.abs()));
        // Long edges are listed in every cell along them: a cell of at least
        // the L1 length of all segments / 28n bounds the listings by about
        // 3 L1 / cell + 9n < 100n (a zigzag of edges across the whole ring
        // would otherwise list n^1.5).
        let l1: f64 = segs
            .iter()
            .map(|[a, b]| (b[0] - a[0]).abs() + (b[1] - a[1]).abs())
            .sum();
        let cell = (sx * sy / (4.0 * n))
            .sqrt()
            .max(sx.max(sy) / (4.0 * n))
            .max(l1 / (28.0 * n))
            .max(big * (-30.0f64).exp2());
        let mut grid = EdgeGrid {
            origin: lo,
            cell,
            dims: [1, 1],
            start: Vec::new(),
            items: Vec::new(),
        };
        if segs.len() > 1 && sx.is_finite() && sy.is_finite() && cell.is_finite() && cell > 0.0 {
            // At most 4n + 4 sqrt(n) + 1 cells: cell >= sqrt(sx sy / 4n) and >= max(sx, sy) / 4n.
            grid.dims = [sx, sy].map(|s| ((s / cell).ceil() as usize).max(1));
        }
        let cells = grid.dims[0] * grid.dims[1];
        let mut count = vec![0usize; cells + 1];
        for s in segs {
            grid.segment_cells(s[0], s[1], |c| count[c + 1] += 1);
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[cells]];
        for (e, s) in segs.iter().enumerate() {
            grid.segment_cells(s[0], s[1], |c| {
                items[fill[c]] = e as u32;
                fill[c] += 1;
            });
        }
        grid.start = count;
        grid.items = items;
        grid
    }

    /// The cell index along axis `k` of coordinate `v`, clamped to the grid.
    fn coord(&self, v: f64, k: usize) -> usize {
        if self.dims[k] == 1 {
            return 0;
        }
        let t = ((v - self.origin[k]) / self.cell).floor();
        if t.is_nan() {
            0
        } else {
            t.clamp(0.0, (self.dims[k] - 1) as f64) as usize
        }
    }

    fn cell(&self, c: usize) -> &[u32] {
        &self.items[self.start[c]..self.start[c + 1]]
    }

    /// Visit the cells the segment `ab` passes within `cell / 256` of,
    /// column by column (some cells twice at most is harmless: visitors
    /// either dedupe or count).
    fn segment_cells(&self, a: [f64; 2], b: [f64; 2], mut visit: impl FnMut(usize)) {
        if self.dims == [1, 1] {
            visit(0);
            return;
        }
        let m = self.cell / 256.0;
        let (p, q) = if a[0] <= b[0] { (a, b) } else { (b, a) };
        let (ylo, yhi) = (a[1].min(b[1]), a[1].max(b[1]));
        for cx in self.coord(p[0] - m, 0)..=self.coord(q[0] + m, 0) {
            let (mut y0, mut y1) = (ylo, yhi);
            if q[0] > p[0] {
                // The segment's y over this column, widened by m each side.
                let x0 = (self.origin[0] + cx as f64 * self.cell - m).clamp(p[0], q[0]);
                let x1 = (self.origin[0] + (cx + 1) as f64 * self.cell + m).clamp(p[0], q[0]);
                let slope = (q[1] - p[1]) / (q[0] - p[0]);
                let (ya, yb) = (p[1] + (x0 - p[0]) * slope, p[1] + (x1 - p[0]) * slope);
                if ya.is_finite() && yb.is_finite() {
                    y0 = ya.min(yb).clamp(ylo, yhi);
                    y1 = ya.max(yb).clamp(ylo, yhi);
                }
            }
            for cy in self.coord(y0 - m, 1)..=self.coord(y1 + m, 1) {
                visit(cy * self.dims[0] + cx);
            }
        }
    }
}

/// The edges of a polygon of many edges (all rings, in ring order) in an
/// [`EdgeGrid`], so that a box, a ray or a nearest-edge query looks only at
/// the edges near it. Each query gives exactly the answer of the scan over
/// all edges (the tests compare them).
#[derive(Clone, Debug)]
struct PolyIndex {
    segs: Vec<[[f64; 2]; 2]>,
    grid: EdgeGrid,
}

impl PolyIndex {
    fn new(poly: &Polygon) -> PolyIndex {
        let segs: Vec<[[f64; 2]; 2]> = poly
            .iter()
            .flat_map(|ring| ring.windows(2).map(|w| [w[0], w[1]]))
            .collect();
        let grid = EdgeGrid::new(&segs);
        PolyIndex { segs, grid }
    }

    /// Whether an edge meets the closed rectangle `lo..hi`.
    fn meets_rect(&self, lo: [f64; 2], hi: [f64; 2]) -> bool {
        let g = &self.grid;
        let (x0, x1, y0, y1) = (
            g.coord(lo[0], 0),
            g.coord(hi[0], 0),
            g.coord(lo[1], 1),
            g.coord(hi[1], 1),
        );
        if (x1 - x0 + 1) * (y1 - y0 + 1) >= self.segs.len() {
            return self.segs.iter().any(|s| segment_meets_rect(s[0], s[1], lo, hi));
        }
        (y0..=y1).any(|cy| {
            (x0..=x1).any(|cx| {
                g.cell(cy * g.dims[0] + cx).iter().any(|&e| {
                    let s = self.segs[e as usize];
                    segment_meets_rect(s[0], s[1], lo, hi)
                })
            })
        })
    }

    /// [`point_in_polygon`]: the edges that cross the ray from `p` towards
    /// +x lie in the cells of `p`'s row from one column left of `p` on.
    fn contains(&self, p: [f64; 2]) -> bool {
        let g = &self.grid;
        let row = g.coord(p[1], 1);
        let mut cand: Vec<u32> = Vec::new();
        for cx in g.coord(p[0], 0).saturating_sub(1)..g.dims[0] {
            cand.extend_from_slice(g.cell(row * g.dims[0] + cx));
            if cand.len() > 2 * self.segs.len() {
                cand = (0..self.segs.len() as u32).collect();
                break;
            }
        }
        cand.sort_unstable();
        cand.dedup();
        let mut inside = false;
        for e in cand {
            let [a, b] = self.segs[e as usize];
            if crosses_ray(a, b, p) {
                inside = !inside;
            }
        }
        inside
    }

    /// The edges (ids, sorted, unique) that may be nearest to `q`: all that
    /// lie within `cutoff(best)` of it, `best` the least distance found so
    /// far. Cells are searched in square rings around `q`'s cell; an edge in
    /// no searched cell lies at least `k` cells from `q` after ring `k`.
    fn near(&self, q: [f64; 2], cutoff: impl Fn(f64) -> f64) -> Vec<u32> {
        let g = &self.grid;
        let (qx, qy) = (g.coord(q[0], 0) as i64, g.coord(q[1], 1) as i64);
        let (w, h) = (g.dims[0] as i64, g.dims[1] as i64);
        let kmax = qx.max(w - 1 - qx).max(qy).max(h - 1 - qy);
        let mut cand: Vec<u32> = Vec::new();
        let mut best = f64::INFINITY;
        let take = |cx: i64, cy: i64, cand: &mut Vec<u32>, best: &mut f64| {
            if (0..w).contains(&cx) && (0..h).contains(&cy) {
                for &e in g.cell((cy * w + cx) as usize) {
                    let [a, b] = self.segs[e as usize];
                    let c = closest_on_segment(a, b, q);
                    let d = ((c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2)).sqrt();
                    if d < *best {
                        *best = d;
                    }
                    cand.push(e);
                }
            }
        };
        for k in 0..=kmax {
            for cy in qy - k..=qy + k {
                if cy == qy - k || cy == qy + k {
                    for cx in qx - k..=qx + k {
                        take(cx, cy, &mut cand, &mut best);
                    }
                } else {
                    take(qx - k, cy, &mut cand, &mut best);
                    if k > 0 {
                        take(qx + k, cy, &mut cand, &mut best);
                    }
                }
            }
            // One cell of slack for rounding.
            if k >= 1 && (k - 1) as f64 * g.cell > cutoff(best) {
                break;
            }
        }
        cand.sort_unstable();
        cand.dedup();
        cand
    }
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
}

/// Whether closed segments `ab` and `cd` share a point. Segments whose
/// bounding boxes are apart never do (the sign tests alone could say so of
/// nearly collinear ones, by rounding).
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    #[cfg(test)]
    tests::SEGMENT_TESTS.with(|n| n.set(n.get() + 1));
    if (0..2).any(|k| a[k].max(b[k]) < c[k].min(d[k]) || c[k].max(d[k]) < a[k].min(b[k])) {
        return false;
    }
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && on_segment(c, d, a))
        || (d2 == 0.0 && on_segment(c, d, b))
        || (d3 == 0.0 && on_segment(a, b, c))
        || (d4 == 0.0 && on_segment(a, b, d))
}

/// Whether two edges sharing a corner run back along each other.
fn collinear_overlap(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    if cross(a, b, c) != 0.0 || cross(a, b, d) != 0.0 {
        return false;
    }
    let dot = |u: [f64; 2], v: [f64; 2]| u[0] * v[0] + u[1] * v[1];
    let ab = [b[0] - a[0], b[1] - a[1]];
    let cd = [d[0] - c[0], d[1] - c[1]];
    dot(ab, cd) < 0.0
}

/// Even-odd point-in-polygon over all rings.
fn point_in_polygon(poly: &Polygon, p: [f64; 2]) -> bool {
    let mut inside = false;
    for ring in poly {
        for k in 0..ring.len() - 1 {
            if crosses_ray(ring[k], ring[k + 1], p) {
                inside = !inside;
            }
        }
    }
    inside
}

/// Whether the edge `ab` crosses the ray from `p` towards +x (half-open in
/// y, so a vertex on the ray counts once).
fn crosses_ray(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
}

/// Whether the closed segment `ab` meets the closed rectangle `lo..hi`
/// (Liang-Barsky clipping).
fn segment_meets_rect(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    #[cfg(test)]
    tests::RECT_TESTS.with(|n| n.set(n.get() + 1));
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        if d == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
        } else {
            let (mut u, mut v) = ((lo[k] - a[k]) / d, (hi[k] - a[k]) / d);
            if u > v {
                std::mem::swap(&mut u, &mut v);
            }
            t0 = t0.max(u);
            t1 = t1.min(v);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Closest point to `p` on segment `ab`.
fn closest_on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> [f64; 2] {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * ab[0], a[1] + t * ab[1]]
}

/// One prism: a polygon between two heights.
#[derive(Clone, Debug)]
struct Prism {
    poly: Polygon,
    lo: [f64; 2],
    hi: [f64; 2],
    z0: f64,
    z1: f64,
    /// The edges in a grid, for polygons of more than [`POLY_INDEX_MIN`].
    index: Option<Box<PolyIndex>>,
}

impl Prism {
    fn new(poly: Polygon, lo: [f64; 2], hi: [f64; 2], z0: f64, z1: f64) -> Prism {
        let edges: usize = poly.iter().map(|r| r.len().saturating_sub(1)).sum();
        let index = (edges > POLY_INDEX_MIN).then(|| Box::new(PolyIndex::new(&poly)));
        Prism {
            poly,
            lo,
            hi,
            z0,
            z1,
            index,
        }
    }

    /// Whether an edge meets the closed rectangle `lo..hi`.
    fn meets_rect(&self, lo: [f64; 2], hi: [f64; 2]) -> bool {
        match &self.index {
            Some(ix) => ix.meets_rect(lo, hi),
            None => self
                .poly
                .iter()
                .any(|ring| ring.windows(2).any(|w| segment_meets_rect(w[0], w[1], lo, hi))),
        }
    }

    fn contains(&self, p: [f64; 2]) -> bool {
        match &self.index {
            Some(ix) => ix.contains(p),
            None => point_in_polygon(&self.poly, p),
        }
    }

    fn classify(&self, b: &Aabb) -> Class {
        if b.max[2] <= self.z0 || b.min[2] >= self.z1 {
            return Class::Outside;
        }
        let (lo, hi) = ([b.min[0], b.min[1]], [b.max[0], b.max[1]]);
        if (0..2).any(|k| hi[k] <= self.lo[k] || lo[k] >= self.hi[k]) {
            return Class::Outside;
        }
        if self.meets_rect(lo, hi) {
            return Class::Boundary;
        }
        // No edge meets the closed rectangle: it lies wholly inside or outside.
        let c = [(lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5];
        if !self.contains(c) {
            Class::Outside
        } else if b.min[2] > self.z0 && b.max[2] < self.z1 {
            Class::Inside
        } else {
            Class::Boundary
        }
    }

    /// Distance from `p` to this prism's nearest wall or roof, and that
    /// surface's outward normal. The nearest wall is the first of least
    /// distance in ring order; an indexed polygon looks only at the edges
    /// that can be nearer than the roof or the nearest edge found.
    fn nearest_surface(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let q = [p[0], p[1]];
        let inside = self.contains(q);
        let roof = (self.z1 - p[2]).abs();
        let mut best = (f64::INFINITY, [0.0, 0.0, 1.0]);
        let mut wall = |a: [f64; 2], b: [f64; 2]| {
            let c = closest_on_segment(a, b, q);
            let d = ((c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2)).sqrt();
            if d < best.0 {
                let n = if d > 1e-12 {
                    let s = if inside { 1.0 } else { -1.0 };
                    [s * (c[0] - q[0]) / d, s * (c[1] - q[1]) / d, 0.0]
                } else {
                    let e = [b[0] - a[0], b[1] - a[1]];
                    let probe = [q[0] + e[1] * 1e-6, q[1] - e[0] * 1e-6];
                    let s = if self.contains(probe) { -1.0 } else { 1.0 };
                    [s * e[1], -s * e[0], 0.0]
                };
                best = (d, n);
            }
        };
        match &self.index {
            Some(ix) => {
                let roof_cut = if inside { roof } else { f64::INFINITY };
                for e in ix.near(q, |d| d.min(roof_cut)) {
                    let [a, b] = ix.segs[e as usize];
                    wall(a, b);
                }
            }
            None => {
                for ring in &self.poly {
                    for w in ring.windows(2) {
                        wall(w[0], w[1]);
                    }
                }
            }
        }
        if roof < best.0 && inside {
            best = (roof, [0.0, 0.0, 1.0]);
        }
        best
    }
}

/// Buildings as prisms, with a uniform 2D grid of prism indices.
#[derive(Clone, Debug)]
struct Buildings {
    prisms: Vec<Prism>,
    origin: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    cells: Vec<Vec<u32>>,
}

/// Boxes covering more grid cells than this scan every prism instead.
const MAX_GRID_CELLS: usize = 64;
/// Cells per side of the footprint grid, at most.
const MAX_GRID_SIDE: usize = 1024;

impl Buildings {
    fn new(prisms: Vec<Prism>, cell: f64) -> Buildings {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &prisms {
            for k in 0..2 {
                lo[k] = lo[k].min(p.lo[k]);
                hi[k] = hi[k].max(p.hi[k]);
            }
        }
        if prisms.is_empty() {
            lo = [0.0; 2];
            hi = [1.0; 2];
        }
        // At most MAX_GRID_SIDE cells a side: the footprints' span, not the
        // heightmap, sizes the grid, and one footprint reaching 1e7 would
        // otherwise ask for 10^12 cells.
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let cell = cell.max(span / MAX_GRID_SIDE as f64);
        let dims = [0, 1].map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).clamp(1, MAX_GRID_SIDE));
        let mut cells = vec![Vec::new(); dims[0] * dims[1]];
        for (i, p) in prisms.iter().enumerate() {
            let (c0, c1) = Self::range(lo, cell, dims, p.lo, p.hi);
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    cells[y * dims[0] + x].push(i as u32);
                }
            }
        }
        Buildings {
            prisms,
            origin: lo,
            cell,
            dims,
            cells,
        }
    }

    fn range(origin: [f64; 2], cell: f64, dims: [usize; 2], lo: [f64; 2], hi: [f64; 2]) -> ([usize; 2], [usize; 2]) {
        let f = |v: f64, k: usize| (((v - origin[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1);
        ([f(lo[0], 0), f(lo[1], 1)], [f(hi[0], 0), f(hi[1], 1)])
    }

    /// Indices of the prisms that may meet the box (sorted, unique).
    fn candidates(&self, b: &Aabb) -> Vec<u32> {
        let (c0, c1) = Self::range(
            self.origin,
            self.cell,
            self.dims,
            [b.min[0], b.min[1]],
            [b.max[0], b.max[1]],
        );
        let n = (c1[0] - c0[0] + 1) * (c1[1] - c0[1] + 1);
        if n > MAX_GRID_CELLS {
            return (0..self.prisms.len() as u32).collect();
        }
        let mut out = Vec::new();
        for y in c0[1]..=c1[1] {
            for x in c0[0]..=c1[0] {
                out.extend_from_slice(&self.cells[y * self.dims[0] + x]);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    fn classify(&self, b: &Aabb) -> Class {
        let mut all_out = true;
        for i in self.candidates(b) {
            match self.prisms[i as usize].classify(b) {
                Class::Inside => return Class::Inside,
                Class::Boundary => all_out = false,
                Class::Outside => {}
            }
        }
        if all_out { Class::Outside } else { Class::Boundary }
    }

    /// The nearest building surface to the box centre among the prisms
    /// that meet the box.
    fn surface(&self, b: &Aabb) -> Option<(f64, [f64; 3])> {
        let p = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
        self.candidates(b)
            .into_iter()
            .filter(|&i| self.prisms[i as usize].classify(b) == Class::Boundary)
            .map(|i| self.prisms[i as usize].nearest_surface(p))
            .min_by(|x, y| x.0.total_cmp(&y.0))
    }
}

/// Colour of building walls (roofs take the texture's colour).
pub const WALL_COLOUR: [u8; 3] = [226, 216, 196];

/// Terrain plus buildings; see the module docs.
///
/// Invariant: the terrain isosurface is built from `spec` and the heightmap;
/// each building prism's base lies below the terrain under it.
#[derive(Clone, Debug)]
pub struct City {
    spec: TerrainSpec,
    terrain: Isosurface,
    texture: Texture,
    buildings: Buildings,
    terrain_depth: u8,
    building_depth: u8,
}

impl City {
    /// A city from its parts. `depths` are the terrain's and the buildings'
    /// depth limits. O(heightmap + footprint vertices).
    ///
    /// # Errors
    /// `ErrorKind::Options` for an empty extent or height range.
    pub fn new(
        spec: &TerrainSpec,
        heightmap: &Heightmap,
        texture: Texture,
        footprints: &[Footprint],
        depths: (u8, u8),
    ) -> Result<City, Error> {
        const NAME: &str = "<city>";
        spec.check(NAME)?;
        let (w, h) = heightmap.size();
        let [x0, y0, x1, y1] = spec.extent;
        let (dx, dy) = ((x1 - x0) / w as f64, (y1 - y0) / h as f64);
        let (mut hmin, mut hmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in &heightmap.heights {
            hmin = hmin.min(v as f64);
            hmax = hmax.max(v as f64);
        }
        // The slab's base lies a little below the lowest sample, the grid's
        // top a little above the highest.
        let relief = (hmax - hmin).max(1.0);
        let base = hmin - 0.05 * relief;
        let top = hmax + 0.05 * relief;
        let mut values = Vec::with_capacity(2 * w * h);
        for z in [base, top] {
            for j in 0..h {
                // Grid y runs north, heightmap rows south.
                let row = h - 1 - j;
                for i in 0..w {
                    values.push((heightmap.at(i, row) as f64 - z) as f32);
                }
            }
        }
        let origin = [x0 + dx * 0.5, y0 + dy * 0.5, base];
        let grid = Grid::new([w, h, 2], origin, [dx, dy, top - base], values, NAME)?;
        let terrain = Isosurface::new(&grid, &IsoOptions::above(0.0), NAME)?;
        check_footprints(spec, footprints, NAME)?;
        let mut prisms = Vec::new();
        for f in footprints {
            for poly in &f.polygons {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for p in &poly[0] {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                // Terrain range under the footprint's box: scan its samples
                // (and one more on each side, which bilinear terrain uses).
                // By sample index, clamped to the heightmap: world steps of
                // one cell stop advancing at large coordinates (x + dx == x)
                // and a footprint far beyond the terrain would scan forever.
                let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
                let col = |x: f64| (((x - x0) / dx).floor().max(0.0) as usize).min(w - 1);
                let row = |y: f64| (((y1 - y) / dy).floor().max(0.0) as usize).min(h - 1);
                let (i0, i1) = (col(lo[0] - dx), col(hi[0] + dx));
                let (j0, j1) = (row(hi[1] + dy), row(lo[1] - dy));
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        let v = heightmap.at(i, j) as f64;
                        zmin = zmin.min(v);
                        zmax = zmax.max(v);
                    }
                }
                prisms.push(Prism::new(poly.clone(), lo, hi, zmin - 1.0, zmax + f.height));
            }
        }
        let cell = 16.0 * dx.max(dy);
        Ok(City {
            spec: *spec,
            terrain,
            texture,
            buildings: Buildings::new(prisms, cell),
            terrain_depth: depths.0,
            building_depth: depths.1,
        })
    }

    /// Number of building prisms (one per polygon of each footprint).
    pub fn n_prisms(&self) -> usize {
        self.buildings.prisms.len()
    }

    /// The texture colour at world `(x, y)`.
    fn colour_at(&self, x: f64, y: f64) -> [u8; 3] {
        let [x0, y0, x1, y1] = self.spec.extent;
        self.texture.sample((x - x0) / (x1 - x0), (y - y0) / (y1 - y0))
    }
}

/// Every footprint must overlap the terrain's extent: one wholly outside
/// it (a coordinate in another unit or projection, a typo of a few digits)
/// would stretch the scene box until the city is a speck. Errors name the
/// feature.
fn check_footprints(spec: &TerrainSpec, footprints: &[Footprint], source_name: &str) -> Result<(), Error> {
    let [x0, y0, x1, y1] = spec.extent;
    for (index, f) in footprints.iter().enumerate() {
        for poly in &f.polygons {
            let outer = &poly[0];
            let (lo, hi) = outer
                .iter()
                .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
                    ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
                });
            if hi[0] < x0 || lo[0] > x1 || hi[1] < y0 || lo[1] > y1 {
                return Err(Error::new(
                    source_name,
                    ErrorKind::Feature {
                        index,
                        reason: format!(
                            "footprint {lo:?}..{hi:?} lies outside the terrain extent {:?}",
                            spec.extent
                        ),
                    },
                ));
            }
        }
    }
    Ok(())
}

/// Read the fixture layout: `terrain.json`, `heightmap.png`, `texture.png`
/// and `buildings.geojson` in `dir`.
///
/// # Errors
/// Those of [`TerrainSpec::read_json`], [`read_heightmap`],
/// [`read_texture`], [`read_buildings`] and [`City::new`].
pub fn read_city(dir: impl AsRef<Path>, depths: (u8, u8)) -> Result<City, Error> {
    let dir = dir.as_ref();
    let spec = TerrainSpec::read_json(dir.join("terrain.json"))?;
    let hm = read_heightmap(dir.join("heightmap.png"), &spec)?;
    let tex = read_texture(dir.join("texture.png"))?;
    let geojson = dir.join("buildings.geojson");
    let fp = read_buildings(&geojson)?;
    check_footprints(&spec, &fp, &geojson.display().to_string())?;
    City::new(&spec, &hm, tex, &fp, depths)
}

impl Solid for City {
    fn bounds(&self) -> Aabb {
        let mut b = self.terrain.bounds();
        for p in &self.buildings.prisms {
            b.max[2] = b.max[2].max(p.z1);
        }
        b
    }

    fn classify(&self, b: &Aabb) -> Class {
        let t = self.terrain.classify(b);
        if t == Class::Inside {
            return Class::Inside;
        }
        match (t, self.buildings.classify(b)) {
            (_, Class::Inside) => Class::Inside,
            (Class::Outside, Class::Outside) => Class::Outside,
            _ => Class::Boundary,
        }
    }

    /// A wall's normal and colour, or a roof's normal with the texture's
    /// colour, where a building's surface passes through the box and is
    /// nearer than the terrain; the terrain's normal and texture colour
    /// otherwise.
    fn surface(&self, b: &Aabb) -> Surface {
        let c = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
        if let Some((d, n)) = self.buildings.surface(b) {
            let terrain_boundary = self.terrain.classify(b) == Class::Boundary;
            let terrain_near = terrain_boundary && d > (b.max[2] - b.min[2]);
            if !terrain_near {
                let colour = if n[2] > 0.5 {
                    self.colour_at(c[0], c[1])
                } else {
                    WALL_COLOUR
                };
                return Surface {
                    normal: octree_core::solid::normalise(n),
                    colour,
                };
            }
        }
        Surface {
            normal: self.terrain.surface(b).normal,
            colour: self.colour_at(c[0], c[1]),
        }
    }

    fn depth_limit(&self, b: &Aabb) -> Option<u8> {
        if self.buildings.classify(b) == Class::Boundary {
            Some(self.building_depth)
        } else {
            Some(self.terrain_depth)
        }
    }
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use super::*;

    thread_local! {
        /// Calls of `segments_meet` on this thread.
        pub(super) static SEGMENT_TESTS: Cell<u64> = const { Cell::new(0) };
        /// Calls of `segment_meets_rect` on this thread.
        pub(super) static RECT_TESTS: Cell<u64> = const { Cell::new(0) };
    }

    /// A seeded xorshift generator of uniform `[0, 1)`.
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A closed ring through `pts` without repeated consecutive positions.
    fn closed(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
        pts.push(pts[0]);
        pts.dedup();
        pts
    }

    /// A star-shaped ring of `n` corners around `c`: radius `r(t)` at angle `t`.
    fn star(n: usize, c: [f64; 2], mut r: impl FnMut(usize, f64) -> f64) -> Vec<[f64; 2]> {
        closed(
            (0..n)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / n as f64;
                    let r = r(k, t);
                    [c[0] + r * t.cos(), c[1] + r * t.sin()]
                })
                .collect(),
        )
    }

    #[test]
    fn indexed_ring_check_matches_all_pairs() {
        let mut r = rng(0x5eed_0014);
        let (mut simple, mut crossed) = (0, 0);
        for trial in 0..3000 {
            let n = 3 + (r() * 150.0) as usize;
            let pts = match trial % 4 {
                // Corners on a small integer lattice: touching, collinear and
                // overlapping edges, mostly self-intersecting.
                0 => {
                    let k = 2.0 + (r() * 10.0).floor();
                    closed((0..n).map(|_| [(r() * k).floor(), (r() * k).floor()]).collect())
                }
                // Star-shaped, simple; radii on a lattice of quarter units.
                1 => star(n, [0.5, -3.0], |_, _| 1.0 + (r() * 16.0).floor() * 0.25),
                // Star-shaped, then one corner moved anywhere.
                2 => {
                    let mut p = star(n, [0.0, 0.0], |_, _| 1.0 + r());
                    let m = (r() * (p.len() - 1) as f64) as usize;
                    p[m] = [r() * 4.0 - 2.0, r() * 4.0 - 2.0];
                    if m == 0 {
                        let last = p.len() - 1;
                        p[last] = p[0];
                    }
                    p.dedup();
                    p
                }
                // Integer-rounded stars of large coordinates: corners on
                // edges, edges along edges.
                _ => star(n, [1e6, 2e6], |_, _| (3.0 + r() * 5.0).round())
                    .into_iter()
                    .map(|p| [p[0].round(), p[1].round()])
                    .collect::<Vec<_>>(),
            };
            let mut pts = pts;
            pts.dedup();
            if pts.len() < 4 || pts[0] != pts[pts.len() - 1] {
                continue;
            }
            let all = first_bad_pair_all(&pts);
            assert_eq!(first_bad_pair_indexed(&pts), all, "trial {trial}: {pts:?}");
            if all.is_some() {
                crossed += 1;
            } else {
                simple += 1;
            }
        }
        assert!(
            simple > 500 && crossed > 500,
            "{simple} simple, {crossed} self-intersecting"
        );
    }

    #[test]
    fn long_rings_are_checked_in_linear_work() {
        // 60,000 corners: a star of long spikes and a wavy circle.
        let n = 60_000;
        let spikes = star(n, [300.0, 300.0], |k, _| if k % 2 == 0 { 100.0 } else { 60.0 });
        let wavy = star(n, [300.0, 300.0], |_, t| 150.0 + 20.0 * (7.0 * t).sin());
        for ring in [&spikes, &wavy] {
            SEGMENT_TESTS.with(|c| c.set(0));
            assert_eq!(check_ring(ring), Ok(()));
            let tests = SEGMENT_TESTS.with(Cell::get);
            // All pairs would be n^2 / 2 = 1.8e9. The spikes (40 units long,
            // cells of about 1.8, coarsened so that long edges list in
            // bounded memory) take about 310 a corner, the circle fewer.
            assert!(tests < 500 * n as u64, "{tests} segment tests");
        }
        // Swap two corners: edges k - 1 and k + 1 cross (a bow tie).
        let mut bent = wavy.clone();
        bent.swap(30_000, 30_001);
        let e = check_ring(&bent).unwrap_err();
        assert_eq!(
            e,
            "intersects itself: edges 29999 and 30001 meet (self-intersecting polygon)"
        );
    }

    /// A zigzag of `n` long edges across `[0, w]`, closed down the left.
    fn zigzag(n: usize, w: f64) -> Vec<[f64; 2]> {
        let mut pts: Vec<[f64; 2]> = (0..n).map(|k| [if k % 2 == 0 { 0.0 } else { w }, k as f64]).collect();
        pts.extend([[-1.0, (n - 1) as f64], [-1.0, 0.0]]);
        closed(pts)
    }

    #[test]
    fn rings_of_long_edges_are_listed_in_bounded_memory() {
        let mut bent = zigzag(3000, 500.0);
        assert_eq!(first_bad_pair_indexed(&bent), None);
        bent[1500][0] = -2.0;
        let all = first_bad_pair_all(&bent);
        assert!(all.is_some());
        assert_eq!(first_bad_pair_indexed(&bent), all);
        for ring in [zigzag(60_000, 1e4), star(60_000, [0.0, 0.0], |k, _| [1.0, 1e3][k % 2])] {
            let segs: Vec<[[f64; 2]; 2]> = ring.windows(2).map(|w| [w[0], w[1]]).collect();
            let grid = EdgeGrid::new(&segs);
            assert!(grid.items.len() < 100 * segs.len(), "{} listings", grid.items.len());
        }
    }

    /// A prism of `poly` with and without its edge index.
    fn prism_pair(poly: Polygon) -> (Prism, Prism) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &poly[0] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let indexed = Prism::new(poly, lo, hi, 0.0, 4.0);
        assert!(indexed.index.is_some());
        let mut plain = indexed.clone();
        plain.index = None;
        (indexed, plain)
    }

    #[test]
    fn indexed_polygon_answers_like_the_scan() {
        let mut r = rng(0x0c7a_0014);
        // A wavy disc with a star-shaped hole, and a rectilinear comb on a
        // unit lattice (queries land on corners and edges, and many edges
        // are equally near).
        let mut hole = star(300, [0.3, 0.0], |_, _| 1.0 + 0.5 * r());
        hole.reverse();
        let disc = vec![star(700, [0.0, 0.0], |_, t| 3.0 + 0.3 * (9.0 * t).sin()), hole];
        let mut comb = vec![[0.0, 0.0], [40.0, 0.0]];
        for k in (0..20).rev() {
            let x = 2.0 * k as f64;
            comb.extend([[x + 2.0, 5.0], [x + 1.0, 5.0], [x + 1.0, 1.0], [x, 1.0]]);
        }
        let comb = vec![closed(comb)];
        for (poly, span) in [(disc, 4.0), (comb, 42.0)] {
            let (indexed, plain) = prism_pair(poly);
            let lattice = span > 10.0;
            let at = |r: &mut dyn FnMut() -> f64, scale: f64| {
                let v = [r() * span * 1.1 - 0.05 * span, r() * span * 1.1 - 0.05 * span];
                if lattice {
                    v.map(|x| (x * scale).round() / scale)
                } else {
                    v
                }
            };
            for _ in 0..4000 {
                let p = at(&mut r, 2.0);
                let z = r() * 5.0 - 0.5;
                assert_eq!(indexed.contains(p), plain.contains(p), "{p:?}");
                let (d0, n0) = indexed.nearest_surface([p[0], p[1], z]);
                let (d1, n1) = plain.nearest_surface([p[0], p[1], z]);
                assert!(
                    d0.to_bits() == d1.to_bits() && n0 == n1,
                    "{p:?} {z}: {d0} {n0:?} / {d1} {n1:?}"
                );
                let size = span * (-(r() * 12.0)).exp2();
                let q = at(&mut r, 1.0);
                let b = Aabb::new([q[0], q[1], z], [q[0] + size, q[1] + size, z + size]);
                assert_eq!(indexed.classify(&b), plain.classify(&b), "{b:?}");
            }
        }
    }

    /// A solid that counts its classifications.
    struct Counted<'a>(&'a City, std::sync::atomic::AtomicU64);

    impl Solid for Counted<'_> {
        fn bounds(&self) -> Aabb {
            self.0.bounds()
        }
        fn classify(&self, b: &Aabb) -> Class {
            self.1.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            self.0.classify(b)
        }
        fn surface(&self, b: &Aabb) -> Surface {
            self.0.surface(b)
        }
        fn depth_limit(&self, b: &Aabb) -> Option<u8> {
            self.0.depth_limit(b)
        }
    }

    /// A flat 12 x 10 heightmap at height 1 over the extent 12 x 10.
    fn flat_terrain() -> (Heightmap, TerrainSpec) {
        let (w, h) = (12, 10);
        let hm = Heightmap::new(w, h, vec![1.0; w * h], "<t>").unwrap();
        let spec = TerrainSpec {
            extent: [0.0, 0.0, 12.0, 10.0],
            height_range: (0.0, 10.0),
        };
        (hm, spec)
    }

    #[test]
    fn long_footprint_builds_with_local_work() {
        let (hm, spec) = flat_terrain();
        let ring = star(60_000, [6.0, 5.0], |_, t| 4.0 + 0.4 * (7.0 * t).sin());
        let fp = vec![Footprint {
            polygons: vec![vec![ring]],
            height: 3.0,
        }];
        let city = City::new(&spec, &hm, Texture::uniform([1, 2, 3]), &fp, (5, 7)).unwrap();
        let counted = Counted(&city, Default::default());
        let opts = octree_core::BuildOptions {
            depth: 7,
            threads: 1,
            ..Default::default()
        };
        RECT_TESTS.with(|c| c.set(0));
        let tree = octree_core::build(&counted, &opts, &|_| {}).unwrap();
        let (rect, calls) = (RECT_TESTS.with(Cell::get), counted.1.into_inner());
        assert!(tree.kind_counts().boundary_voxel > 1000, "{:?}", tree.kind_counts());
        // The scan over all edges: up to 60,000 a classification.
        assert!(rect < 500 * calls, "{rect} rectangle tests in {calls} classifications");
    }

    fn square(x0: f64, y0: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s], [x0, y0]]
    }

    fn geojson(rings: &str, height: &str) -> String {
        format!(
            r#"{{"type":"FeatureCollection","features":[{{"type":"Feature","properties":{{"height":{height}}},"geometry":{{"type":"Polygon","coordinates":{rings}}}}}]}}"#
        )
    }

    #[test]
    fn geojson_errors_name_file_and_feature() {
        let ok = parse_buildings(&geojson("[[[0,0],[4,0],[4,4],[0,4],[0,0]]]", "10"), "b.geojson").unwrap();
        assert_eq!(ok[0].height, 10.0);
        let e = parse_buildings(&geojson("[[[0,0],[4,0],[4,4],[0,4]]]", "10"), "b.geojson").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Feature { index: 0, .. }));
        assert!(
            e.to_string().starts_with("b.geojson: feature 0: ring 0 is not closed"),
            "{e}"
        );
        // A bow tie crosses itself.
        let e = parse_buildings(&geojson("[[[0,0],[4,4],[4,0],[0,4],[0,0]]]", "10"), "b.geojson").unwrap_err();
        assert!(e.to_string().contains("intersects itself"), "{e}");
        let e = parse_buildings(&geojson("[[[0,0],[4,0],[4,4],[0,4],[0,0]]]", "\"tall\""), "b.geojson").unwrap_err();
        assert!(e.to_string().contains("height"), "{e}");
        let e = parse_buildings(r#"{"type":"Feature"}"#, "b.geojson").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Format(_)));
        let line = r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"height":3},"geometry":{"type":"LineString","coordinates":[[0,0],[1,1]]}}]}"#;
        let e = parse_buildings(line, "b.geojson").unwrap_err();
        assert!(e.to_string().contains("LineString"), "{e}");
    }

    #[test]
    fn heightmap_of_wrong_bit_depth_is_rejected() {
        let dir = std::env::temp_dir().join(format!("octree-sources-city-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("eight.png");
        image::GrayImage::from_pixel(4, 4, image::Luma([7])).save(&p).unwrap();
        let spec = TerrainSpec {
            extent: [0.0, 0.0, 4.0, 4.0],
            height_range: (0.0, 10.0),
        };
        let e = read_heightmap(&p, &spec).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Unsupported(_)));
        let msg = e.to_string();
        assert!(
            msg.contains("eight.png") && msg.contains("16-bit grayscale") && msg.contains("8-bit grayscale"),
            "{msg}"
        );
        let p16 = dir.join("sixteen.png");
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(4, 4, image::Luma([65535]))
            .save(&p16)
            .unwrap();
        let hm = read_heightmap(&p16, &spec).unwrap();
        assert_eq!(hm.at(3, 3), 10.0);
        std::fs::write(dir.join("junk.png"), b"not a png").unwrap();
        let e = read_heightmap(dir.join("junk.png"), &spec).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Format(_)), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A small hilly terrain with two buildings (one with a courtyard).
    fn small_city() -> (City, Vec<Footprint>) {
        let (w, h) = (12, 10);
        let heights: Vec<f32> = (0..w * h)
            .map(|k| {
                let (i, j) = ((k % w) as f64, (k / w) as f64);
                (2.0 + (i * 0.7).sin() + 0.3 * j) as f32
            })
            .collect();
        let hm = Heightmap::new(w, h, heights, "<t>").unwrap();
        let spec = TerrainSpec {
            extent: [0.0, 0.0, 12.0, 10.0],
            height_range: (0.0, 10.0),
        };
        let mut court = vec![square(6.0, 2.0, 5.0)];
        let mut hole = square(7.5, 3.5, 2.0);
        hole.reverse();
        court.push(hole);
        let fp = vec![
            Footprint {
                polygons: vec![vec![square(1.0, 1.0, 3.0)]],
                height: 4.0,
            },
            Footprint {
                polygons: vec![court],
                height: 2.5,
            },
        ];
        let city = City::new(&spec, &hm, Texture::uniform([1, 2, 3]), &fp, (4, 5)).unwrap();
        (city, fp)
    }

    #[test]
    fn hang_huge_footprint_coordinates_finish_at_once() {
        let (hm, spec) = flat_terrain();
        let t0 = std::time::Instant::now();
        // Over the terrain but reaching +-1e7 (and 1e17, where x + 1 == x):
        // the terrain scan is by sample index, clamped to the heightmap.
        for r in [1e7, 1e17] {
            let ring = vec![[-r, -r], [r, -r], [r, r], [-r, r], [-r, -r]];
            let fp = vec![Footprint {
                polygons: vec![vec![ring]],
                height: 3.0,
            }];
            let city = City::new(&spec, &hm, Texture::uniform([1, 2, 3]), &fp, (4, 5)).unwrap();
            assert_eq!(city.n_prisms(), 1);
        }
        // Wholly outside the extent, at 1e6: an error naming the feature.
        let far = vec![
            Footprint {
                polygons: vec![vec![square(1.0, 1.0, 3.0)]],
                height: 4.0,
            },
            Footprint {
                polygons: vec![vec![square(1e6, 1e6, 3.0)]],
                height: 4.0,
            },
        ];
        let e = City::new(&spec, &hm, Texture::uniform([1, 2, 3]), &far, (4, 5)).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Feature { index: 1, .. }), "{e}");
        assert!(e.to_string().contains("outside the terrain extent"), "{e}");
        // The old scan never finished; a generous bound keeps a loaded CI
        // machine from failing it (it took 1.29 s on this loaded 2-core VM).
        assert!(t0.elapsed().as_secs_f64() < 30.0, "{:?}", t0.elapsed());
    }

    #[test]
    fn city_classify_is_conservative() {
        let (city, _) = small_city();
        let inside = |p: [f64; 3]| {
            let terrain = city.terrain.contains(p);
            let building = city.buildings.prisms.iter().any(|pr| {
                p[2] > pr.z0 && p[2] < pr.z1 && point_in_polygon(&pr.poly, [p[0], p[1]]) && {
                    // Strictly inside: not on an edge.
                    pr.poly.iter().all(|r| {
                        (0..r.len() - 1).all(|k| {
                            let c = closest_on_segment(r[k], r[k + 1], [p[0], p[1]]);
                            (c[0] - p[0]).abs() + (c[1] - p[1]).abs() > 0.0
                        })
                    })
                }
            });
            terrain || building
        };
        let counts = crate::testing::check_conservative(&city, inside, 5, 3);
        assert!(counts[0] > 0, "{counts:?}");
    }

    #[test]
    fn depth_limits_differ_for_terrain_and_buildings() {
        let (city, _) = small_city();
        let wall = Aabb::new([0.9, 2.0, 3.0], [1.1, 2.2, 3.2]);
        assert_eq!(city.depth_limit(&wall), Some(5));
        let meadow = Aabb::new([5.0, 8.0, 0.0], [5.2, 8.2, 10.0]);
        assert_eq!(city.depth_limit(&meadow), Some(4));
        let s = city.surface(&wall);
        assert!(s.normal[0] < -0.9, "the west wall faces west: {:?}", s.normal);
    }
}
