//! Isosurfaces of scalar fields on regular 3D grids.
//!
//! A [`Grid`] holds `f32` samples at `origin + i * spacing`, x fastest, with
//! an optional validity mask (land, missing data). An [`Isosurface`] is the
//! solid `{x : f(x) > iso}` (or `< iso`, see [`Side`]) of the trilinear
//! interpolant `f`, intersected with the grid's extent and an optional clip
//! box, and, where there is a mask, with `{x : m(x) > 1/2}` for the
//! trilinearly interpolated mask `m` (1 valid, 0 masked). So a coast or the
//! edge of missing data lies halfway between a valid and a masked sample, and
//! masked samples count as outside.
//!
//! Classification is exact in the sense that matters: trilinear
//! interpolation inside a grid cell stays between the smallest and largest of
//! the cell's eight corner samples, so the min/max over the cells that a box
//! touches bounds the interpolant over the box. A [`MinMaxPyramid`] answers
//! that min/max for any box with at most eight look-ups.
//!
//! Normals are the normalised negated gradient of `s * (f - iso)` (`s = +1`
//! for [`Side::Above`], `-1` for [`Side::Below`]), from central differences
//! at the samples, interpolated trilinearly; on a clip or grid face the face
//! normal; on a mask boundary the mask's gradient.
//!
//! Not here: reading files (see `levitus`, `nifti`), colour maps.

use octree_core::{Aabb, Class, Solid, Surface};

use crate::error::{Error, ErrorKind};

/// A regular grid of samples with an optional validity mask.
///
/// Invariants (enforced by the constructors): every dimension is at least 2;
/// `values.len() == nx * ny * nz`; spacing finite and positive; origin
/// finite; every value finite (non-finite input samples become masked); the
/// mask, when present, has one weight in `0..=1` per sample, and masked
/// samples (weight < 1/2) hold a neighbour average of valid samples, so that
/// interpolation and resampling near the mask stay smooth; at least one
/// sample is valid.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    dims: [usize; 3],
    origin: [f64; 3],
    spacing: [f64; 3],
    values: Vec<f32>,
    mask: Option<Vec<f32>>,
}

impl Grid {
    /// A grid of `dims` samples (x fastest). Non-finite samples are masked.
    ///
    /// # Errors
    /// `ErrorKind::Options` (naming `source_name`) for a dimension below 2, a
    /// sample count that does not match, a spacing that is not finite and
    /// positive or a non-finite origin; `ErrorKind::Empty` when no sample is
    /// finite.
    pub fn new(
        dims: [usize; 3],
        origin: [f64; 3],
        spacing: [f64; 3],
        values: Vec<f32>,
        source_name: &str,
    ) -> Result<Grid, Error> {
        let opt = |m: String| Err(Error::new(source_name, ErrorKind::Options(m)));
        if dims.iter().any(|&d| d < 2) {
            return opt(format!("grid dimensions {dims:?}: each must be at least 2"));
        }
        let n = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
        if n != Some(values.len()) {
            return opt(format!(
                "grid dimensions {dims:?} need {n:?} samples, got {}",
                values.len()
            ));
        }
        if !spacing.iter().all(|s| s.is_finite() && *s > 0.0) || !origin.iter().all(|o| o.is_finite()) {
            return opt(format!(
                "grid spacing {spacing:?} or origin {origin:?} is not finite and positive"
            ));
        }
        let grid = Grid {
            dims,
            origin,
            spacing,
            values,
            mask: None,
        };
        if grid.values.iter().all(|v| v.is_finite()) {
            Ok(grid)
        } else {
            let valid = grid.values.iter().map(|v| v.is_finite()).collect();
            grid.with_mask(valid, source_name)
        }
    }

    /// The grid with a validity mask (`true` = valid), combined with any mask
    /// it already has. Masked samples are refilled from their valid
    /// neighbours (a breadth-first average, layer by layer).
    ///
    /// # Errors
    /// `ErrorKind::Options` when the mask length is wrong, `ErrorKind::Empty`
    /// when no sample is valid.
    pub fn with_mask(mut self, valid: Vec<bool>, source_name: &str) -> Result<Grid, Error> {
        if valid.len() != self.values.len() {
            return Err(Error::new(
                source_name,
                ErrorKind::Options(format!(
                    "mask has {} entries for {} samples",
                    valid.len(),
                    self.values.len()
                )),
            ));
        }
        let mut weights: Vec<f32> = valid.iter().map(|&v| if v { 1.0 } else { 0.0 }).collect();
        if let Some(old) = &self.mask {
            for (w, o) in weights.iter_mut().zip(old) {
                *w = w.min(*o);
            }
        }
        let ok: Vec<bool> = weights
            .iter()
            .zip(&self.values)
            .map(|(w, v)| *w >= 0.5 && v.is_finite())
            .collect();
        if !ok.iter().any(|&v| v) {
            return Err(Error::new(source_name, ErrorKind::Empty("no valid sample".into())));
        }
        fill_masked(&mut self.values, &ok, self.dims);
        for (w, &o) in weights.iter_mut().zip(&ok) {
            if !o {
                *w = w.min(0.0);
            }
        }
        self.mask = Some(weights);
        Ok(self)
    }

