//! MagicaVoxel `.vox` models (through the `dot_vox` crate) as a voxel
//! [`Solid`] whose voxels become the tree's leaves directly.
//!
//! A [`VoxModel`] is a dense grid of palette indices. Its world frame: one
//! voxel is `voxel_size` world units, the axes are MagicaVoxel's own
//! (right-handed, z up: a scene's camera takes `up: (0, 0, 1)`, as for the
//! city), and the lowest corner of the model's (or composed scene's) box
//! is the world origin. [`aligned_frame`] is the frame in which the cells at depth
//! `k = ceil(log2(largest side))` are exactly the voxels; the scene uses it,
//! and [`Solid::depth_limit`] stops subdividing at cells no larger than a
//! voxel, so nothing is voxelised twice: a filled voxel with an empty
//! neighbour (of its 26) is a boundary leaf, one with none is interior.
//!
//! Colours come from the file's palette (256 entries) as RGB; a scene that
//! asks for the `Palette` colour encoding stores them as one byte per leaf.
//! Normals come from the neighbourhood: the normalised sum of the unit
//! directions from the cell's centre to the centres of the empty voxels
//! among its neighbours (the 26 around one voxel; for a cell larger than a
//! voxel, every voxel within one voxel of it), so a voxel with one exposed
//! face points straight out of it and one on an edge or corner points
//! diagonally. When the empty neighbours cancel out (a one-voxel-thick
//! floor or wall open on both sides), the first exposed face in the order
//! +z, -z, +y, -y, +x, -x gives the normal: up first, as MagicaVoxel's z is
//! up and such plates are mostly seen from above.
//!
//! A file with a scene graph (`nTRN`/`nGRP`/`nSHP`) is composed as
//! MagicaVoxel shows it: each shape's model is placed by the product of the
//! transforms above it (first animation frame; rotations are the signed
//! permutations of `_r`, translations `_t` move the model's centre,
//! `floor(size / 2)`, as in MagicaVoxel and `ogt_vox`), hidden layers and
//! hidden nodes left out; voxels placed later win.
//!
//! Not here: materials (glass, emission), animation frames after the first,
//! the surface-plane channel (voxel faces are axis-aligned; the entry of the
//! cell is the hit).

use std::collections::HashMap;
use std::path::Path;

use octree_core::{Aabb, Class, Frame, ROOT_EDGE, Solid, Surface};

use crate::error::{Error, ErrorKind};

/// Largest grid accepted: 2^27 voxels (e.g. 512 x 512 x 512), so the
/// occupancy sums (4 bytes a voxel) stay under 600 MB.
pub const MAX_VOXELS: u64 = 1 << 27;

/// Largest `.vox` file read (MagicaVoxel writes at most a few hundred MB).
const MAX_FILE_BYTES: u64 = 1 << 30;

/// A voxel model: a dense grid of palette entries.
///
/// Invariant: `cells.len() == dims[0] * dims[1] * dims[2]` (x fastest, then
/// y, then z), at least one cell is filled, `sums` is the 3D prefix sum of
/// the filled cells with `(dims + 1)` entries per axis, `voxel_size` is
/// finite and positive.
#[derive(Clone, Debug)]
pub struct VoxModel {
    dims: [usize; 3],
    /// 0 = empty, else 1 + the palette index.
    cells: Vec<u8>,
    sums: Vec<u32>,
    palette: [[u8; 3]; 256],
    voxel_size: f64,
    filled: u64,
}

/// Which part of a `.vox` file to read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VoxSelect {
    /// The scene graph when the file has one (every visible shape placed by
    /// its transforms), else its only model.
    #[default]
    Scene,
    /// Model `n` (0-based, in file order) alone, untransformed.
    Model(usize),
}

/// Read a `.vox` file: `select` picks the model (or the composed scene),
/// `voxel_size` is one voxel's world edge.
///
/// # Errors
/// `Io` naming the file; `Format` for bytes `dot_vox` cannot parse, a chunk
/// whose sizes or counts do not fit it (checked before `dot_vox` reads the
/// file: it would drop a model or change colours without a word), or a
/// scene graph that is broken (a missing node, a cycle, a bad rotation);
/// `Options` for a model index past the file's models, several models
/// without a scene graph and no index, a voxel size that is not finite and
/// positive, or a composed grid larger than [`MAX_VOXELS`]; `Empty` for a
/// model (or scene) without voxels.
pub fn read_vox(path: impl AsRef<Path>, select: VoxSelect, voxel_size: f64) -> Result<VoxModel, Error> {
    let path = path.as_ref();
    let err = |k| Error::file(path, k);
    let bytes = crate::error::read_maybe_gz_at_most(path, MAX_FILE_BYTES + 1)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(err(ErrorKind::Options(format!(
            "the file is larger than {MAX_FILE_BYTES} bytes"
        ))));
    }
    parse_vox(&bytes, select, voxel_size).map_err(err)
}

