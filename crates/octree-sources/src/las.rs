//! LiDAR point clouds from LAS and LAZ files (through the `las` crate, LAZ
//! by its pure-Rust `laz` feature) as a [`Solid`] of occupied voxels.
//!
//! World axes are the file's own (x east, y north, z up, in the file's
//! units after its scale and offset, as for the city). The points kept are
//! those inside the optional world box and of the optional classes (ASPRS
//! codes: 2 ground, 3-5 low/medium/high vegetation, 6 building, ...);
//! withheld points are dropped. They become voxels at the scene's depth: the
//! voxel edge is the kept points' largest extent (or the box's, when one is
//! given) over `2^depth`, and [`PointCloud::voxel_size`] with
//! `vox::aligned_frame` gives the frame in which those voxels are exactly the
//! cells at that depth, so each occupied voxel is one boundary leaf.
//!
//! A voxel's colour is the mean of its points' RGB when the point format has
//! colour (16-bit channels, shifted to 8 bits; a file whose channels all stay
//! below 256 is taken as 8-bit), else a ramp by height (blue-green low,
//! through yellow, to white high, over the kept points' z range). Its normal
//! is fitted to the occupied voxels within two voxels (the axis of least
//! spread of their centres), turned towards the empty side (or up when both
//! sides are empty, as for a roof seen from above); a voxel with too few
//! neighbours for a plane points up.
//!
//! Not here: COPC spatial queries (the whole file is read), waveforms,
//! coordinate reference systems (no reprojection).

use std::collections::HashMap;
use std::path::Path;

use octree_core::{Aabb, Class, Solid, Surface};

use crate::error::{Error, ErrorKind};

/// Most points kept (2^27).
pub const MAX_POINTS: u64 = 1 << 27;

/// What to keep of a cloud.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudOptions {
    /// ASPRS classification codes to keep; `None` keeps all.
    pub classes: Option<Vec<u8>>,
    /// Keep points inside this world box; `None` keeps all. With a box the
    /// voxel edge comes from the box, so clouds cut by the same box share
    /// a voxel grid.
    pub world_box: Option<Aabb>,
    /// Voxels per axis of the longest side: `2^depth`.
    pub depth: u8,
    /// Paint every voxel this colour instead of RGB or the height ramp.
    pub colour: Option<[u8; 3]>,
}

/// Occupied voxels of a point cloud with their colours.
///
/// Invariant: `cells` is not empty; keys are voxel indices below `2^depth`
/// per axis, packed by [`pack`]; `levels[l]` holds the occupied blocks of
/// `2^l` voxels, `levels[0]` the voxels themselves.
#[derive(Clone, Debug)]
pub struct PointCloud {
    origin: [f64; 3],
    voxel: f64,
    dims: [u64; 3],
    cells: HashMap<u64, [u8; 3]>,
    levels: Vec<std::collections::HashSet<u64>>,
    points: u64,
}

/// What a read found, for reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CloudStats {
    /// Points in the file.
    pub total: u64,
    /// Points kept (class, box, not withheld).
    pub kept: u64,
    /// Whether the colours came from the file's RGB.
    pub rgb: bool,
}

fn pack(i: [u64; 3]) -> u64 {
    i[0] | (i[1] << 21) | (i[2] << 42)
}

/// Read a LAS or LAZ file (told apart by the header, not the name).
///
/// Before the `las` crate reads anything, the header's declared sizes are
/// checked against the file (`check_layout`): a file cannot make a decoder
/// allocate what it merely declares, and a decoder that panics on what is
/// left is reported as a broken file, never a crash.
///
/// # Errors
/// `Io` naming the file; `Format` for a header or point record the `las`
/// crate refuses (truncated, garbage, a bad point format) or a declared size
/// the file cannot hold (named with its value); `Truncated` for fewer point
/// records than the header declares; `Options` for a
/// depth outside 1..=14 or more than [`MAX_POINTS`] kept; `Empty` when no
/// point is left after the class and box filters (the message gives the
/// file's bounds and the classes present).
pub fn read_las(path: impl AsRef<Path>, opts: &CloudOptions) -> Result<(PointCloud, CloudStats), Error> {
    let path = path.as_ref();
    let err = |k| Error::file(path, k);
    if !(1..=octree_core::MAX_DEPTH).contains(&opts.depth) {
        return Err(err(ErrorKind::Options(format!(
            "depth {} is outside 1..={}",
            opts.depth,
            octree_core::MAX_DEPTH
        ))));
    }
    let layout = check_layout(path).map_err(err)?;
    // The checks above keep the crates from allocating what the file merely
    // declares; a panic inside them is still caught here, as a last line,
    // and reported as a broken file.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_points(path, opts, layout))).unwrap_or_else(|_| {
        Err(err(ErrorKind::Format(
            "the LAS/LAZ decoder failed on this file's contents".into(),
        )))
    })
}