    /// Samples per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// World position of sample `[0, 0, 0]`.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }

    /// World distance between neighbouring samples, per axis.
    pub fn spacing(&self) -> [f64; 3] {
        self.spacing
    }

    /// The samples, x fastest (masked ones refilled, see the type).
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// Mask weights (1 valid, 0 masked; resampled grids hold values in
    /// between), if the grid has a mask.
    pub fn mask(&self) -> Option<&[f32]> {
        self.mask.as_deref()
    }

    /// Index of sample `[x, y, z]`.
    #[inline]
    pub fn index(&self, s: [usize; 3]) -> usize {
        s[0] + self.dims[0] * (s[1] + self.dims[1] * s[2])
    }

    /// Whether sample `i` is valid (mask weight at least 1/2).
    #[inline]
    pub fn is_valid(&self, i: usize) -> bool {
        self.mask.as_ref().is_none_or(|m| m[i] >= 0.5)
    }

    /// The world box spanned by the samples.
    pub fn extent(&self) -> Aabb {
        Aabb::new(
            self.origin,
            [0, 1, 2].map(|a| self.origin[a] + (self.dims[a] - 1) as f64 * self.spacing[a]),
        )
    }

    /// Smallest and largest valid sample. O(n).
    pub fn range(&self) -> (f32, f32) {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for (i, &v) in self.values.iter().enumerate() {
            if self.is_valid(i) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        (lo, hi)
    }

    /// The grid refined by `factor` per axis with separable Catmull-Rom
    /// interpolation (the original samples are kept; `(n - 1) * f + 1`
    /// samples per axis, the ends extended linearly). The mask weights are resampled the
    /// same way (and clamped to `0..=1`), so coasts come out smooth too.
    /// A factor of 0 counts as 1.
    pub fn resample_catmull_rom(&self, factor: [usize; 3]) -> Grid {
        let factor = factor.map(|f| f.max(1));
        let mut dims = self.dims;
        let mut values = self.values.clone();
        let mut mask = self.mask.clone();
        for axis in 0..3 {
            let (v, d) = refine_axis(&values, dims, axis, factor[axis]);
            if let Some(m) = &mask {
                mask = Some(refine_axis(m, dims, axis, factor[axis]).0);
            }
            values = v;
            dims = d;
        }
        if let Some(m) = &mut mask {
            for w in m.iter_mut() {
                *w = w.clamp(0.0, 1.0);
            }
        }
        Grid {
            dims,
            origin: self.origin,
            spacing: [0, 1, 2].map(|a| self.spacing[a] / factor[a] as f64),
            values,
            mask,
        }
    }
}

/// Catmull-Rom weights for the four samples around parameter `t` in `0..1`.
fn catmull_rom(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// Refine one axis of a grid by `f` with Catmull-Rom.
fn refine_axis(src: &[f32], dims: [usize; 3], axis: usize, f: usize) -> (Vec<f32>, [usize; 3]) {
    if f == 1 {
        return (src.to_vec(), dims);
    }
    let n = dims[axis];
    let mut out_dims = dims;
    out_dims[axis] = (n - 1) * f + 1;
    let stride = [1, dims[0], dims[0] * dims[1]];
    let out_stride = [1, out_dims[0], out_dims[0] * out_dims[1]];
    let mut out = vec![0.0f32; out_dims.iter().product()];
    let weights: Vec<[f64; 4]> = (0..f).map(|k| catmull_rom(k as f64 / f as f64)).collect();
    let other: Vec<usize> = (0..3).filter(|&a| a != axis).collect();
    for j in 0..dims[other[1]] {
        for i in 0..dims[other[0]] {
            let base = i * stride[other[0]] + j * stride[other[1]];
            let out_base = i * out_stride[other[0]] + j * out_stride[other[1]];
            let get = |k: usize| src[base + k * stride[axis]] as f64;
            // Beyond the ends the samples are extended linearly, so ramps
            // stay exact.
            let at = |k: isize| {
                if k < 0 {
                    2.0 * get(0) - get(1)
                } else if k as usize >= n {
                    2.0 * get(n - 1) - get(n - 2)
                } else {
                    get(k as usize)
                }
            };
            for s in 0..out_dims[axis] {
                let (k, r) = (s / f, s % f);
                let v = if r == 0 {
                    at(k as isize)
                } else {
                    let w = &weights[r];
                    let k = k as isize;
                    w[0] * at(k - 1) + w[1] * at(k) + w[2] * at(k + 1) + w[3] * at(k + 2)
                };
                out[out_base + s * out_stride[axis]] = v as f32;
            }
        }
    }
    (out, out_dims)
}

/// Give every sample with `ok == false` the mean of its already-filled
/// 6-neighbours, one breadth-first layer at a time. `ok` must hold a `true`.
fn fill_masked(values: &mut [f32], ok: &[bool], dims: [usize; 3]) {
    let mut filled = ok.to_vec();
    let stride = [1, dims[0], dims[0] * dims[1]];
    let coords = |i: usize| [i % dims[0], (i / dims[0]) % dims[1], i / (dims[0] * dims[1])];
    let mut todo: Vec<usize> = (0..values.len()).filter(|&i| !filled[i]).collect();
    while !todo.is_empty() {
        let mut layer = Vec::new();
        let mut rest = Vec::new();
        for &i in &todo {
            let c = coords(i);
            let mut sum = 0.0f64;
            let mut cnt = 0;
            for a in 0..3 {
                if c[a] > 0 && filled[i - stride[a]] {
                    sum += values[i - stride[a]] as f64;
                    cnt += 1;
                }
                if c[a] + 1 < dims[a] && filled[i + stride[a]] {
                    sum += values[i + stride[a]] as f64;
                    cnt += 1;
                }
            }
            if cnt > 0 {
                layer.push((i, (sum / cnt as f64) as f32));
            } else {
                rest.push(i);
            }
        }
        debug_assert!(!layer.is_empty(), "a valid sample reaches every sample");
        if layer.is_empty() {
            break;
        }
        for (i, v) in layer {
            values[i] = v;
            filled[i] = true;
        }
        todo = rest;
    }
}

/// Per-block minima and maxima of the cells of a grid, at every power-of-two
/// block size.
///
/// Level 0 holds, per grid cell (`dims - 1` per axis), the min and max of its
/// eight corner samples; level `k + 1` holds the min and max over 2x2x2
/// blocks of level `k` (ends padded by repeating nothing: a last odd block
/// simply has fewer children). Memory: about 8/7 of one `(f32, f32)` per cell.
#[derive(Clone, Debug)]
pub struct MinMaxPyramid {
    levels: Vec<Level>,
}

impl MinMaxPyramid {
    /// The pyramid of `values` on a grid of `dims` samples (each >= 2).
    pub fn new(values: &[f32], dims: [usize; 3]) -> MinMaxPyramid {
        let cd = dims.map(|d| d - 1);
        let at = |x: usize, y: usize, z: usize| values[x + dims[0] * (y + dims[1] * z)];
        let mut base = Vec::with_capacity(cd.iter().product());
        for z in 0..cd[2] {
            for y in 0..cd[1] {
                for x in 0..cd[0] {
                    let mut lo = f32::INFINITY;
                    let mut hi = f32::NEG_INFINITY;
                    for c in 0..8 {
                        let v = at(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                    base.push((lo, hi));
                }
            }
        }
        let mut levels = vec![(cd, base)];
        loop {
            let (d, prev) = levels.last().expect("level 0 exists");
            if d.iter().all(|&n| n == 1) {
                break;
            }
            let nd = d.map(|n| n.div_ceil(2));
            let mut next = vec![(f32::INFINITY, f32::NEG_INFINITY); nd.iter().product()];
            for z in 0..d[2] {
                for y in 0..d[1] {
                    for x in 0..d[0] {
                        let (lo, hi) = prev[x + d[0] * (y + d[1] * z)];
                        let e = &mut next[x / 2 + nd[0] * (y / 2 + nd[1] * (z / 2))];
                        e.0 = e.0.min(lo);
                        e.1 = e.1.max(hi);
                    }
                }
            }
            levels.push((nd, next));
        }
        MinMaxPyramid { levels }
    }

    /// Min and max of the interpolant over grid cells `lo..=hi` (per axis,
    /// each within `0..dims - 1`). It reads the finest level at which the
    /// range spans at most two blocks per axis, so at most eight entries; the
    /// result may be looser than exact but never tighter, and a sub-range
    /// never gets a looser answer than its range (the blocks it reads lie
    /// inside those its range reads), which keeps classification monotone.
    /// O(1).
    pub fn query(&self, lo: [usize; 3], hi: [usize; 3]) -> (f32, f32) {
        let mut k = 0;
        while (0..3).any(|a| (hi[a] >> k) - (lo[a] >> k) > 1) {
            k += 1;
        }
        let k = k.min(self.levels.len() - 1);
        let (d, v) = &self.levels[k];
        let mut res = (f32::INFINITY, f32::NEG_INFINITY);
        for z in (lo[2] >> k)..=(hi[2] >> k).min(d[2] - 1) {
            for y in (lo[1] >> k)..=(hi[1] >> k).min(d[1] - 1) {
                for x in (lo[0] >> k)..=(hi[0] >> k).min(d[0] - 1) {
                    let (a, b) = v[x + d[0] * (y + d[1] * z)];
                    res.0 = res.0.min(a);
                    res.1 = res.1.max(b);
                }
            }
        }
        res
    }
}

/// Boxes touching at most this many grid cells are classified from the
/// exact range of the interpolant; bigger ones from the pyramid.
const EXACT_CELLS: usize = 27;

/// The largest `f32` not above `x`.
fn next_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x { f.next_down() } else { f }
}

/// The smallest `f32` not below `x`.
fn next_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { f.next_up() } else { f }
}

/// One level of a [`MinMaxPyramid`]: blocks per axis and `(min, max)` per
/// block, x fastest.
type Level = ([usize; 3], Vec<(f32, f32)>);

/// Which side of the isovalue is solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// `{f > iso}` is solid.
    Above,
    /// `{f < iso}` is solid.
    Below,
}

/// How to cut an isosurface out of a grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IsoOptions {
    /// The isovalue, in the grid's units.
    pub iso: f64,
    /// Which side is solid.
    pub side: Side,
    /// Colour of the whole surface.
    pub colour: [u8; 3],
    /// Keep only the part inside this world box; its faces become surface.
    pub clip: Option<Aabb>,
}