/// [`read_vox`] on bytes in memory; errors as there, without the file name.
///
/// # Errors
/// As [`read_vox`].
pub fn parse_vox(bytes: &[u8], select: VoxSelect, voxel_size: f64) -> Result<VoxModel, ErrorKind> {
    if !(voxel_size.is_finite() && voxel_size > 0.0) {
        return Err(ErrorKind::Options(format!(
            "voxel size {voxel_size} must be finite and > 0"
        )));
    }
    if bytes.len() < 8 || &bytes[..4] != b"VOX " {
        return Err(ErrorKind::Format(
            "the file does not start with the magic \"VOX \"".into(),
        ));
    }
    check_chunks(bytes)?;
    let data = dot_vox::load_bytes(bytes).map_err(|m| ErrorKind::Format(format!("dot_vox: {m}")))?;
    let mut palette = [[128u8; 3]; 256];
    for (p, c) in palette.iter_mut().zip(&data.palette) {
        *p = [c.r, c.g, c.b];
    }
    if data.models.is_empty() {
        return Err(ErrorKind::Empty("the file holds no model (no SIZE/XYZI chunks)".into()));
    }
    // Placed voxels: position in MagicaVoxel axes and 1 + palette index.
    let mut placed: Vec<([i64; 3], u8)> = Vec::new();
    let what = match select {
        VoxSelect::Model(n) => {
            let m = data.models.get(n).ok_or_else(|| {
                ErrorKind::Options(format!(
                    "model {n} does not exist: the file has {} model(s), 0..={}",
                    data.models.len(),
                    data.models.len() - 1
                ))
            })?;
            place_model(m, n, &Placement::IDENTITY, false, &mut placed)?;
            format!("model {n}")
        }
        VoxSelect::Scene if !data.scenes.is_empty() => {
            let mut seen = 0usize;
            walk_scene(&data, 0, &Placement::IDENTITY, 0, &mut seen, &mut placed)?;
            "the scene graph".to_string()
        }
        VoxSelect::Scene => {
            if data.models.len() > 1 {
                return Err(ErrorKind::Options(format!(
                    "the file has {} models and no scene graph: choose one with `model`",
                    data.models.len()
                )));
            }
            place_model(&data.models[0], 0, &Placement::IDENTITY, false, &mut placed)?;
            "model 0".to_string()
        }
    };
    if placed.is_empty() {
        return Err(ErrorKind::Empty(format!("{what} has no voxels")));
    }
    VoxModel::from_placed(&placed, palette, voxel_size)
}

/// The chunk structure of a `.vox` file checked before `dot_vox` reads it:
/// every chunk's content and children lie inside its parent, and the
/// chunks `dot_vox` interprets hold exactly what their counts say (`SIZE` 12
/// bytes, `XYZI` 4 + 4 per voxel, `RGBA` 1024, the scene graph's
/// dictionaries, frames, children and models inside their chunk). `dot_vox`
/// otherwise drops a model or changes colours without a word when a count
/// or a size is wrong. Each failure names the chunk, its offset and the
/// count.
fn check_chunks(bytes: &[u8]) -> Result<(), ErrorKind> {
    let bad = |m: String| ErrorKind::Format(m);
    let i32_at = |at: usize| -> Option<i64> {
        bytes
            .get(at..at + 4)
            .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64)
    };
    // The chunks in `[at, end)`.
    fn chunks(bytes: &[u8], mut at: usize, end: usize, i32_at: &dyn Fn(usize) -> Option<i64>) -> Result<(), ErrorKind> {
        while at < end {
            let id = bytes.get(at..at + 4).ok_or_else(|| ErrorKind::Truncated {
                what: format!("the chunk header at byte {at}"),
            })?;
            let name = String::from_utf8_lossy(id).into_owned();
            let (Some(n), Some(m)) = (i32_at(at + 4), i32_at(at + 8)) else {
                return Err(ErrorKind::Truncated {
                    what: format!("chunk {name} at byte {at}: its sizes"),
                });
            };
            let body = at + 12;
            let fits = n >= 0 && m >= 0 && (body as i64 + n + m) <= end as i64;
            if !fits {
                return Err(ErrorKind::Format(format!(
                    "chunk {name} at byte {at} declares {n} content and {m} children bytes; its parent has {} left",
                    end as i64 - body as i64
                )));
            }
            let (n, m) = (n as usize, m as usize);
            content(&name, at, &bytes[body..body + n], i32_at, body)?;
            chunks(bytes, body + n, body + n + m, i32_at)?;
            at = body + n + m;
        }
        Ok(())
    }
    // What a chunk's content must hold, for the chunks `dot_vox` reads.
    fn content(
        name: &str,
        at: usize,
        c: &[u8],
        i32_at: &dyn Fn(usize) -> Option<i64>,
        base: usize,
    ) -> Result<(), ErrorKind> {
        let wrong = |what: String| ErrorKind::Format(format!("chunk {name} at byte {at}: {what}"));
        let int = |k: usize| -> Result<i64, ErrorKind> {
            if k + 4 > c.len() {
                return Err(wrong(format!(
                    "it ends before byte {k} of its {} content bytes",
                    c.len()
                )));
            }
            Ok(i32_at(base + k).expect("inside the content"))
        };
        // A count of things each at least `least` bytes long, at `k`.
        let count = |k: usize, least: usize, what: &str| -> Result<usize, ErrorKind> {
            let v = int(k)?;
            if v < 0 || (v as usize).saturating_mul(least) > c.len() - (k + 4) {
                return Err(wrong(format!("{what} {v} do not fit in {} content bytes", c.len())));
            }
            Ok(v as usize)
        };
        // A dictionary at `k`; the offset after it.
        let dict = |mut k: usize| -> Result<usize, ErrorKind> {
            let pairs = count(k, 8, "dictionary entries")?;
            k += 4;
            for _ in 0..2 * pairs {
                let len = count(k, 1, "string bytes")?;
                k += 4 + len;
            }
            Ok(k)
        };
        match name {
            "SIZE" if c.len() != 12 => Err(wrong(format!("{} bytes, not 12", c.len()))),
            "XYZI" => {
                let v = int(0)?;
                if v < 0 || 4 + 4 * v as usize != c.len() {
                    return Err(wrong(format!(
                        "{v} voxels in {} content bytes (4 + 4 a voxel)",
                        c.len()
                    )));
                }
                Ok(())
            }
            "RGBA" if c.len() != 1024 => Err(wrong(format!("{} bytes, not 1024", c.len()))),
            "nTRN" => {
                let mut k = dict(4)?;
                k += 12;
                let frames = count(k, 4, "frames")?;
                k += 4;
                for _ in 0..frames {
                    k = dict(k)?;
                }
                (k <= c.len())
                    .then_some(())
                    .ok_or_else(|| wrong("its frames run past it".into()))
            }
            "nGRP" => {
                let k = dict(4)?;
                let children = count(k, 4, "children")?;
                (k + 4 + 4 * children <= c.len())
                    .then_some(())
                    .ok_or_else(|| wrong("its children run past it".into()))
            }
            "nSHP" => {
                let mut k = dict(4)?;
                let models = count(k, 8, "models")?;
                k += 4;
                for _ in 0..models {
                    k = dict(k + 4)?;
                }
                (k <= c.len())
                    .then_some(())
                    .ok_or_else(|| wrong("its models run past it".into()))
            }
            "MATL" | "LAYR" => dict(4).map(|_| ()),
            _ => Ok(()),
        }
    }
    if bytes.len() < 8 {
        return Err(ErrorKind::Truncated {
            what: "the file header".into(),
        });
    }
    chunks(bytes, 8, bytes.len(), &i32_at).map_err(|e| match e {
        ErrorKind::Format(m) => bad(m),
        e => e,
    })
}