/// Bytes of point records one batch of [`read_points`] may hold: a record
/// length the file declares can make a batch of 2^16 points 4 GiB.
const BATCH_BYTES: usize = 64 << 20;

/// [`read_las`] after [`check_layout`].
fn read_points(path: &Path, opts: &CloudOptions, layout: Layout) -> Result<(PointCloud, CloudStats), Error> {
    let err = |k| Error::file(path, k);
    let file = std::fs::File::open(path).map_err(|e| err(ErrorKind::Io(e)))?;
    let mut reader = las::Reader::new(std::io::BufReader::new(file))
        .map_err(|e| err(ErrorKind::Format(format!("LAS header: {e}"))))?;
    let header = reader.header().clone();
    let total = header.number_of_points();
    let has_rgb = header.point_format().has_color;
    let mut kept: Vec<([f64; 3], [u16; 3])> = Vec::new();
    let mut classes_seen = [0u64; 256];
    let mut read = 0u64;
    let mut batch = las::PointDataBuilder::new().for_header(&header).build();
    loop {
        let n = reader
            .fill_points((BATCH_BYTES / layout.record_len).clamp(1, 1 << 16) as u64, &mut batch)
            .map_err(|e| err(ErrorKind::Format(format!("point {read}: {e}"))))?;
        if n == 0 {
            break;
        }
        for p in batch.points() {
            let p = p.map_err(|e| err(ErrorKind::Format(format!("point {read}: {e}"))))?;
            read += 1;
            let c = u8::from(p.classification);
            classes_seen[c as usize] += 1;
            if p.is_withheld || !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                continue;
            }
            if opts.classes.as_ref().is_some_and(|cl| !cl.contains(&c)) {
                continue;
            }
            let q = [p.x, p.y, p.z];
            if q.iter().any(|c| c.abs() > MAX_COORD) {
                return Err(err(ErrorKind::Format(format!(
                    "point {}: ({:e}, {:e}, {:e}) lies beyond {MAX_COORD:e} world units",
                    read - 1,
                    q[0],
                    q[1],
                    q[2]
                ))));
            }
            if let Some(b) = &opts.world_box
                && (0..3).any(|a| q[a] < b.min[a] || q[a] > b.max[a])
            {
                continue;
            }
            if kept.len() as u64 >= MAX_POINTS {
                return Err(err(ErrorKind::Options(format!("more than {MAX_POINTS} points kept"))));
            }
            let rgb = p.color.map_or([0; 3], |c| [c.red, c.green, c.blue]);
            kept.push((q, rgb));
        }
    }
    if read < total {
        return Err(err(ErrorKind::Truncated {
            what: format!("point records: the header says {total} points, the file holds {read}"),
        }));
    }
    if kept.is_empty() {
        let present: Vec<String> = (0..256)
            .filter(|&c| classes_seen[c] > 0)
            .map(|c| format!("{c} ({} points)", classes_seen[c]))
            .collect();
        let b = header.bounds();
        return Err(err(ErrorKind::Empty(format!(
            "no point left after the filters: the file has {read} points in ({:.2}, {:.2}, {:.2})..({:.2}, {:.2}, {:.2}), classes {}",
            b.min.x,
            b.min.y,
            b.min.z,
            b.max.x,
            b.max.y,
            b.max.z,
            if present.is_empty() {
                "none".into()
            } else {
                present.join(", ")
            }
        ))));
    }
    let rgb = has_rgb && opts.colour.is_none();
    let cloud = PointCloud::from_points(&kept, opts, rgb);
    Ok((
        cloud,
        CloudStats {
            total: read,
            kept: kept.len() as u64,
            rgb,
        },
    ))
}

/// The largest coordinate, scale or offset a LAS file may give, world
/// units: far beyond any survey (the Earth is 1.3e7 m across), and well
/// inside what `f64` holds to a fraction of a unit.
pub const MAX_COORD: f64 = 1e15;

/// What [`check_layout`] read of a file's header.
#[derive(Clone, Copy, Debug)]
struct Layout {
    record_len: usize,
}

/// Little-endian integers of `b` at `at`, `None` past its end.
fn le(b: &[u8], at: usize, n: usize) -> Option<u64> {
    let s = b.get(at..at.checked_add(n)?)?;
    Some(s.iter().rev().fold(0u64, |v, &x| v << 8 | x as u64))
}