impl IsoOptions {
    /// `{f > iso}`, grey, unclipped.
    pub fn above(iso: f64) -> IsoOptions {
        IsoOptions {
            iso,
            side: Side::Above,
            colour: [200, 200, 200],
            clip: None,
        }
    }
}

/// The isosurface solid of a grid; see the module docs.
///
/// Invariants (enforced by [`Isosurface::new`]): `g = s * (f - iso)` per
/// sample, `h = mask - 1/2` when there is a mask, the pyramids are those of
/// `g` and `h`; `domain` is the grid extent clipped, with a non-empty
/// interior.
#[derive(Clone, Debug)]
pub struct Isosurface {
    dims: [usize; 3],
    origin: [f64; 3],
    spacing: [f64; 3],
    domain: Aabb,
    g: Vec<f32>,
    g_pyr: MinMaxPyramid,
    h: Option<(Vec<f32>, MinMaxPyramid)>,
    colour: [u8; 3],
}

impl Isosurface {
    /// The isosurface of `grid` at `opts.iso`. O(n) time and memory.
    ///
    /// # Errors
    /// `ErrorKind::IsoOutOfRange` (naming `source_name`) when the isovalue
    /// is not finite or lies outside the range of the valid samples;
    /// `ErrorKind::Options` when the clip box misses the grid.
    pub fn new(grid: &Grid, opts: &IsoOptions, source_name: &str) -> Result<Isosurface, Error> {
        let (min, max) = grid.range();
        if !(opts.iso.is_finite() && opts.iso >= min as f64 && opts.iso <= max as f64) {
            return Err(Error::new(
                source_name,
                ErrorKind::IsoOutOfRange {
                    iso: opts.iso,
                    min: min as f64,
                    max: max as f64,
                },
            ));
        }
        let ext = grid.extent();
        let mut domain = ext;
        if let Some(c) = opts.clip {
            for a in 0..3 {
                domain.min[a] = domain.min[a].max(c.min[a]);
                domain.max[a] = domain.max[a].min(c.max[a]);
            }
            if (0..3).any(|a| domain.min[a].partial_cmp(&domain.max[a]) != Some(std::cmp::Ordering::Less)) {
                return Err(Error::new(
                    source_name,
                    ErrorKind::Options(format!("clip box {c:?} does not overlap the grid {ext:?}")),
                ));
            }
        }
        let s = match opts.side {
            Side::Above => 1.0,
            Side::Below => -1.0,
        };
        let g: Vec<f32> = grid
            .values
            .iter()
            .map(|&v| (s * (v as f64 - opts.iso)) as f32)
            .collect();
        let g_pyr = MinMaxPyramid::new(&g, grid.dims);
        let h = grid.mask.as_ref().map(|m| {
            let h: Vec<f32> = m.iter().map(|w| w - 0.5).collect();
            let p = MinMaxPyramid::new(&h, grid.dims);
            (h, p)
        });
        Ok(Isosurface {
            dims: grid.dims,
            origin: grid.origin,
            spacing: grid.spacing,
            domain,
            g,
            g_pyr,
            h,
            colour: opts.colour,
        })
    }