/// A rigid placement: `p -> rot * p + shift`, `rot` a signed permutation.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Placement {
    rot: [[i64; 3]; 3],
    shift: [i64; 3],
}

impl Placement {
    const IDENTITY: Placement = Placement {
        rot: [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        shift: [0; 3],
    };

    /// `self` after `inner` (inner applied first).
    fn then(&self, inner: &Placement) -> Placement {
        let mut rot = [[0i64; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                rot[r][c] = (0..3).map(|k| self.rot[r][k] * inner.rot[k][c]).sum();
            }
        }
        let s = self.apply2(inner.shift.map(|v| 2 * v));
        Placement {
            rot,
            shift: s.map(|v| v / 2),
        }
    }

    /// `rot * p + 2 * shift` for a point given at twice its coordinates.
    fn apply2(&self, p2: [i64; 3]) -> [i64; 3] {
        [0, 1, 2].map(|r| (0..3).map(|k| self.rot[r][k] * p2[k]).sum::<i64>() + 2 * self.shift[r])
    }
}

/// The rotation of a `_r` attribute: bits 0-1 and 2-3 the column of the
/// non-zero entry of rows 1 and 2 (row 3 takes the remaining one), bits
/// 4-6 the rows' signs. Parsed here rather than by `dot_vox`, which panics
/// on a bad byte.
fn rotation(s: &str) -> Result<[[i64; 3]; 3], ErrorKind> {
    let b: u8 = s
        .trim()
        .parse()
        .map_err(|_| ErrorKind::Format(format!("rotation `_r` {s:?} is not a byte")))?;
    let (c1, c2) = ((b & 3) as usize, ((b >> 2) & 3) as usize);
    if c1 == 3 || c2 == 3 || c1 == c2 {
        return Err(ErrorKind::Format(format!(
            "rotation `_r` {b} is not a signed permutation (columns {c1} and {c2})"
        )));
    }
    let c3 = 3 - c1 - c2;
    let mut r = [[0i64; 3]; 3];
    for (row, col) in [c1, c2, c3].into_iter().enumerate() {
        r[row][col] = if b & (1 << (4 + row)) != 0 { -1 } else { 1 };
    }
    Ok(r)
}

fn translation(s: &str) -> Result<[i64; 3], ErrorKind> {
    let v: Vec<i64> = s
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| ErrorKind::Format(format!("translation `_t` {s:?} is not three integers")))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.abs() <= 1 << 24) => Ok([x, y, z]),
        _ => Err(ErrorKind::Format(format!(
            "translation `_t` {s:?} is not three integers within +-2^24"
        ))),
    }
}

/// Scene-graph nesting allowed (MagicaVoxel writes 3 levels per shape).
const MAX_SCENE_DEPTH: usize = 64;

fn walk_scene(
    data: &dot_vox::DotVoxData,
    id: u32,
    at: &Placement,
    depth: usize,
    seen: &mut usize,
    out: &mut Vec<([i64; 3], u8)>,
) -> Result<(), ErrorKind> {
    use dot_vox::SceneNode;
    *seen += 1;
    if depth > MAX_SCENE_DEPTH || *seen > 1 << 20 {
        return Err(ErrorKind::Format(format!(
            "the scene graph nests deeper than {MAX_SCENE_DEPTH} nodes or has a cycle (at node {id})"
        )));
    }
    let node = data.scenes.get(id as usize).ok_or_else(|| {
        ErrorKind::Format(format!(
            "the scene graph refers to node {id}, but it has {} nodes",
            data.scenes.len()
        ))
    })?;
    let hidden = |a: &dot_vox::Dict| a.get("_hidden").is_some_and(|v| v.trim() == "1");
    match node {
        SceneNode::Transform {
            attributes,
            frames,
            child,
            layer_id,
        } => {
            let layer_hidden = data.layers.get(*layer_id as usize).is_some_and(|l| l.hidden());
            if hidden(attributes) || layer_hidden {
                return Ok(());
            }
            let mut local = Placement::IDENTITY;
            if let Some(f) = frames.first() {
                if let Some(r) = f.attributes.get("_r") {
                    local.rot = rotation(r)?;
                }
                if let Some(t) = f.attributes.get("_t") {
                    local.shift = translation(t)?;
                }
            }
            walk_scene(data, *child, &at.then(&local), depth + 1, seen, out)
        }
        SceneNode::Group { attributes, children } => {
            if hidden(attributes) {
                return Ok(());
            }
            for &c in children {
                walk_scene(data, c, at, depth + 1, seen, out)?;
            }
            Ok(())
        }
        SceneNode::Shape { attributes, models } => {
            if hidden(attributes) {
                return Ok(());
            }
            for m in models {
                let n = m.model_id as usize;
                let model = data.models.get(n).ok_or_else(|| {
                    ErrorKind::Format(format!(
                        "a shape node refers to model {n}, but the file has {} model(s)",
                        data.models.len()
                    ))
                })?;
                place_model(model, n, at, true, out)?;
            }
            Ok(())
        }
    }
}