/// The LASzip item types' record sizes (the LASzip specification's items
/// 6 to 13); type 0, extra bytes, may have any size.
fn laszip_item_size(kind: u64) -> Option<u64> {
    match kind {
        6 => Some(20),
        7 => Some(8),
        8 | 11 => Some(6),
        9 | 13 => Some(29),
        10 => Some(30),
        12 => Some(8),
        _ => None,
    }
}

/// The LAS header's layout checked against the file itself before any
/// reader allocates what it declares: the header, the variable-length
/// records and the point data lie inside the file; uncompressed point
/// records fit in the bytes after the header; a LAZ file's LASzip items add
/// up to the record length with each item its type's size; its chunk table
/// claims no more chunks than there are points or bytes. Each failure is an
/// error that names the field and its value.
fn check_layout(path: &Path) -> Result<Layout, ErrorKind> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(ErrorKind::Io)?;
    let len = f.metadata().map_err(ErrorKind::Io)?.len();
    let bad = |m: String| ErrorKind::Format(m);
    let cut = |what: String| ErrorKind::Truncated { what };
    let mut head = vec![0u8; len.min(375) as usize];
    f.read_exact(&mut head).map_err(ErrorKind::Io)?;
    if head.len() < 227 || &head[..4] != b"LASF" {
        return Err(bad(format!(
            "not a LAS file (it has {len} bytes and no 227-byte LAS header)"
        )));
    }
    let header_size = le(&head, 94, 2).unwrap_or(0);
    let data_at = le(&head, 96, 4).unwrap_or(0);
    let n_vlrs = le(&head, 100, 4).unwrap_or(0);
    let format = le(&head, 104, 1).unwrap_or(0);
    let record_len = le(&head, 105, 2).unwrap_or(0);
    let minor = le(&head, 25, 1).unwrap_or(0);
    let legacy_points = le(&head, 107, 4).unwrap_or(0);
    let points = if minor >= 4 && head.len() >= 255 {
        le(&head, 247, 8).unwrap_or(0).max(legacy_points)
    } else {
        legacy_points
    };
    if header_size < 227 || header_size > data_at || data_at > len {
        return Err(bad(format!(
            "header size {header_size} and offset to point data {data_at} do not fit a file of {len} bytes"
        )));
    }
    // Scales and offsets: a zero scale collapses an axis, a huge one puts
    // every point past what a frame can hold.
    let f64_at = |at: usize| f64::from_bits(le(&head, at, 8).unwrap_or(0));
    for (a, axis) in ["x", "y", "z"].into_iter().enumerate() {
        let (scale, offset) = (f64_at(131 + 8 * a), f64_at(155 + 8 * a));
        if !(scale.is_finite() && scale != 0.0 && scale.abs() <= MAX_COORD) {
            return Err(bad(format!(
                "{axis} scale factor {scale:e} must be finite, not 0 and at most {MAX_COORD:e}"
            )));
        }
        if !(offset.is_finite() && offset.abs() <= MAX_COORD) {
            return Err(bad(format!(
                "{axis} offset {offset:e} must be finite and at most {MAX_COORD:e}"
            )));
        }
    }
    let compressed = format & 0xC0 != 0;
    // The smallest record of each point format (0-10) of the LAS 1.4
    // specification.
    const MIN_RECORD: [u64; 11] = [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67];
    let base = (format & 0x3F) as usize;
    let min = MIN_RECORD
        .get(base)
        .copied()
        .ok_or_else(|| bad(format!("point data format {base} is not one of 0 to 10")))?;
    if record_len < min {
        return Err(bad(format!(
            "point record length {record_len} is below format {base}'s {min} bytes"
        )));
    }
    if !compressed {
        let need = (points as u128) * record_len as u128;
        if need > (len - data_at) as u128 {
            return Err(cut(format!(
                "point records: the header says {points} points of {record_len} bytes ({need} bytes), the file holds {} bytes after its header",
                len - data_at
            )));
        }
        return Ok(Layout {
            record_len: record_len as usize,
        });
    }
    // The variable-length records, for the LASzip one.
    let mut vlrs = vec![0u8; (data_at - header_size).min(64 << 20) as usize];
    f.seek(SeekFrom::Start(header_size)).map_err(ErrorKind::Io)?;
    f.read_exact(&mut vlrs).map_err(ErrorKind::Io)?;
    let mut at = 0usize;
    let mut laszip = None;
    for k in 0..n_vlrs {
        let (Some(user), Some(id), Some(size)) =
            (vlrs.get(at + 2..at + 18), le(&vlrs, at + 18, 2), le(&vlrs, at + 20, 2))
        else {
            return Err(cut(format!(
                "variable-length record {k} of {n_vlrs}: it starts past the point data"
            )));
        };
        let body = at + 54;
        if body + size as usize > vlrs.len() {
            return Err(cut(format!(
                "variable-length record {k} of {n_vlrs}: its {size} bytes run past the point data"
            )));
        }
        if user.starts_with(b"laszip encoded") && id == 22204 {
            laszip = Some((body, size as usize));
        }
        at = body + size as usize;
    }
    let Some((body, size)) = laszip else {
        return Err(bad("compressed point format without a LASzip record".into()));
    };
    let items = le(&vlrs, body + 32, 2).ok_or_else(|| cut("the LASzip record".into()))?;
    if 34 + 6 * items as usize > size {
        return Err(bad(format!("the LASzip record lists {items} items in {size} bytes")));
    }
    let mut total = 0u64;
    for i in 0..items as usize {
        let item = body + 34 + 6 * i;
        let (kind, bytes) = (le(&vlrs, item, 2).unwrap_or(0), le(&vlrs, item + 2, 2).unwrap_or(0));
        if let Some(want) = laszip_item_size(kind)
            && bytes != want
        {
            return Err(bad(format!(
                "LASzip item {i} (type {kind}) has size {bytes}; the type's size is {want}"
            )));
        }
        total += bytes;
    }
    if total != record_len {
        return Err(bad(format!(
            "the LASzip items add up to {total} bytes, the point record length is {record_len}"
        )));
    }
    // The chunk table: its offset is the first 8 bytes of the point data.
    let mut word = [0u8; 8];
    f.seek(SeekFrom::Start(data_at)).map_err(ErrorKind::Io)?;
    f.read_exact(&mut word)
        .map_err(|_| cut("the LAZ chunk table's offset".into()))?;
    let table = i64::from_le_bytes(word);
    if table >= 0 && (table as u64) >= data_at + 8 && (table as u64).saturating_add(8) <= len {
        f.seek(SeekFrom::Start(table as u64)).map_err(ErrorKind::Io)?;
        f.read_exact(&mut word).map_err(ErrorKind::Io)?;
        let chunks = u32::from_le_bytes([word[4], word[5], word[6], word[7]]) as u64;
        if chunks > points.max(1) || chunks > len {
            return Err(bad(format!(
                "the LAZ chunk table claims {chunks} chunks for {points} points in {len} bytes"
            )));
        }
    }
    Ok(Layout {
        record_len: record_len as usize,
    })
}

