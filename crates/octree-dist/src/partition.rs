//! Trees split by subtrees: choosing the split, writing a partition folder,
//! and reading one part of it back (`docs/DISTRIBUTED.md`, the layout in
//! `docs/FORMAT.md` section 10).
//!
//! A partition of a tree into `K` parts cuts it at a split depth `k`: the
//! *units* are the intermediate nodes at depth `k` and the leaves at depths
//! up to `k`, disjoint cells that hold every leaf once. Units are ordered by
//! the Morton code of their lower corner (so a run of them is a compact
//! region) and cut into `K` runs of about `1/K` of the leaves each. `k` is
//! the smallest depth with at least [`UNITS_PER_PART`] units per part (or
//! the tree's depth), so a part never has to take a unit much larger than
//! its share unless the tree has too few subtrees; a part can then be empty
//! (an idle rank), never invalid.
//!
//! Each part is a complete `.oct` tree (`Tree::retain_leaves`: the same
//! frame, depth and form, only its units' leaves, the nodes above them kept)
//! plus a leaf map: for each leaf of the part its index in the whole tree,
//! stored as runs of consecutive indices. A rank reads the manifest and its own part files, never
//! the whole tree.
//!
//! Not here: rendering or compositing (`render`, `composite`), any transport.

use std::path::{Path, PathBuf};

use octree_core::storage::crc32;
use octree_core::{CellBox, Form, MAX_DEPTH, Root, Tree};
use serde::{Deserialize, Serialize};

use crate::error::DistError;

/// The manifest's file name in a partition folder.
pub const MANIFEST: &str = "partition.json";
/// The manifest's `format` field.
pub const FORMAT: &str = "octant-partition";
/// The manifest version this crate writes and reads.
pub const VERSION: u32 = 1;
/// The split depth is the first with at least this many units per part.
pub const UNITS_PER_PART: u64 = 64;
/// The most parts a partition may have.
pub const MAX_PARTS: u32 = 4096;

/// `partition.json`: what the folder holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The tree it was cut from, as given (for messages only).
    pub source: String,
    /// Depth of the units.
    pub split_depth: u8,
    /// The whole tree's depth limit (every part has it).
    pub depth: u8,
    /// `"shell"` or `"volume"` (every part has it).
    pub form: String,
    /// Leaves in the whole tree.
    pub leaves: u64,
    /// The parts, in Morton order of their units.
    pub parts: Vec<PartEntry>,
}

/// One part in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartEntry {
    /// The part's `.oct` file, relative to the folder.
    pub tree: String,
    /// Its length in bytes.
    pub tree_bytes: u64,
    /// CRC-32 of the whole file.
    pub tree_crc32: u32,
    /// The leaf map file, relative to the folder.
    pub map: String,
    /// CRC-32 of the leaf map.
    pub map_crc32: u32,
    /// Leaves in the part (its leaf map has `4 + 8 * runs` bytes).
    pub leaves: u64,
    /// Units (subtrees or shallow leaves) in the part.
    pub units: u64,
}

/// A part's leaf map: for each leaf of the part, in its leaf order, its
/// index in the whole tree, held as runs of consecutive indices. Leaves are
/// numbered depth by depth (by parent in breadth-first order), which is
/// Morton order within a depth, and a part is a Morton interval of space, so
/// a part's leaves are at most one run per depth: a few runs for any tree.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LeafMap {
    /// (first whole-tree index, count), strictly increasing, disjoint.
    runs: Vec<(u32, u32)>,
    /// Part leaves before each run.
    before: Vec<u32>,
}

impl LeafMap {
    /// The map of strictly increasing whole-tree `indices`.
    pub fn from_indices(indices: &[u32]) -> LeafMap {
        let mut runs: Vec<(u32, u32)> = Vec::new();
        for &i in indices {
            match runs.last_mut() {
                Some((first, n)) if *first + *n == i => *n += 1,
                _ => runs.push((i, 1)),
            }
        }
        LeafMap::from_runs(runs)
    }

    fn from_runs(runs: Vec<(u32, u32)>) -> LeafMap {
        let before = runs
            .iter()
            .scan(0u32, |acc, &(_, n)| {
                let b = *acc;
                *acc += n;
                Some(b)
            })
            .collect();
        LeafMap { runs, before }
    }