/// Append the voxels of model `n` placed by `at`; `centred` moves the
/// model's centre `floor(size / 2)` to the origin first (the scene graph's
/// convention), using voxel centres so that a rotation maps voxels onto
/// voxels.
fn place_model(
    m: &dot_vox::Model,
    n: usize,
    at: &Placement,
    centred: bool,
    out: &mut Vec<([i64; 3], u8)>,
) -> Result<(), ErrorKind> {
    let size = [m.size.x, m.size.y, m.size.z].map(i64::from);
    if size.iter().any(|&s| s > 256) {
        return Err(ErrorKind::Format(format!(
            "model {n} has size {size:?}: MagicaVoxel models are at most 256 a side"
        )));
    }
    if out.len() + m.voxels.len() > MAX_VOXELS as usize {
        return Err(ErrorKind::Options(format!("more than {MAX_VOXELS} voxels in all")));
    }
    let pivot = if centred { size.map(|s| s / 2) } else { [0; 3] };
    for v in &m.voxels {
        let p = [v.x, v.y, v.z].map(i64::from);
        if (0..3).any(|a| p[a] >= size[a]) {
            return Err(ErrorKind::Format(format!(
                "model {n}: voxel {p:?} lies outside the model's size {size:?}"
            )));
        }
        // Twice the centre, relative to the pivot: odd coordinates.
        let c2 = [0, 1, 2].map(|a| 2 * (p[a] - pivot[a]) + 1);
        let w2 = at.apply2(c2);
        // The voxel whose centre that is.
        let q = w2.map(|c| (c - 1).div_euclid(2));
        out.push((q, v.i.saturating_add(1)));
    }
    Ok(())
}

impl VoxModel {
    /// A model from voxels at MagicaVoxel positions with `1 + palette
    /// index`; later voxels win at the same position.
    fn from_placed(placed: &[([i64; 3], u8)], palette: [[u8; 3]; 256], voxel_size: f64) -> Result<VoxModel, ErrorKind> {
        let mut lo = [i64::MAX; 3];
        let mut hi = [i64::MIN; 3];
        for (p, _) in placed {
            let w = *p;
            for a in 0..3 {
                lo[a] = lo[a].min(w[a]);
                hi[a] = hi[a].max(w[a]);
            }
        }
        let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
        let n = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        let sums_n = (dims[0] + 1).saturating_mul(dims[1] + 1).saturating_mul(dims[2] + 1);
        if n > MAX_VOXELS || sums_n > 2 * MAX_VOXELS {
            return Err(ErrorKind::Options(format!(
                "the model spans {} x {} x {} voxels, more than {MAX_VOXELS} in all",
                dims[0], dims[1], dims[2]
            )));
        }
        let dims = dims.map(|d| d as usize);
        let mut cells = vec![0u8; n as usize];
        for (p, c) in placed {
            let w = *p;
            let i = [0, 1, 2].map(|a| (w[a] - lo[a]) as usize);
            cells[i[0] + dims[0] * (i[1] + dims[1] * i[2])] = *c;
        }
        Ok(VoxModel::from_cells(dims, cells, palette, voxel_size))
    }