/// The height ramp at `t` in 0..=1.
fn ramp(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 4] = [
        [40.0, 90.0, 160.0],
        [70.0, 160.0, 90.0],
        [230.0, 210.0, 90.0],
        [250.0, 250.0, 250.0],
    ];
    let t = t.clamp(0.0, 1.0) * 3.0;
    let i = (t.floor() as usize).min(2);
    let f = t - i as f64;
    [0, 1, 2].map(|k| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8)
}

impl PointCloud {
    fn from_points(pts: &[([f64; 3], [u16; 3])], opts: &CloudOptions, rgb: bool) -> PointCloud {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (p, _) in pts {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let (origin, ext) = match &opts.world_box {
            Some(b) => (b.min, [0, 1, 2].map(|a| b.max[a] - b.min[a])),
            None => (lo, [0, 1, 2].map(|a| hi[a] - lo[a])),
        };
        let n = 1u64 << opts.depth;
        let longest = ext.iter().cloned().fold(0.0, f64::max);
        let voxel = voxel_edge(longest, opts.depth);
        let eight_bit = rgb && pts.iter().all(|(_, c)| c.iter().all(|&v| v < 256));
        let mut sums: HashMap<u64, ([u64; 3], u64)> = HashMap::new();
        let mut dims = [1u64; 3];
        let zr = (hi[2] - lo[2]).max(1e-9);
        for (p, c) in pts {
            let i = [0, 1, 2].map(|a| (((p[a] - origin[a]) / voxel).floor().max(0.0) as u64).min(n - 1));
            for a in 0..3 {
                dims[a] = dims[a].max(i[a] + 1);
            }
            let col = match opts.colour {
                Some(c) => c.map(u64::from),
                None if rgb => c.map(|v| u64::from(if eight_bit { v } else { v >> 8 })),
                None => ramp((p[2] - lo[2]) / zr).map(u64::from),
            };
            let e = sums.entry(pack(i)).or_insert(([0; 3], 0));
            for k in 0..3 {
                e.0[k] += col[k];
            }
            e.1 += 1;
        }
        let cells: HashMap<u64, [u8; 3]> = sums
            .into_iter()
            .map(|(k, (s, n))| (k, s.map(|v| (v / n) as u8)))
            .collect();
        let mut levels = vec![cells.keys().copied().collect::<std::collections::HashSet<u64>>()];
        for l in 1..=opts.depth as u32 {
            let next = levels[l as usize - 1]
                .iter()
                .map(|&k| {
                    let i = unpack(k);
                    pack(i.map(|c| c >> 1))
                })
                .collect();
            levels.push(next);
        }
        PointCloud {
            origin,
            voxel,
            dims,
            cells,
            levels,
            points: pts.len() as u64,
        }
    }

    /// The voxel edge, world units.
    pub fn voxel_size(&self) -> f64 {
        self.voxel
    }

    /// Occupied voxels.
    pub fn voxels(&self) -> usize {
        self.cells.len()
    }

    /// Points voxelised.
    pub fn points(&self) -> u64 {
        self.points
    }

    fn occupied(&self, i: [i64; 3]) -> bool {
        i.iter().all(|&c| c >= 0) && self.cells.contains_key(&pack(i.map(|c| c as u64)))
    }

    /// Whether any voxel in `lo..hi` (half-open, voxel units) is occupied;
    /// exact.
    fn any_in(&self, lo: [i64; 3], hi: [i64; 3]) -> bool {
        let lo = [0, 1, 2].map(|a| lo[a].max(0));
        let hi = [0, 1, 2].map(|a| hi[a].min(self.dims[a] as i64));
        if (0..3).any(|a| lo[a] >= hi[a]) {
            return false;
        }
        self.any_block(lo, hi, self.levels.len() - 1, [0; 3])
    }

    /// Descend the block pyramid from block `b` at level `l`.
    fn any_block(&self, lo: [i64; 3], hi: [i64; 3], l: usize, b: [i64; 3]) -> bool {
        let e = 1i64 << l;
        let bl = b.map(|c| c * e);
        if (0..3).any(|a| bl[a] >= hi[a] || bl[a] + e <= lo[a]) {
            return false;
        }
        if !self.levels[l].contains(&pack(b.map(|c| c as u64))) {
            return false;
        }
        if l == 0 || (0..3).all(|a| bl[a] >= lo[a] && bl[a] + e <= hi[a]) {
            return true;
        }
        (0..8).any(|k| {
            let c = [0, 1, 2].map(|a| 2 * b[a] + ((k >> a) & 1));
            self.any_block(lo, hi, l - 1, c)
        })
    }

    fn voxel_box(&self, b: &Aabb) -> ([f64; 3], [f64; 3]) {
        let snap = |v: f64| {
            let r = v.round();
            if (v - r).abs() < 1e-7 { r } else { v }
        };
        (
            [0, 1, 2].map(|a| snap((b.min[a] - self.origin[a]) / self.voxel)),
            [0, 1, 2].map(|a| snap((b.max[a] - self.origin[a]) / self.voxel)),
        )
    }

    fn normal_at(&self, v: [i64; 3]) -> [f32; 3] {
        // Spread of the occupied voxel centres within two voxels.
        let mut pts = Vec::new();
        let mut away = [0.0f64; 3];
        for dz in -2..=2i64 {
            for dy in -2..=2i64 {
                for dx in -2..=2i64 {
                    let d = [dx, dy, dz];
                    if self.occupied([v[0] + dx, v[1] + dy, v[2] + dz]) {
                        pts.push(d.map(|c| c as f64));
                    } else if d.iter().all(|c| c.abs() <= 1) {
                        let l = ((dx * dx + dy * dy + dz * dz) as f64).sqrt();
                        for a in 0..3 {
                            away[a] += d[a] as f64 / l;
                        }
                    }
                }
            }
        }
        if pts.len() < 4 {
            return [0.0, 0.0, 1.0];
        }
        let m = pts.len() as f64;
        let mean = [0, 1, 2].map(|a| pts.iter().map(|p| p[a]).sum::<f64>() / m);
        let mut c = [[0.0f64; 3]; 3];
        for p in &pts {
            for r in 0..3 {
                for k in 0..3 {
                    c[r][k] += (p[r] - mean[r]) * (p[k] - mean[k]);
                }
            }
        }
        // The axis of least spread: power iteration on (trace I - C).
        let tr = c[0][0] + c[1][1] + c[2][2];
        let mut n = [0.3f64, 0.5, 0.8];
        for _ in 0..32 {
            let mut w = [0.0; 3];
            for r in 0..3 {
                w[r] = tr * n[r] - (0..3).map(|k| c[r][k] * n[k]).sum::<f64>();
            }
            let l = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            if l.is_nan() || l <= 1e-12 {
                return [0.0, 0.0, 1.0];
            }
            n = w.map(|x| x / l);
        }
        let side = n[0] * away[0] + n[1] * away[1] + n[2] * away[2];
        let flip = if side.abs() > 0.5 { side < 0.0 } else { n[2] < 0.0 };
        if flip {
            n = n.map(|x| -x);
        }
        n.map(|x| x as f32)
    }
}

fn unpack(k: u64) -> [u64; 3] {
    let m = (1 << 21) - 1;
    [k & m, (k >> 21) & m, k >> 42]
}

impl Solid for PointCloud {
    fn bounds(&self) -> Aabb {
        Aabb::new(
            self.origin,
            [0, 1, 2].map(|a| self.origin[a] + self.dims[a] as f64 * self.voxel),
        )
    }