    /// The box the solid is confined to: the grid's extent, clipped.
    pub fn domain(&self) -> Aabb {
        self.domain
    }

    /// Grid coordinates of a world point (not clamped).
    #[inline]
    fn to_grid(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| (p[a] - self.origin[a]) / self.spacing[a])
    }

    /// The trilinear interpolant of `v` at world point `p` (clamped into the
    /// grid).
    fn interp(&self, v: &[f32], p: [f64; 3]) -> f64 {
        let u = self.to_grid(p);
        let mut i = [0usize; 3];
        let mut t = [0.0f64; 3];
        for a in 0..3 {
            let x = u[a].clamp(0.0, (self.dims[a] - 1) as f64);
            let c = (x.floor() as usize).min(self.dims[a] - 2);
            i[a] = c;
            t[a] = x - c as f64;
        }
        let at = |dx: usize, dy: usize, dz: usize| {
            v[i[0] + dx + self.dims[0] * (i[1] + dy + self.dims[1] * (i[2] + dz))] as f64
        };
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let x00 = lerp(at(0, 0, 0), at(1, 0, 0), t[0]);
        let x10 = lerp(at(0, 1, 0), at(1, 1, 0), t[0]);
        let x01 = lerp(at(0, 0, 1), at(1, 0, 1), t[0]);
        let x11 = lerp(at(0, 1, 1), at(1, 1, 1), t[0]);
        lerp(lerp(x00, x10, t[1]), lerp(x01, x11, t[1]), t[2])
    }

    /// Gradient (world units) of `v` at `p`: central differences at the
    /// eight corner samples, interpolated trilinearly.
    fn gradient(&self, v: &[f32], p: [f64; 3]) -> [f64; 3] {
        let u = self.to_grid(p);
        let mut i = [0usize; 3];
        let mut t = [0.0f64; 3];
        for a in 0..3 {
            let x = u[a].clamp(0.0, (self.dims[a] - 1) as f64);
            let c = (x.floor() as usize).min(self.dims[a] - 2);
            i[a] = c;
            t[a] = x - c as f64;
        }
        let d = self.dims;
        let at = |s: [usize; 3]| v[s[0] + d[0] * (s[1] + d[1] * s[2])] as f64;
        let mut grad = [0.0; 3];
        for c in 0..8usize {
            let s = [i[0] + (c & 1), i[1] + ((c >> 1) & 1), i[2] + (c >> 2)];
            let w: f64 = (0..3)
                .map(|a| if (c >> a) & 1 == 1 { t[a] } else { 1.0 - t[a] })
                .product();
            for a in 0..3 {
                let mut lo = s;
                let mut hi = s;
                lo[a] = s[a].saturating_sub(1);
                hi[a] = (s[a] + 1).min(d[a] - 1);
                let h = (hi[a] - lo[a]) as f64 * self.spacing[a];
                grad[a] += w * (at(hi) - at(lo)) / h;
            }
        }
        grad
    }

    /// Whether world point `p` is in the solid's open interior (for tests
    /// and probes). O(1).
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] > self.domain.min[a] && p[a] < self.domain.max[a])
            && self.interp(&self.g, p) > 0.0
            && self.h.as_ref().is_none_or(|(h, _)| self.interp(h, p) > 0.0)
    }

    /// The exact min and max of the interpolant of `v` over the grid-space
    /// box `u_lo..=u_hi` (cells `lo..=hi`): trilinear interpolation is
    /// linear along each axis, so over each cell's part of the box its
    /// extremes lie at that part's eight corners. O(cells).
    fn exact_range(&self, v: &[f32], u_lo: [f64; 3], u_hi: [f64; 3], lo: [usize; 3], hi: [usize; 3]) -> (f32, f32) {
        let d = self.dims;
        let at = |x: usize, y: usize, z: usize| v[x + d[0] * (y + d[1] * z)] as f64;
        let mut res = (f64::INFINITY, f64::NEG_INFINITY);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let cell = [x, y, z];
                    let c = [
                        at(x, y, z),
                        at(x + 1, y, z),
                        at(x, y + 1, z),
                        at(x + 1, y + 1, z),
                        at(x, y, z + 1),
                        at(x + 1, y, z + 1),
                        at(x, y + 1, z + 1),
                        at(x + 1, y + 1, z + 1),
                    ];
                    // The box's part of this cell, in the cell's own 0..1 coordinates.
                    let t = |a: usize, end: usize| {
                        let u = if end == 0 { u_lo[a] } else { u_hi[a] };
                        (u - cell[a] as f64).clamp(0.0, 1.0)
                    };
                    for k in 0..8usize {
                        let (tx, ty, tz) = (t(0, k & 1), t(1, (k >> 1) & 1), t(2, k >> 2));
                        let x0 = c[0] + (c[1] - c[0]) * tx;
                        let x1 = c[2] + (c[3] - c[2]) * tx;
                        let x2 = c[4] + (c[5] - c[4]) * tx;
                        let x3 = c[6] + (c[7] - c[6]) * tx;
                        let y0 = x0 + (x1 - x0) * ty;
                        let y1 = x2 + (x3 - x2) * ty;
                        let val = y0 + (y1 - y0) * tz;
                        res = (res.0.min(val), res.1.max(val));
                    }
                }
            }
        }
        // Round outwards so that f32 never claims more than the f64 values do.
        (next_down(res.0), next_up(res.1))
    }

    /// Grid cells touched by the closed world box `b` (already inside the
    /// grid extent), per axis.
    fn cell_range(&self, b: &Aabb) -> ([usize; 3], [usize; 3]) {
        let lo = self.to_grid(b.min);
        let hi = self.to_grid(b.max);
        let cell = |x: f64, a: usize| (x.max(0.0).floor() as usize).min(self.dims[a] - 2);
        ([0, 1, 2].map(|a| cell(lo[a], a)), [0, 1, 2].map(|a| cell(hi[a], a)))
    }
}