    /// A model from a dense grid (x fastest), 0 = empty, else
    /// 1 + palette index.
    ///
    /// # Panics
    /// If `cells.len()` is not the product of `dims`, or nothing is filled.
    fn from_cells(dims: [usize; 3], cells: Vec<u8>, palette: [[u8; 3]; 256], voxel_size: f64) -> VoxModel {
        assert_eq!(cells.len(), dims[0] * dims[1] * dims[2]);
        let (sx, sy) = (dims[0] + 1, (dims[0] + 1) * (dims[1] + 1));
        let mut sums = vec![0u32; sy * (dims[2] + 1)];
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let v = u32::from(cells[x + dims[0] * (y + dims[1] * z)] != 0);
                    let at = |x: usize, y: usize, z: usize| x + sx * y + sy * z;
                    sums[at(x + 1, y + 1, z + 1)] =
                        v + sums[at(x, y + 1, z + 1)] + sums[at(x + 1, y, z + 1)] + sums[at(x + 1, y + 1, z)]
                            - sums[at(x, y, z + 1)]
                            - sums[at(x, y + 1, z)]
                            - sums[at(x + 1, y, z)]
                            + sums[at(x, y, z)];
                }
            }
        }
        let filled = u64::from(sums[sums.len() - 1]);
        assert!(filled > 0, "a model has at least one voxel");
        VoxModel {
            dims,
            cells,
            sums,
            palette,
            voxel_size,
            filled,
        }
    }

    /// Voxels per world axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Filled voxels.
    pub fn filled(&self) -> u64 {
        self.filled
    }

    /// One voxel's world edge.
    pub fn voxel_size(&self) -> f64 {
        self.voxel_size
    }

    /// The depth at which one voxel is one cell of [`aligned_frame`].
    pub fn depth(&self) -> u8 {
        depth_for(*self.dims.iter().max().expect("three axes"))
    }

    /// The palette index (0..=255) of voxel `i`, `None` when
    /// it is empty or outside the grid.
    pub fn voxel(&self, i: [i64; 3]) -> Option<u8> {
        if (0..3).any(|a| i[a] < 0 || i[a] >= self.dims[a] as i64) {
            return None;
        }
        let c = self.cells[i[0] as usize + self.dims[0] * (i[1] as usize + self.dims[1] * i[2] as usize)];
        c.checked_sub(1)
    }

    /// Filled voxels in `lo..hi` (half-open, clamped to the grid).
    fn count(&self, lo: [i64; 3], hi: [i64; 3]) -> u64 {
        let lo = [0, 1, 2].map(|a| lo[a].clamp(0, self.dims[a] as i64) as usize);
        let hi = [0, 1, 2].map(|a| hi[a].clamp(0, self.dims[a] as i64) as usize);
        if (0..3).any(|a| lo[a] >= hi[a]) {
            return 0;
        }
        let (sx, sy) = (self.dims[0] + 1, (self.dims[0] + 1) * (self.dims[1] + 1));
        let s = |x: usize, y: usize, z: usize| i64::from(self.sums[x + sx * y + sy * z]);
        let v = s(hi[0], hi[1], hi[2]) - s(lo[0], hi[1], hi[2]) - s(hi[0], lo[1], hi[2]) - s(hi[0], hi[1], lo[2])
            + s(lo[0], lo[1], hi[2])
            + s(lo[0], hi[1], lo[2])
            + s(hi[0], lo[1], lo[2])
            - s(lo[0], lo[1], lo[2]);
        v as u64
    }

    /// The box in voxel units, corners snapped to whole voxels within
    /// 1e-7 of one (cell corners of the aligned frame are exact; this only
    /// absorbs rounding elsewhere).
    fn voxel_box(&self, b: &Aabb) -> ([f64; 3], [f64; 3]) {
        let snap = |v: f64| {
            let r = v.round();
            if (v - r).abs() < 1e-7 { r } else { v }
        };
        (
            b.min.map(|v| snap(v / self.voxel_size)),
            b.max.map(|v| snap(v / self.voxel_size)),
        )
    }
}

/// The depth at which a cube of `2^depth` voxels holds `side` voxels.
fn depth_for(side: usize) -> u8 {
    (usize::BITS - side.max(2).saturating_sub(1).leading_zeros()) as u8
}

/// The frame in which the cells at depth `k` (the smallest with `2^k` at
/// least the largest side of `bounds` in voxels) are exactly the voxels of a
/// model with these bounds, its lowest corner on a voxel corner: the model
/// is centred in the root cube by whole voxels. `None` when `bounds` is not
/// a box of whole voxels of a finite positive size, or the model needs more
/// than [`octree_core::MAX_DEPTH`] levels.
pub fn aligned_frame(bounds: &Aabb, voxel_size: f64) -> Option<Frame> {
    if !(voxel_size.is_finite() && voxel_size > 0.0) {
        return None;
    }
    let n = [0, 1, 2].map(|a| ((bounds.max[a] - bounds.min[a]) / voxel_size).round());
    if n.iter().any(|&v| !(v >= 1.0 && v <= f64::from(ROOT_EDGE))) {
        return None;
    }
    let k = depth_for(n.iter().cloned().fold(0.0, f64::max) as usize);
    if k > octree_core::MAX_DEPTH {
        return None;
    }
    let side = f64::from(1u32 << k);
    let offset = [0, 1, 2].map(|a| bounds.min[a] - ((side - n[a]) / 2.0).floor() * voxel_size);
    Frame::new(f64::from(ROOT_EDGE) / (side * voxel_size), offset)
}

impl Solid for VoxModel {
    fn bounds(&self) -> Aabb {
        Aabb::new([0.0; 3], self.dims.map(|d| d as f64 * self.voxel_size))
    }

    fn classify(&self, b: &Aabb) -> Class {
        let (lo, hi) = self.voxel_box(b);
        // Voxels whose open interior meets the closed box.
        let meet_lo = lo.map(|v| v.floor() as i64);
        let meet_hi = hi.map(|v| v.ceil() as i64);
        let meet_hi = [0, 1, 2].map(|a| meet_hi[a].max(meet_lo[a] + 1));
        if self.count(meet_lo, meet_hi) == 0 {
            return Class::Outside;
        }
        // Voxels the closed box touches (also at a face, edge or corner):
        // all filled, and inside the grid, means no surface is touched.
        let touch_lo = lo.map(|v| v.ceil() as i64 - 1);
        let touch_hi = hi.map(|v| v.floor() as i64 + 1);
        let in_grid = (0..3).all(|a| touch_lo[a] >= 0 && touch_hi[a] <= self.dims[a] as i64);
        if in_grid {
            let vol = (0..3).map(|a| (touch_hi[a] - touch_lo[a]) as u64).product::<u64>();
            if self.count(touch_lo, touch_hi) == vol {
                return Class::Inside;
            }
        }
        Class::Boundary
    }