    /// Runs of consecutive indices.
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// The whole-tree index of part leaf `leaf` (which must exist).
    pub fn global(&self, leaf: u32) -> u32 {
        let r = self.before.partition_point(|&b| b <= leaf) - 1;
        self.runs[r].0 + (leaf - self.before[r])
    }

    /// The file form: run count `R` (u32), then `R` pairs (first, count) of
    /// u32, little-endian.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(4 + 8 * self.runs.len());
        b.extend_from_slice(&(self.runs.len() as u32).to_le_bytes());
        for (first, n) in &self.runs {
            b.extend_from_slice(&first.to_le_bytes());
            b.extend_from_slice(&n.to_le_bytes());
        }
        b
    }

    /// The map from its file form, checked: the length agrees with the run
    /// count, runs are non-empty, increasing and disjoint, they hold `leaves`
    /// leaves and end within `total`.
    ///
    /// # Errors
    /// What is wrong, in words.
    pub fn from_bytes(b: &[u8], leaves: u64, total: u64) -> Result<LeafMap, String> {
        let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        if b.len() < 4 {
            return Err(format!("{} bytes, shorter than the run count", b.len()));
        }
        let r = u32_at(0) as u64;
        if b.len() as u64 != 4 + 8 * r {
            return Err(format!("{} bytes for {r} runs (needs {})", b.len(), 4 + 8 * r));
        }
        let mut runs = Vec::with_capacity(r as usize);
        let (mut end, mut sum) = (0u64, 0u64);
        for k in 0..r as usize {
            let (first, n) = (u32_at(4 + 8 * k), u32_at(8 + 8 * k));
            if n == 0 || (k > 0 && (first as u64) < end) || first as u64 + n as u64 > total {
                return Err(format!(
                    "run {k} ({first}, {n}) is empty, out of order or past the tree's leaves"
                ));
            }
            end = first as u64 + n as u64;
            sum += n as u64;
            runs.push((first, n));
        }
        if sum != leaves {
            return Err(format!("the runs hold {sum} leaves"));
        }
        Ok(LeafMap::from_runs(runs))
    }
}

/// One part, loaded.
#[derive(Clone, Debug)]
pub struct Part {
    /// Which part.
    pub index: usize,
    /// Its tree (the whole tree's frame, depth and form).
    pub tree: Tree,
    /// Index in the whole tree of each of its leaves.
    pub leaf_map: LeafMap,
    /// Bytes read from disk for it.
    pub bytes_read: u64,
}

/// The Morton code of a cell's lower corner (bit 3i + 2 of x, +1 of y, +0
/// of z: the child-index shape).
fn morton(cell: CellBox) -> u64 {
    let o = cell.origin();
    let mut m = 0u64;
    for b in (0..octree_core::ROOT_LOG2).rev() {
        for (a, c) in o.iter().enumerate() {
            m |= (((c >> b) & 1) as u64) << (3 * b + 2 - a as u32);
        }
    }
    m
}

/// The unit of a leaf at split depth `k`: the leaf itself when it is at
/// depth `k` or above, else its ancestor at depth `k`.
fn unit_of(cell: CellBox, k: u8) -> CellBox {
    if cell.depth() <= k {
        return cell;
    }
    let shift = octree_core::ROOT_LOG2 - k as u32;
    let c = cell.origin().map(|v| v >> shift);
    CellBox::from_cell(c, k).expect("an ancestor of a valid cell is valid")
}

/// Units at each depth `0..=MAX_DEPTH`: intermediate nodes at that depth
/// plus leaves at or above it.
fn units_per_depth(tree: &Tree) -> [u64; MAX_DEPTH as usize + 1] {
    let mut nodes = [0u64; MAX_DEPTH as usize + 1];
    let mut leaves = [0u64; MAX_DEPTH as usize + 1];
    if tree.root() == Root::Node {
        let mut depth = vec![0u8; tree.nodes().len()];
        let mut next = 1usize;
        for i in 0..tree.nodes().len() {
            let d = depth[i];
            nodes[d as usize] += 1;
            for _ in 0..tree.node(i as u32).node_mask().count_ones() {
                depth[next] = d + 1;
                next += 1;
            }
        }
    }
    tree.for_each_leaf(|cell, _, _| leaves[cell.depth() as usize] += 1);
    let mut out = [0u64; MAX_DEPTH as usize + 1];
    let mut shallow = 0;
    for d in 0..=MAX_DEPTH as usize {
        shallow += leaves[d];
        out[d] = nodes[d] + shallow;
    }
    out
}