impl Solid for Isosurface {
    fn bounds(&self) -> Aabb {
        self.domain
    }

    /// O(1): at most eight pyramid entries per field.
    fn classify(&self, b: &Aabb) -> Class {
        let d = &self.domain;
        // The part of the box inside the domain; none with an interior: Outside.
        let mut c = *b;
        for a in 0..3 {
            c.min[a] = c.min[a].max(d.min[a]);
            c.max[a] = c.max[a].min(d.max[a]);
            if c.min[a].partial_cmp(&c.max[a]) != Some(std::cmp::Ordering::Less) {
                return Class::Outside;
            }
        }
        let strictly_in_domain = (0..3).all(|a| b.min[a] > d.min[a] && b.max[a] < d.max[a]);
        let (lo, hi) = self.cell_range(&c);
        let n_cells: usize = (0..3).map(|a| hi[a] - lo[a] + 1).product();
        // Small boxes get the exact range (a thin shell at the build depth);
        // big ones the pyramid's. A sub-box never has more cells, so it never
        // goes back to the looser pyramid: classification stays monotone.
        let exact = n_cells <= EXACT_CELLS;
        let (gu, hu) = (self.to_grid(c.min), self.to_grid(c.max));
        let range = |v: &[f32], p: &MinMaxPyramid| {
            if exact {
                self.exact_range(v, gu, hu, lo, hi)
            } else {
                p.query(lo, hi)
            }
        };
        let (gmin, gmax) = range(&self.g, &self.g_pyr);
        if gmax <= 0.0 {
            return Class::Outside;
        }
        let mut inside = strictly_in_domain && gmin > 0.0;
        if let Some((h, hp)) = &self.h {
            let (hmin, hmax) = range(h, hp);
            if hmax <= 0.0 {
                return Class::Outside;
            }
            inside &= hmin > 0.0;
        }
        if inside { Class::Inside } else { Class::Boundary }
    }