    fn classify(&self, b: &Aabb) -> Class {
        let (lo, hi) = self.voxel_box(b);
        let meet_lo = lo.map(|v| v.floor() as i64);
        let meet_hi = [0, 1, 2].map(|a| (hi[a].ceil() as i64).max(meet_lo[a] + 1));
        if self.any_in(meet_lo, meet_hi) {
            // A cloud is a surface: never sure to be inside.
            Class::Boundary
        } else {
            Class::Outside
        }
    }

    fn surface(&self, b: &Aabb) -> Surface {
        let (lo, hi) = self.voxel_box(b);
        let c = [0, 1, 2].map(|a| ((lo[a] + hi[a]) * 0.5).floor() as i64);
        // The voxel at the cell's centre, else the first occupied one in the cell.
        let lo_i = lo.map(|v| v.floor() as i64);
        let hi_i = [0, 1, 2].map(|a| (hi[a].ceil() as i64).max(lo_i[a] + 1));
        let mut at = None;
        if self.occupied(c) {
            at = Some(c);
        } else {
            'find: for z in lo_i[2]..hi_i[2] {
                for y in lo_i[1]..hi_i[1] {
                    for x in lo_i[0]..hi_i[0] {
                        if self.occupied([x, y, z]) {
                            at = Some([x, y, z]);
                            break 'find;
                        }
                    }
                }
            }
        }
        match at {
            Some(v) => Surface {
                normal: self.normal_at(v),
                colour: self.cells[&pack(v.map(|c| c as u64))],
            },
            None => Surface {
                normal: [0.0, 0.0, 1.0],
                colour: [128; 3],
            },
        }
    }