/// The split depth for `parts` parts (module docs).
pub fn split_depth(tree: &Tree, parts: u32) -> u8 {
    let units = units_per_depth(tree);
    let want = UNITS_PER_PART * parts as u64;
    (0..=tree.depth())
        .find(|&k| units[k as usize] >= want)
        .unwrap_or(tree.depth())
}

/// Which part each leaf of `tree` goes to (indexed by leaf), cutting at
/// depth `k` into `parts` runs of units (module docs), and the units per
/// part.
pub fn assign(tree: &Tree, k: u8, parts: u32) -> (Vec<u32>, Vec<u64>) {
    // (morton of the unit, leaf) for every leaf; sorting groups the leaves
    // of a unit together and orders units along the curve.
    let mut keyed: Vec<(u64, u32)> = Vec::with_capacity(tree.n_leaves() as usize);
    tree.for_each_leaf(|cell, _, leaf| keyed.push((morton(unit_of(cell, k)), leaf)));
    keyed.sort_unstable();
    let total = keyed.len() as u64;
    let mut part_of = vec![0u32; keyed.len()];
    let mut units = vec![0u64; parts as usize];
    let mut p = 0u32;
    let mut done = 0u64;
    let mut i = 0;
    while i < keyed.len() {
        let code = keyed[i].0;
        let mut j = i;
        while j < keyed.len() && keyed[j].0 == code {
            j += 1;
        }
        // Move on to the next part once this one has its share, keeping
        // the last part for what is left.
        while p + 1 < parts && done >= (p as u64 + 1) * total / parts as u64 {
            p += 1;
        }
        for &(_, leaf) in &keyed[i..j] {
            part_of[leaf as usize] = p;
        }
        units[p as usize] += 1;
        done += (j - i) as u64;
        i = j;
    }
    (part_of, units)
}

/// Write `bytes` to `path` atomically (`octree_core::write_atomic`).
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), DistError> {
    octree_core::write_atomic(path, bytes).map_err(|e| io_err(path, "write", e))
}

fn part_names(i: usize) -> (String, String) {
    (format!("part-{i:04}.oct"), format!("part-{i:04}.leaves"))
}

fn io_err(path: &Path, what: &str, e: std::io::Error) -> DistError {
    DistError::new(format!("{}: cannot {what}: {e}", path.display()))
}

/// Write `tree` cut into `parts` parts into the folder `dir` (created when
/// missing; the files of a previous partition there are replaced, each
/// atomically, the manifest last, so a reader sees either the old manifest
/// or the new one with its files; parts of a previous partition beyond
/// `parts` are left, named by no manifest). `source` names the tree in the
/// manifest.
///
/// # Errors
/// `parts` outside `1..=MAX_PARTS`, or a file that cannot be written,
/// naming it.
pub fn write(tree: &Tree, source: &str, dir: &Path, parts: u32) -> Result<Manifest, DistError> {
    if parts == 0 || parts > MAX_PARTS {
        return Err(DistError::new(format!("--parts {parts}: must be 1..={MAX_PARTS}")));
    }
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, "create the folder", e))?;
    let k = split_depth(tree, parts);
    let (part_of, units) = assign(tree, k, parts);
    let mut entries = Vec::with_capacity(parts as usize);
    for p in 0..parts {
        let (part, map) = tree.retain_leaves(|_, _, leaf| part_of[leaf as usize] == p);
        let (tree_name, map_name) = part_names(p as usize);
        let tree_path = dir.join(&tree_name);
        let image = part.to_bytes();
        write_file(&tree_path, &image)?;
        let bytes = LeafMap::from_indices(&map).to_bytes();
        let map_path = dir.join(&map_name);
        write_file(&map_path, &bytes)?;
        entries.push(PartEntry {
            tree: tree_name,
            tree_bytes: image.len() as u64,
            tree_crc32: crc32(&image),
            map: map_name,
            map_crc32: crc32(&bytes),
            leaves: map.len() as u64,
            units: units[p as usize],
        });
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        source: source.into(),
        split_depth: k,
        depth: tree.depth(),
        form: tree.form().name().into(),
        leaves: tree.n_leaves() as u64,
        parts: entries,
    };
    let text = serde_json::to_string_pretty(&manifest).expect("the manifest serialises");
    let path = dir.join(MANIFEST);
    write_file(&path, format!("{text}\n").as_bytes())?;
    Ok(manifest)
}