    /// The surface nearest to the box centre among the isosurface, the mask
    /// boundary and the domain's faces (distances estimated as value over
    /// gradient length).
    fn surface(&self, b: &Aabb) -> Surface {
        let d = &self.domain;
        let centre = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
        let p = [0, 1, 2].map(|a| centre[a].clamp(d.min[a], d.max[a]));
        let neg = |v: [f64; 3]| v.map(|c| -c);
        let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let gv = self.interp(&self.g, p);
        let gg = self.gradient(&self.g, p);
        let mut best = (gv.abs() / len(gg).max(1e-300), neg(gg));
        let mut hv = 1.0;
        if let Some((h, _)) = &self.h {
            hv = self.interp(h, p);
            let hg = self.gradient(h, p);
            let dist = hv.abs() / len(hg).max(1e-300);
            if dist < best.0 {
                best = (dist, neg(hg));
            }
        }
        // A domain face is surface only where the solid reaches it.
        if gv > 0.0 && hv > 0.0 {
            for a in 0..3 {
                for (dist, sign) in [(centre[a] - d.min[a], -1.0), (d.max[a] - centre[a], 1.0)] {
                    // A centre outside the domain (dist < 0) always takes the face.
                    if dist < best.0 {
                        let mut n = [0.0; 3];
                        n[a] = sign;
                        best = (dist.max(0.0), n);
                    }
                }
            }
        }
        Surface {
            normal: octree_core::solid::normalise(best.1),
            colour: self.colour,
        }
    }