    fn surface(&self, b: &Aabb) -> Surface {
        let (lo, hi) = self.voxel_box(b);
        let lo_i = lo.map(|v| v.floor() as i64);
        let hi_i = [0, 1, 2].map(|a| (hi[a].ceil() as i64).max(lo_i[a] + 1));
        let centre = [0, 1, 2].map(|a| (lo[a] + hi[a]) * 0.5);
        // Colour: the most frequent palette entry among the filled voxels
        // of the cell (the voxel's own for a one-voxel cell).
        let mut hist = [0u32; 256];
        let mut any = false;
        for z in lo_i[2]..hi_i[2] {
            for y in lo_i[1]..hi_i[1] {
                for x in lo_i[0]..hi_i[0] {
                    if let Some(c) = self.voxel([x, y, z]) {
                        hist[c as usize] += 1;
                        any = true;
                    }
                }
            }
        }
        let best = (0..256).max_by_key(|&i| (hist[i], std::cmp::Reverse(i))).unwrap_or(0);
        let colour = if any { self.palette[best] } else { [128; 3] };
        // Normal: towards the empty voxels within one voxel of the cell.
        let mut n = [0.0f64; 3];
        for z in lo_i[2] - 1..hi_i[2] + 1 {
            for y in lo_i[1] - 1..hi_i[1] + 1 {
                for x in lo_i[0] - 1..hi_i[0] + 1 {
                    if self.voxel([x, y, z]).is_none() {
                        let d = [x, y, z].map(|c| c as f64 + 0.5);
                        let d = [0, 1, 2].map(|a| d[a] - centre[a]);
                        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        if l > 1e-9 {
                            for a in 0..3 {
                                n[a] += d[a] / l;
                            }
                        }
                    }
                }
            }
        }
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let normal = if len > 1e-6 {
            n.map(|c| (c / len) as f32)
        } else {
            self.exposed_face(lo_i, hi_i)
        };
        Surface { normal, colour }
    }

    fn depth_limit(&self, b: &Aabb) -> Option<u8> {
        // Stop at cells no larger than a voxel (in the aligned frame: the
        // voxels themselves).
        (b.max[0] - b.min[0] <= self.voxel_size * (1.0 + 1e-9)).then_some(0)
    }
}

impl VoxModel {
    /// The first face of the box `lo..hi` (voxels) with an empty voxel just
    /// outside it, in the order +z, -z, +y, -y, +x, -x; +z when none.
    fn exposed_face(&self, lo: [i64; 3], hi: [i64; 3]) -> [f32; 3] {
        for a in [2, 1, 0] {
            for (sign, plane) in [(1.0f32, hi[a]), (-1.0, lo[a] - 1)] {
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                let mut open = false;
                'scan: for u in lo[b]..hi[b] {
                    for v in lo[c]..hi[c] {
                        let mut p = [0i64; 3];
                        p[a] = plane;
                        p[b] = u;
                        p[c] = v;
                        if self.voxel(p).is_none() {
                            open = true;
                            break 'scan;
                        }
                    }
                }
                if open {
                    let mut n = [0.0f32; 3];
                    n[a] = sign;
                    return n;
                }
            }
        }
        [0.0, 0.0, 1.0]
    }
}

/// A `.vox` file of one model in memory, for tests and fixtures: `voxels`
/// are `(x, y, z, palette index)` in MagicaVoxel axes (z up), `palette` the
/// 256 RGBA entries (MagicaVoxel's default when `None`).
///
/// # Errors
/// What writing to memory can report (nothing in practice).
pub fn write_vox_bytes(
    size: [u32; 3],
    voxels: &[[u8; 4]],
    palette: Option<&[[u8; 4]; 256]>,
) -> std::io::Result<Vec<u8>> {
    let palette = match palette {
        Some(p) => p
            .iter()
            .map(|c| dot_vox::Color {
                r: c[0],
                g: c[1],
                b: c[2],
                a: c[3],
            })
            .collect(),
        None => dot_vox::DEFAULT_PALETTE.to_vec(),
    };
    let data = dot_vox::DotVoxData {
        version: 150,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![dot_vox::Model {
            size: dot_vox::Size {
                x: size[0],
                y: size[1],
                z: size[2],
            },
            voxels: voxels
                .iter()
                .map(|v| dot_vox::Voxel {
                    x: v[0],
                    y: v[1],
                    z: v[2],
                    i: v[3],
                })
                .collect(),
        }],
        palette,
        materials: Vec::new(),
        scenes: Vec::new(),
        layers: Vec::new(),
    };
    let mut out = Vec::new();
    data.write_vox(&mut out)?;
    Ok(out)
}