/// The manifest path of a partition folder (or of the manifest itself: a
/// `.json` file that is not a folder).
pub fn manifest_path(input: &Path) -> PathBuf {
    if input.extension().is_some_and(|e| e == "json") && !input.is_dir() {
        input.to_path_buf()
    } else {
        input.join(MANIFEST)
    }
}

/// Read and check the manifest of the partition at `input` (the folder or
/// its `partition.json`).
///
/// # Errors
/// A message naming the file and the field: unreadable, not JSON, an
/// unknown or missing field, a wrong format or version, part counts that
/// do not add up, a file name that leaves the folder.
pub fn read_manifest(input: &Path) -> Result<Manifest, DistError> {
    let path = manifest_path(input);
    let shown = path.display();
    let text = std::fs::read_to_string(&path).map_err(|e| {
        DistError::new(format!(
            "{shown}: cannot read the partition manifest: {e} (make one with `octree partition TREE -o DIR --parts N`)"
        ))
    })?;
    let de = &mut serde_json::Deserializer::from_str(&text);
    let m: Manifest = serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        DistError::new(format!("{shown}: field `{field}`: {}", e.inner()))
    })?;
    let bad = |field: &str, why: String| Err(DistError::new(format!("{shown}: field `{field}`: {why}")));
    if m.format != FORMAT {
        return bad("format", format!("{:?} is not {FORMAT:?}", m.format));
    }
    if m.version != VERSION {
        return bad(
            "version",
            format!("{} is not supported (this octree reads {VERSION})", m.version),
        );
    }
    if m.depth > MAX_DEPTH {
        return bad("depth", format!("{} exceeds {MAX_DEPTH}", m.depth));
    }
    if m.split_depth > m.depth {
        return bad(
            "split_depth",
            format!("{} is deeper than the tree's depth {}", m.split_depth, m.depth),
        );
    }
    if m.form != Form::Shell.name() && m.form != Form::Volume.name() {
        return bad("form", format!("{:?} is neither \"shell\" nor \"volume\"", m.form));
    }
    if m.parts.is_empty() || m.parts.len() > MAX_PARTS as usize {
        return bad("parts", format!("{} parts; 1..={MAX_PARTS} allowed", m.parts.len()));
    }
    let sum: u64 = m.parts.iter().map(|p| p.leaves).sum();
    if sum != m.leaves || m.leaves > u32::MAX as u64 {
        return bad("leaves", format!("{} leaves but the parts hold {sum}", m.leaves));
    }
    for (i, p) in m.parts.iter().enumerate() {
        for (field, name) in [("tree", &p.tree), ("map", &p.map)] {
            let plain = Path::new(name).components().count() == 1
                && matches!(
                    Path::new(name).components().next(),
                    Some(std::path::Component::Normal(_))
                );
            if !plain {
                return bad(
                    &format!("parts[{i}].{field}"),
                    format!("{name:?} is not a file name in the folder"),
                );
            }
        }
    }
    Ok(m)
}