    /// Exact points of the isosurface on the sample lines: along an
    /// axis-aligned line the trilinear interpolant is linear between grid
    /// planes, so each crossing is one division. Where a line leaves the
    /// domain (a grid or clip face) inside the solid, that face point too.
    /// Points on the mask's boundary are not sampled; points outside the
    /// mask are dropped.
    fn surface_points(&self, b: &Aabb, lines: usize, out: &mut Vec<[f64; 3]>) {
        let d = &self.domain;
        let inside_mask = |p: [f64; 3]| self.h.as_ref().is_none_or(|(h, _)| self.interp(h, p) > 0.0);
        for (axis, s, e) in octree_core::surface::sample_lines(b.min, b.max, lines) {
            if (0..3).any(|k| k != axis && (s[k] < d.min[k] || s[k] > d.max[k])) {
                continue;
            }
            let lo = s[axis].max(d.min[axis]);
            let hi = e[axis].min(d.max[axis]);
            if lo > hi {
                continue;
            }
            let at = |x: f64| {
                let mut p = s;
                p[axis] = x;
                p
            };
            // Breakpoints: the ends and the grid planes between them.
            let (o, h) = (self.origin[axis], self.spacing[axis]);
            let mut x0 = lo;
            let mut g0 = self.interp(&self.g, at(x0));
            if g0 > 0.0 && lo > s[axis] && inside_mask(at(lo)) {
                out.push(at(lo));
            }
            let mut k = ((lo - o) / h).floor() + 1.0;
            loop {
                let x1 = (o + k * h).min(hi);
                let g1 = self.interp(&self.g, at(x1));
                if (g0 > 0.0) != (g1 > 0.0) {
                    let x = x0 + (x1 - x0) * (g0 / (g0 - g1));
                    let p = at(x.clamp(x0, x1));
                    if inside_mask(p) {
                        out.push(p);
                    }
                }
                if x1 >= hi {
                    if g1 > 0.0 && hi < e[axis] && inside_mask(at(hi)) {
                        out.push(at(hi));
                    }
                    break;
                }
                x0 = x1;
                g0 = g1;
                k += 1.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball-like field `r - |p - c|` sampled on an `n^3` grid of unit
    /// spacing, with a bump so it is not symmetric.
    fn ball_grid(n: usize) -> Grid {
        let c = (n - 1) as f64 / 2.0;
        let mut v = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let p = [x as f64 - c, y as f64 - c, z as f64 - c];
                    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                    v.push((c * 0.7 - r + 0.3 * (x as f64).sin()) as f32);
                }
            }
        }
        Grid::new([n; 3], [0.0; 3], [1.0; 3], v, "<ball>").unwrap()
    }

    #[test]
    fn pyramid_query_matches_brute_force() {
        let g = ball_grid(11);
        let p = MinMaxPyramid::new(g.values(), g.dims());
        let d = g.dims();
        for (lo, hi) in [
            ([0, 0, 0], [9, 9, 9]),
            ([3, 1, 4], [7, 2, 9]),
            ([5, 5, 5], [5, 5, 5]),
            ([0, 6, 2], [8, 9, 3]),
        ] {
            let (a, b) = p.query(lo, hi);
            let mut want = (f32::INFINITY, f32::NEG_INFINITY);
            for z in lo[2]..=hi[2] + 1 {
                for y in lo[1]..=hi[1] + 1 {
                    for x in lo[0]..=hi[0] + 1 {
                        let v = g.values()[x + d[0] * (y + d[1] * z)];
                        want = (want.0.min(v), want.1.max(v));
                    }
                }
            }
            assert!(
                a <= want.0 && b >= want.1,
                "{lo:?}..{hi:?}: got {a}..{b}, exact {want:?}"
            );
            if lo == [0, 0, 0] {
                assert_eq!((a, b), want);
            }
        }
    }