/// Count of each palette index in a model (for checks and reports).
pub fn palette_histogram(m: &VoxModel) -> HashMap<u8, u64> {
    let mut h = HashMap::new();
    for &c in &m.cells {
        if let Some(i) = c.checked_sub(1) {
            *h.entry(i).or_insert(0) += 1;
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, Form, NodeKind};

    fn palette() -> [[u8; 4]; 256] {
        let mut p = [[0u8; 4]; 256];
        for (i, c) in p.iter_mut().enumerate() {
            *c = [i as u8, 255 - i as u8, (i * 7) as u8, 255];
        }
        p
    }

    /// A 4 x 3 x 2 block (x, y, z in vox axes) with a colour per layer.
    fn block() -> Vec<u8> {
        let mut v = Vec::new();
        for x in 0..4u8 {
            for y in 0..3u8 {
                for z in 0..2u8 {
                    v.push([x, y, z, 10 + z]);
                }
            }
        }
        write_vox_bytes([4, 3, 2], &v, Some(&palette())).unwrap()
    }

    #[test]
    fn reads_a_block_with_palette_colours() {
        let m = parse_vox(&block(), VoxSelect::Scene, 1.0).unwrap();
        assert_eq!(m.dims(), [4, 3, 2]);
        assert_eq!(m.filled(), 24);
        // Palette indices as dot_vox holds them (the file's minus one).
        assert_eq!(m.voxel([0, 0, 0]), Some(10));
        assert_eq!(m.voxel([0, 0, 1]), Some(11));
        assert_eq!(m.voxel([4, 0, 0]), None);
        assert_eq!(m.depth(), 2);
    }

    #[test]
    fn every_voxel_is_one_leaf_with_its_colour_and_an_outward_normal() {
        let m = parse_vox(&block(), VoxSelect::Scene, 0.5).unwrap();
        let frame = aligned_frame(&m.bounds(), m.voxel_size()).unwrap();
        let opts = BuildOptions {
            depth: 9,
            form: Form::Volume,
            channels: ChannelSpec {
                normal: Some(octree_core::NormalEncoding::F32x3),
                colour: Some(ColourEncoding::Palette),
                ..ChannelSpec::default()
            },
            frame: Some(frame),
            margin: 0.0,
            threads: 1,
        };
        let t = octree_core::build(&m, &opts, &|_| {}).unwrap();
        // 4 x 3 x 2 voxels, all on the surface: 24 boundary leaves at depth 2.
        let mut n = 0;
        t.for_each_leaf(|cell, kind, i| {
            assert_eq!(cell.depth(), 2);
            assert_eq!(kind, NodeKind::BoundaryVoxel);
            let w = frame.cell_to_world(&cell);
            let v = [0, 1, 2].map(|a| (w.min[a] / 0.5).round() as i64);
            let c = m.voxel(v).expect("a leaf is a filled voxel");
            assert_eq!(
                t.channels().colour.as_ref().unwrap().get(i as usize),
                m.palette[c as usize]
            );
            let nrm = t.channels().normal.as_ref().unwrap().get(i as usize);
            // The normal points out of the block: towards the side the voxel is on.
            let mid = [2.0, 1.5, 1.0];
            let out = [0, 1, 2].map(|a| v[a] as f64 + 0.5 - mid[a]);
            let dot: f64 = (0..3).map(|a| out[a] * f64::from(nrm[a])).sum();
            assert!(dot > 0.0, "voxel {v:?} normal {nrm:?}");
            n += 1;
        });
        assert_eq!(n, 24);
        assert!(matches!(
            t.channels().colour,
            Some(octree_core::Colours::Palette { .. })
        ));
    }

    #[test]
    fn interior_voxels_are_interior_leaves() {
        let mut v = Vec::new();
        for x in 0..5u8 {
            for y in 0..5u8 {
                for z in 0..5u8 {
                    v.push([x, y, z, 1]);
                }
            }
        }
        let m = parse_vox(&write_vox_bytes([5, 5, 5], &v, None).unwrap(), VoxSelect::Scene, 1.0).unwrap();
        let frame = aligned_frame(&m.bounds(), 1.0).unwrap();
        let opts = BuildOptions {
            depth: 14,
            form: Form::Volume,
            frame: Some(frame),
            ..BuildOptions::default()
        };
        let t = octree_core::build(&m, &opts, &|_| {}).unwrap();
        let k = t.kind_counts();
        // 125 voxels: the 27 inner ones interior (some merged into terms), 98 on the surface.
        let mut boundary = 0;
        let mut interior_voxels = 0u64;
        t.for_each_leaf(|cell, kind, _| {
            let e = 1u64 << (3 * (3 - cell.depth() as u32));
            if kind.is_boundary() {
                boundary += 1;
                assert_eq!(cell.depth(), 3);
            } else {
                interior_voxels += e;
            }
        });
        assert_eq!(boundary, 98, "{k:?}");
        assert_eq!(interior_voxels, 27);
    }

    #[test]
    fn a_one_voxel_plate_faces_up() {
        let v: Vec<[u8; 4]> = (0..4u8).flat_map(|x| (0..4u8).map(move |y| [x, y, 0, 1])).collect();
        let m = parse_vox(&write_vox_bytes([4, 4, 1], &v, None).unwrap(), VoxSelect::Scene, 1.0).unwrap();
        // An inner voxel: open above and below only.
        let s = m.surface(&Aabb::new([1.0, 1.0, 0.0], [2.0, 2.0, 1.0]));
        assert_eq!(s.normal, [0.0, 0.0, 1.0]);
    }

    #[test]
    fn classification_is_conservative_in_any_frame() {
        let m = parse_vox(&block(), VoxSelect::Scene, 1.0).unwrap();
        let inside = |p: [f64; 3]| m.voxel(p.map(|c| c.floor() as i64)).is_some();
        crate::testing::check_conservative(&m, inside, 6, 3);
    }

    #[test]
    fn aligned_frame_puts_voxel_corners_on_cell_corners() {
        let b = Aabb::new([0.0; 3], [3.0, 5.0, 2.0]);
        let f = aligned_frame(&b, 0.25).unwrap();
        // 12 x 20 x 8 voxels: depth 5 (32), centred by whole voxels.
        let cell = octree_core::CellBox::from_cell([10, 6, 12], 5).unwrap();
        let w = f.cell_to_world(&cell);
        assert_eq!(w.min, [0.0, 0.0, 0.0]);
        assert_eq!(w.max, [0.25, 0.25, 0.25]);
        assert!(aligned_frame(&b, f64::NAN).is_none());
    }

    #[test]
    fn scene_graph_places_and_rotates_models() {
        use dot_vox::{Dict, SceneNode, ShapeModel};
        let mut data = dot_vox::load_bytes(&block()).unwrap();
        let shape = |id| SceneNode::Shape {
            attributes: Dict::new(),
            models: vec![ShapeModel {
                model_id: id,
                attributes: Dict::new(),
            }],
        };
        let tr = |child, r: Option<&str>, t: &str| {
            let mut f = Dict::new();
            f.insert("_t".into(), t.into());
            if let Some(r) = r {
                f.insert("_r".into(), r.into());
            }
            SceneNode::Transform {
                attributes: Dict::new(),
                frames: vec![dot_vox::Frame::new(f)],
                child,
                layer_id: u32::MAX,
            }
        };
        // Two copies: one as is at x = 0, one rotated 90 degrees about z at x = 10.
        // _r = 1 | 0<<2 | signs 0b010<<4 = row 2 negative: rows (0,1,0), (-1,0,0), (0,0,1).
        data.scenes = vec![
            tr(1, None, "0 0 0"),
            SceneNode::Group {
                attributes: Dict::new(),
                children: vec![2, 4],
            },
            tr(3, None, "0 0 0"),
            shape(0),
            tr(5, Some(&(1 | (1 << 5)).to_string()), "10 0 0"),
            shape(0),
        ];
        let mut bytes = Vec::new();
        data.write_vox(&mut bytes).unwrap();
        let m = parse_vox(&bytes, VoxSelect::Scene, 1.0).unwrap();
        assert_eq!(m.filled(), 48);
        let alone = parse_vox(&bytes, VoxSelect::Model(0), 1.0).unwrap();
        assert_eq!(alone.dims(), [4, 3, 2]);
        assert_eq!(m.dims()[2], 2, "heights agree");
        // Copy 1 spans y -1..=1; the rotated copy's y is minus its old x: -2..=1.
        assert_eq!(m.dims()[1], 4);
        // Copy 1 spans x -2..=1, copy 2 (old y about its pivot 1) 9..=11.
        assert_eq!(m.dims()[0], 14);
    }

    #[test]
    fn bad_files_are_errors_not_panics() {
        let good = block();
        for cut in [0, 3, 8, 12, 20, good.len() / 2, good.len() - 1] {
            let r = parse_vox(&good[..cut], VoxSelect::Scene, 1.0);
            assert!(r.is_err(), "cut at {cut}");
        }
        let mut garbage = good.clone();
        for (i, b) in garbage.iter_mut().enumerate().skip(8) {
            *b = (i * 31 % 251) as u8;
        }
        let _ = parse_vox(&garbage, VoxSelect::Scene, 1.0);
        assert!(matches!(
            parse_vox(b"NOTAVOXFILE!", VoxSelect::Scene, 1.0),
            Err(ErrorKind::Format(_))
        ));
        // An empty model.
        let empty = write_vox_bytes([4, 4, 4], &[], None).unwrap();
        let e = parse_vox(&empty, VoxSelect::Scene, 1.0).unwrap_err();
        assert!(matches!(e, ErrorKind::Empty(_)), "{e:?}");
        // A voxel outside its model's size.
        let out = write_vox_bytes([2, 2, 2], &[[5, 0, 0, 1]], None).unwrap();
        assert!(matches!(
            parse_vox(&out, VoxSelect::Scene, 1.0),
            Err(ErrorKind::Format(_))
        ));
        // A model that does not exist.
        let e = parse_vox(&good, VoxSelect::Model(3), 1.0).unwrap_err();
        assert!(e_text(&e).contains("model 3"), "{e:?}");
        assert!(matches!(
            parse_vox(&good, VoxSelect::Scene, 0.0),
            Err(ErrorKind::Options(_))
        ));
        assert!(rotation("3").is_err() && rotation("x").is_err() && rotation("5").is_err());
        assert!(translation("1 2").is_err() && translation("1 2 99999999999").is_err());
    }

    /// The counts and sizes that made `dot_vox` drop a model or change
    /// colours without a word (issue 38), set in the castle fixture: each is
    /// an error naming the chunk and the count.
    #[test]
    fn chunk_counts_are_checked_against_their_chunks() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/data/castle.vox");
        let good = std::fs::read(root).unwrap();
        parse_vox(&good, VoxSelect::Scene, 1.0).expect("the fixture reads");
        // The chunks of MAIN: (id, offset).
        let mut found = Vec::new();
        let mut at = 20;
        while at + 12 <= good.len() {
            let n = u32::from_le_bytes(good[at + 4..at + 8].try_into().unwrap()) as usize;
            let m = u32::from_le_bytes(good[at + 8..at + 12].try_into().unwrap()) as usize;
            found.push((String::from_utf8_lossy(&good[at..at + 4]).into_owned(), at));
            at += 12 + n + m;
        }
        let first = |id: &str| found.iter().find(|(i, _)| i == id).unwrap().1;
        let set = |at: usize, v: u32| {
            let mut b = good.clone();
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            b
        };
        let trn = first("nTRN");
        let xyzi = first("XYZI");
        let rgba = first("RGBA");
        let shp = first("nSHP");
        for (what, bytes, want) in [
            ("dictionary count", set(trn + 12 + 4, u32::MAX), "nTRN"),
            ("frame count", set(frames_at(&good, trn), u32::MAX), "frames"),
            ("XYZI count 0", set(xyzi + 12, 0), "0 voxels"),
            ("RGBA size", set(rgba + 4, u32::MAX), "RGBA"),
            ("shape's model count", set(shp + 12 + 8, u32::MAX), "nSHP"),
        ] {
            let e = parse_vox(&bytes, VoxSelect::Scene, 1.0).expect_err(what);
            assert!(e_text(&e).contains(want), "{what}: {e:?}");
        }
    }

    /// The byte offset of the frame count of the `nTRN` chunk at `trn`:
    /// after its node id, its dictionary and three ids.
    fn frames_at(b: &[u8], trn: usize) -> usize {
        let c = trn + 12;
        let rd = |k: usize| u32::from_le_bytes(b[c + k..c + k + 4].try_into().unwrap()) as usize;
        let mut k = 8;
        for _ in 0..2 * rd(4) {
            k += 4 + rd(k);
        }
        c + k + 12
    }

    fn e_text(e: &ErrorKind) -> String {
        format!("{e:?}")
    }

    #[test]
    fn read_vox_names_the_file() {
        let e = read_vox("/nonexistent/x.vox", VoxSelect::Scene, 1.0).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.vox"), "{e}");
    }
}