/// The folder a manifest's files are relative to.
pub fn folder(input: &Path) -> PathBuf {
    let m = manifest_path(input);
    match m.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Read part `index` of the partition at `input` with its manifest `m`:
/// its `.oct` file and leaf map only.
///
/// # Errors
/// A message naming the file and what is wrong: unreadable, a bad `.oct`,
/// a length or checksum that disagrees with the manifest, a tree whose
/// depth, form or leaf count is not the manifest's, a map entry out of
/// order or past the whole tree's leaves.
pub fn load_part(input: &Path, m: &Manifest, index: usize) -> Result<Part, DistError> {
    let e = m
        .parts
        .get(index)
        .ok_or_else(|| DistError::new(format!("part {index}: the partition has {} parts", m.parts.len())))?;
    let dir = folder(input);
    let tree_path = dir.join(&e.tree);
    let bytes = std::fs::read(&tree_path).map_err(|err| io_err(&tree_path, "read the part", err))?;
    let shown = tree_path.display();
    if bytes.len() as u64 != e.tree_bytes {
        return Err(DistError::new(format!(
            "{shown}: {} bytes, but the manifest's parts[{index}].tree_bytes says {}",
            bytes.len(),
            e.tree_bytes
        )));
    }
    if crc32(&bytes) != e.tree_crc32 {
        return Err(DistError::new(format!(
            "{shown}: CRC-32 {:#010x} does not match parts[{index}].tree_crc32 {:#010x}",
            crc32(&bytes),
            e.tree_crc32
        )));
    }
    let tree = Tree::from_bytes(&bytes).map_err(|err| DistError::new(format!("{shown}: {err}")))?;
    if tree.depth() != m.depth || tree.form().name() != m.form || tree.n_leaves() as u64 != e.leaves {
        return Err(DistError::new(format!(
            "{shown}: depth {}, {} form, {} leaves; the manifest says depth {}, {} form, {} leaves (parts[{index}])",
            tree.depth(),
            tree.form().name(),
            tree.n_leaves(),
            m.depth,
            m.form,
            e.leaves
        )));
    }
    let map_path = dir.join(&e.map);
    let raw = std::fs::read(&map_path).map_err(|err| io_err(&map_path, "read the leaf map", err))?;
    let shown = map_path.display();
    if crc32(&raw) != e.map_crc32 {
        return Err(DistError::new(format!(
            "{shown}: CRC-32 {:#010x} does not match parts[{index}].map_crc32 {:#010x}",
            crc32(&raw),
            e.map_crc32
        )));
    }
    let leaf_map = LeafMap::from_bytes(&raw, e.leaves, m.leaves).map_err(|why| {
        DistError::new(format!(
            "{shown}: {why} (parts[{index}].leaves = {}, the tree has {})",
            e.leaves, m.leaves
        ))
    })?;
    Ok(Part {
        index,
        tree,
        leaf_map,
        bytes_read: (bytes.len() + raw.len()) as u64,
    })
}

/// The parts rank `rank` of `ranks` holds out of `parts`: a contiguous run,
/// `parts / ranks` or one more each when there are more parts than ranks;
/// one part per rank up to `parts`, nothing for the ranks after it, when
/// there are fewer.
pub fn parts_of_rank(rank: usize, ranks: usize, parts: usize) -> std::ops::Range<usize> {
    if ranks >= parts {
        return if rank < parts { rank..rank + 1 } else { parts..parts };
    }
    (rank * parts / ranks)..((rank + 1) * parts / ranks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_in_child_index_shape() {
        let c = |o: [u32; 3]| CellBox::from_cell(o, 14).unwrap();
        assert_eq!(morton(c([0, 0, 0])), 0);
        assert_eq!(morton(c([0, 0, 1])), 1);
        assert_eq!(morton(c([0, 1, 0])), 2);
        assert_eq!(morton(c([1, 0, 0])), 4);
        assert_eq!(morton(c([1, 1, 1])), 7);
        assert_eq!(morton(c([2, 0, 0])), 32);
        // A depth-1 cell's corner sorts after every voxel of the cell before it.
        let half = CellBox::from_cell([0, 0, 1], 1).unwrap();
        assert!(morton(half) > morton(c([8191, 8191, 8191])));
    }

    #[test]
    fn leaf_maps_are_runs_and_checked() {
        let m = LeafMap::from_indices(&[3, 4, 5, 9, 10, 20]);
        assert_eq!(m.runs(), 3);
        let got: Vec<u32> = (0..6).map(|i| m.global(i)).collect();
        assert_eq!(got, vec![3, 4, 5, 9, 10, 20]);
        let b = m.to_bytes();
        assert_eq!(LeafMap::from_bytes(&b, 6, 21).unwrap(), m);
        assert!(LeafMap::from_bytes(&b, 7, 21).unwrap_err().contains("hold 6"));
        assert!(LeafMap::from_bytes(&b, 6, 20).unwrap_err().contains("run 2"));
        assert!(LeafMap::from_bytes(&b[..b.len() - 1], 6, 21).is_err());
        assert!(LeafMap::from_bytes(&[], 0, 0).is_err());
        // Overlapping runs.
        let bad = LeafMap::from_runs(vec![(3, 3), (4, 1)]).to_bytes();
        assert!(LeafMap::from_bytes(&bad, 4, 21).unwrap_err().contains("run 1"));
        assert_eq!(LeafMap::from_indices(&[]).to_bytes(), vec![0, 0, 0, 0]);
    }

    #[test]
    fn ranks_cover_every_part_once() {
        for parts in 1..=9 {
            for ranks in 1..=9 {
                let mut seen = vec![0; parts];
                for r in 0..ranks {
                    for p in parts_of_rank(r, ranks, parts) {
                        seen[p] += 1;
                    }
                }
                assert!(seen.iter().all(|&s| s == 1), "{parts} parts on {ranks} ranks: {seen:?}");
            }
        }
    }
}