    fn depth_limit(&self, b: &Aabb) -> Option<u8> {
        (b.max[0] - b.min[0] <= self.voxel * (1.0 + 1e-9)).then_some(0)
    }
}

/// A point to write: position, ASPRS class, colour (`None`: grey when
/// other points have one, none at all when no point has one).
pub type SurveyPoint = ([f64; 3], u8, Option<[u8; 3]>);

/// Write points as a LAS (`.las`) or LAZ (`.laz`, by the name) file with
/// point format 2 (RGB) or 0, for tests and fixtures; millimetre scale.
///
/// # Errors
/// What the `las` writer reports, as I/O errors.
pub fn write_las(path: &Path, points: &[SurveyPoint]) -> std::io::Result<()> {
    let io = |e: las::Error| std::io::Error::other(e.to_string());
    let rgb = points.iter().any(|p| p.2.is_some());
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(if rgb { 2 } else { 0 }).map_err(io)?;
    b.point_format.is_compressed = path.extension().is_some_and(|e| e == "laz");
    b.generating_software = "octant fixtures".into();
    b.system_identifier = "OCTANT".into();
    b.transforms = las::Vector {
        x: las::Transform {
            scale: 0.001,
            offset: 0.0,
        },
        y: las::Transform {
            scale: 0.001,
            offset: 0.0,
        },
        z: las::Transform {
            scale: 0.001,
            offset: 0.0,
        },
    };
    let header = b.into_header().map_err(io)?;
    let tmp = path.with_extension("tmp");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        let mut w = las::Writer::new(file, header).map_err(io)?;
        for (p, class, c) in points {
            let point = las::Point {
                x: p[0],
                y: p[1],
                z: p[2],
                classification: las::point::Classification::new(*class).map_err(io)?,
                return_number: 1,
                number_of_returns: 1,
                color: if rgb {
                    let c = c.unwrap_or([128; 3]);
                    Some(las::Color {
                        red: u16::from(c[0]) << 8,
                        green: u16::from(c[1]) << 8,
                        blue: u16::from(c[2]) << 8,
                    })
                } else {
                    None
                },
                ..Default::default()
            };
            w.write_point(point).map_err(io)?;
        }
        w.close().map_err(io)?;
    }
    std::fs::rename(&tmp, path)
}