    #[test]
    fn isosurface_classify_is_conservative() {
        let g = ball_grid(9);
        for side in [Side::Above, Side::Below] {
            let opts = IsoOptions {
                side,
                ..IsoOptions::above(0.2)
            };
            let s = Isosurface::new(&g, &opts, "<ball>").unwrap();
            let counts = crate::testing::check_conservative(&s, |p| s.contains(p), 5, 3);
            assert!(counts[0] > 0 && counts[1] > 0, "{side:?}: {counts:?}");
        }
    }

    #[test]
    fn mask_and_clip_are_conservative() {
        let n = 9;
        let mut valid = vec![true; n * n * n];
        for (i, v) in valid.iter_mut().enumerate() {
            // A "continent" in one corner.
            let (x, y) = (i % n, (i / n) % n);
            *v = !(x >= 5 && y >= 4);
        }
        let g = ball_grid(n).with_mask(valid, "<masked>").unwrap();
        let opts = IsoOptions {
            clip: Some(Aabb::new([1.3, -5.0, 0.5], [20.0, 6.1, 7.7])),
            ..IsoOptions::above(-1.0)
        };
        let s = Isosurface::new(&g, &opts, "<masked>").unwrap();
        let counts = crate::testing::check_conservative(&s, |p| s.contains(p), 5, 3);
        assert!(counts[0] > 0, "{counts:?}");
        assert!(!s.contains([7.5, 7.5, 4.0]), "the masked corner is outside");
        assert!(s.contains([3.0, 3.0, 4.0]));
        // The refined grid is conservative too.
        let r = Isosurface::new(&g.resample_catmull_rom([2, 3, 1]), &opts, "<refined>").unwrap();
        crate::testing::check_conservative(&r, |p| r.contains(p), 4, 3);
    }

    #[test]
    fn normals_point_outward() {
        let g = ball_grid(17);
        let s = Isosurface::new(&g, &IsoOptions::above(0.0), "<ball>").unwrap();
        // On +x of the ball the outward normal points roughly +x.
        let c = 8.0;
        let mut x = c;
        while s.contains([x, c, c]) {
            x += 0.01;
        }
        let b = Aabb::new([x - 0.1, c - 0.1, c - 0.1], [x + 0.1, c + 0.1, c + 0.1]);
        assert_eq!(s.classify(&b), Class::Boundary);
        let n = s.surface(&b).normal;
        assert!(n[0] > 0.9, "{n:?}");
    }

    #[test]
    fn resample_keeps_samples_and_is_smooth() {
        let g = ball_grid(5);
        let r = g.resample_catmull_rom([4, 4, 4]);
        assert_eq!(r.dims(), [17; 3]);
        for z in 0..5 {
            for y in 0..5 {
                for x in 0..5 {
                    assert_eq!(
                        r.values()[r.index([x * 4, y * 4, z * 4])],
                        g.values()[g.index([x, y, z])]
                    );
                }
            }
        }
        // Catmull-Rom reproduces a linear ramp exactly.
        let ramp: Vec<f32> = (0..27).map(|i| (i % 3) as f32).collect();
        let g = Grid::new([3; 3], [0.0; 3], [1.0; 3], ramp, "<ramp>").unwrap();
        let r = g.resample_catmull_rom([2, 1, 1]);
        assert_eq!(&r.values()[..5], &[0.0, 0.5, 1.0, 1.5, 2.0]);
    }

    #[test]
    fn iso_out_of_range_names_the_source() {
        let g = ball_grid(5);
        let e = Isosurface::new(&g, &IsoOptions::above(1e6), "ball.raw").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::IsoOutOfRange { .. }));
        let msg = e.to_string();
        assert!(
            msg.starts_with("ball.raw:") && msg.contains("isovalue 1000000"),
            "{msg}"
        );
        let e = Isosurface::new(&g, &IsoOptions::above(f64::NAN), "ball.raw").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::IsoOutOfRange { .. }));
    }

    #[test]
    fn bad_grids_are_rejected() {
        assert!(Grid::new([1, 2, 2], [0.0; 3], [1.0; 3], vec![0.0; 4], "x").is_err());
        assert!(Grid::new([2, 2, 2], [0.0; 3], [1.0; 3], vec![0.0; 7], "x").is_err());
        assert!(Grid::new([2, 2, 2], [0.0; 3], [0.0, 1.0, 1.0], vec![0.0; 8], "x").is_err());
        let e = Grid::new([2, 2, 2], [0.0; 3], [1.0; 3], vec![f32::NAN; 8], "x").unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Empty(_)));
    }
}