/// The voxel edge of a cloud whose longest extent (of its points, or of
/// its world box) is `longest`, at `depth`: `longest / 2^depth`; a cloud of
/// one point (or one plane of points) still gets an edge of 1.
pub fn voxel_edge(longest: f64, depth: u8) -> f64 {
    if longest > 0.0 {
        longest / f64::from(1u32 << depth)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("octant-las-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    /// A 10 x 10 m ground plane (class 2, every 0.25 m) and a 4 x 4 m roof
    /// 5 m above it (class 6), red.
    fn scene() -> Vec<SurveyPoint> {
        let mut v = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                v.push(([i as f64 * 0.25, j as f64 * 0.25, 100.0], 2, Some([40, 160, 40])));
            }
        }
        for i in 0..16 {
            for j in 0..16 {
                v.push((
                    [3.0 + i as f64 * 0.25, 3.0 + j as f64 * 0.25, 105.0],
                    6,
                    Some([200, 30, 30]),
                ));
            }
        }
        v
    }

    fn opts(depth: u8) -> CloudOptions {
        CloudOptions {
            classes: None,
            world_box: None,
            depth,
            colour: None,
        }
    }

    #[test]
    fn las_and_laz_read_back_alike() {
        let pts = scene();
        for name in ["a.las", "a.laz"] {
            let p = tmp(name);
            write_las(&p, &pts).unwrap();
            let (c, s) = read_las(&p, &opts(5)).unwrap();
            assert_eq!(s.total, pts.len() as u64);
            assert!(s.rgb);
            // 9.75 m longest extent over 32 voxels.
            assert!((c.voxel_size() - 9.75 / 32.0).abs() < 1e-9);
            // The roof voxels are red, the ground green.
            let roof = c.cells.values().filter(|&&v| v == [200, 30, 30]).count();
            let ground = c.cells.values().filter(|&&v| v == [40, 160, 40]).count();
            assert!(
                roof > 0 && ground > 0 && roof + ground == c.voxels(),
                "{roof} {ground} {}",
                c.voxels()
            );
        }
    }

    #[test]
    fn classes_and_box_filter() {
        let p = tmp("f.laz");
        write_las(&p, &scene()).unwrap();
        let only_roof = CloudOptions {
            classes: Some(vec![6]),
            ..opts(4)
        };
        let (c, s) = read_las(&p, &only_roof).unwrap();
        assert_eq!(s.kept, 256);
        assert!(c.cells.values().all(|&v| v == [200, 30, 30]));
        let boxed = CloudOptions {
            world_box: Some(Aabb::new([0.0, 0.0, 99.0], [2.0, 2.0, 101.0])),
            ..opts(4)
        };
        let (_, s) = read_las(&p, &boxed).unwrap();
        assert_eq!(s.kept, 81);
        let nowhere = CloudOptions {
            world_box: Some(Aabb::new([50.0, 50.0, 0.0], [60.0, 60.0, 1.0])),
            ..opts(4)
        };
        let e = read_las(&p, &nowhere).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Empty(_)), "{e}");
        assert!(
            e.to_string().contains("f.laz") && e.to_string().contains("6 (256 points)"),
            "{e}"
        );
    }

    #[test]
    fn voxels_become_leaves_with_upward_normals_on_flat_ground() {
        let p = tmp("g.las");
        let ground: Vec<_> = scene().into_iter().filter(|p| p.1 == 2).collect();
        write_las(&p, &ground).unwrap();
        let (c, _) = read_las(&p, &opts(5)).unwrap();
        let frame = crate::vox::aligned_frame(&c.bounds(), c.voxel_size()).unwrap();
        let o = octree_core::BuildOptions {
            depth: 14,
            frame: Some(frame),
            channels: octree_core::ChannelSpec {
                normal: Some(octree_core::NormalEncoding::F32x3),
                ..octree_core::ChannelSpec::default()
            },
            ..octree_core::BuildOptions::default()
        };
        let t = octree_core::build(&c, &o, &|_| {}).unwrap();
        assert_eq!(t.n_leaves() as usize, c.voxels());
        t.for_each_leaf(|cell, kind, _| {
            assert_eq!(cell.depth(), 5);
            assert!(kind.is_boundary());
        });
        let normals = t.channels().normal.as_ref().unwrap();
        let mut up = 0;
        for i in 0..t.n_leaves() as usize {
            if normals.get(i)[2] > 0.9 {
                up += 1;
            }
        }
        assert_eq!(up, c.voxels(), "flat ground faces up");
    }

    #[test]
    fn classification_is_conservative() {
        let p = tmp("c.las");
        write_las(&p, &scene()).unwrap();
        let (c, _) = read_las(&p, &opts(4)).unwrap();
        let occupied = |q: [f64; 3]| c.occupied([0, 1, 2].map(|a| ((q[a] - c.origin[a]) / c.voxel).floor() as i64));
        crate::testing::check_conservative(&c, occupied, 6, 3);
    }

    /// The header fields that made the decoders panic or allocate what the
    /// file declared (issue 38): each is a clear error naming the file and
    /// the field, before any decoder runs.
    #[test]
    fn declared_sizes_are_checked_against_the_file() {
        let las = tmp("ok.las");
        let laz = tmp("ok.laz");
        write_las(&las, &scene()).unwrap();
        write_las(&laz, &scene()).unwrap();
        let (plain, zipped) = (std::fs::read(&las).unwrap(), std::fs::read(&laz).unwrap());
        let u16_at = |b: &mut Vec<u8>, at: usize, v: u16| b[at..at + 2].copy_from_slice(&v.to_le_bytes());
        let u32_at = |b: &mut Vec<u8>, at: usize, v: u32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        let check = |name: &str, bytes: &[u8], want: &str| {
            let p = tmp(name);
            std::fs::write(&p, bytes).unwrap();
            let e = read_las(&p, &opts(4)).expect_err(name).to_string();
            assert!(e.contains(name) && e.contains(want), "{name}: {e}");
        };
        // The LASzip record's first item made 0xFFFF bytes long.
        let vlr = zipped.windows(14).position(|w| w == b"laszip encoded").unwrap() - 2;
        let mut b = zipped.clone();
        u16_at(&mut b, vlr + 54 + 36, 0xFFFF);
        check("item.laz", &b, "LASzip item 0");
        // A chunk table that claims 2^32 - 1 chunks.
        let data_at = u32::from_le_bytes(zipped[96..100].try_into().unwrap()) as usize;
        let table = i64::from_le_bytes(zipped[data_at..data_at + 8].try_into().unwrap()) as usize;
        let mut b = zipped.clone();
        u32_at(&mut b, table + 4, u32::MAX);
        check("chunks.laz", &b, "4294967295 chunks");
        // A point record length of 65535, compressed and not.
        for (name, src) in [("record.laz", &zipped), ("record.las", &plain)] {
            let mut b = src.clone();
            u16_at(&mut b, 105, 0xFFFF);
            check(name, &b, "65535");
        }
        // One point more than the uncompressed file holds.
        let mut b = plain.clone();
        let n = u32::from_le_bytes(plain[107..111].try_into().unwrap());
        u32_at(&mut b, 107, n + 1);
        check("count.las", &b, &format!("{} points", n + 1));
        // A zero x scale, a 1e300 y scale, a non-finite z offset.
        for (name, at, v, want) in [
            ("scale0.las", 131, 0.0, "x scale factor 0"),
            ("scalebig.las", 139, 1e300, "y scale factor 1e300"),
            ("offset.las", 171, f64::NAN, "z offset NaN"),
        ] {
            let mut b = plain.clone();
            b[at..at + 8].copy_from_slice(&f64::to_le_bytes(v));
            check(name, &b, want);
        }
        // A point far beyond any survey (scale and offset each allowed).
        let mut b = plain.clone();
        b[155..163].copy_from_slice(&f64::to_le_bytes(9e14));
        b[131..139].copy_from_slice(&f64::to_le_bytes(1e12));
        check("far.las", &b, "beyond 1e15");
        // The files themselves still read.
        assert!(read_las(&las, &opts(4)).is_ok() && read_las(&laz, &opts(4)).is_ok());
    }

    #[test]
    fn bad_files_are_errors_not_panics() {
        let p = tmp("t.laz");
        write_las(&p, &scene()).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let q = tmp("cut.laz");
        for cut in [0, 10, 100, 227, 400, bytes.len() / 2, bytes.len() - 3] {
            std::fs::write(&q, &bytes[..cut]).unwrap();
            let r = read_las(&q, &opts(4));
            assert!(r.is_err(), "cut at {cut}");
            assert!(r.unwrap_err().to_string().contains("cut.laz"));
        }
        let mut junk = bytes.clone();
        for (i, b) in junk.iter_mut().enumerate().skip(300) {
            *b = (i * 131 % 251) as u8;
        }
        std::fs::write(&q, &junk).unwrap();
        let _ = read_las(&q, &opts(4));
        std::fs::write(&q, b"LASFnot really").unwrap();
        assert!(read_las(&q, &opts(4)).is_err());
        assert!(matches!(
            read_las(&p, &opts(0)).unwrap_err().kind(),
            ErrorKind::Options(_)
        ));
    }
}
