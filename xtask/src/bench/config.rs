//! The benchmark's scene list, `benches/scenes/rows.json`: which scene file
//! each row renders, the overrides that make it the paper's row (depth,
//! city depths), which rows `--quick` runs, and the two sweeps.
//!
//! A row names one or more candidate scene files (relative to the workspace
//! root); the first that exists is used, and a row whose files do not exist
//! yet is reported as skipped. Overrides are applied to the parsed scene
//! definition through its serde form: `"depth": 9` sets `SceneDef::depth`,
//! `"source.City.depths": [10, 12]` a field inside the `City` source; a path
//! that the scene does not have is an error naming the row, never ignored.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use octree_scene::{Scene, SceneDef};
use serde::Deserialize;
use serde_json::{Map, Value};

/// Run-wide settings (full run, or `--quick`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    /// Timed runs per cell; the fastest counts.
    pub reps: usize,
    /// Reference spacing of the coherence schedules.
    pub spacing: u32,
    /// Colour tolerance of "area + colour".
    pub colour_tolerance: u8,
}

/// One row of the table.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowDef {
    /// Short name (`--rows` matches it), e.g. `iso-T-7`.
    pub name: String,
    /// What the table shows in its first column, e.g. `isosurface T`.
    pub label: String,
    /// The depth column as printed (`"7"`, `"10,12"`); the scene's own
    /// depth when absent.
    #[serde(default)]
    pub depth_label: Option<String>,
    /// Candidate scene files, workspace-relative; the first that exists.
    pub scene: Vec<String>,
    /// Overrides of the scene definition (serde paths -> values).
    #[serde(default)]
    pub set: Map<String, Value>,
    /// Part of `--quick`.
    #[serde(default)]
    pub quick: bool,
    /// Overrides on top of `set` under `--quick`.
    #[serde(default)]
    pub quick_set: Map<String, Value>,
    /// Only under `--quick` (fixture rows that keep the smoke test alive
    /// whatever real scenes exist).
    #[serde(default)]
    pub quick_only: bool,
    /// Free text for the report (why this row, what differs from the paper).
    #[serde(default)]
    pub note: Option<String>,
}

/// A depth sweep of one scene (speed against error, normal encodings).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepDef {
    /// Candidate scene files.
    pub scene: Vec<String>,
    /// Candidates under `--quick` (may fall back to a fixture).
    pub quick_scene: Vec<String>,
    /// Depths (speed against error) or the one depth (normal encodings).
    pub depths: Vec<u8>,
    /// Depths under `--quick`.
    pub quick_depths: Vec<u8>,
    /// Overrides applied before the depth.
    #[serde(default)]
    pub set: Map<String, Value>,
    /// View-dependent rendering thresholds (pixels), run at the last depth
    /// (speed against error only).
    #[serde(default)]
    pub lod_thresholds: Vec<f64>,
    /// Depths to truncate the last depth's tree to (`octree render
    /// --max-depth`), run at the last depth beside the thresholds.
    #[serde(default)]
    pub max_depths: Vec<u8>,
}

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Free text.
    #[serde(default, rename = "about")]
    pub _about: Vec<String>,
    pub full: Settings,
    pub quick: Settings,
    pub rows: Vec<RowDef>,
    pub speed_vs_error: SweepDef,
    pub normals: SweepDef,
}

/// Path of the config, workspace-relative.
pub const CONFIG: &str = "benches/scenes/rows.json";

pub fn load(root: &Path) -> anyhow::Result<Config> {
    let path = root.join(CONFIG);
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let cfg: Config =
        serde_json::from_str(&text).with_context(|| format!("{CONFIG}: not a valid benchmark configuration"))?;
    for (name, s) in [("full", &cfg.full), ("quick", &cfg.quick)] {
        // The schedules' own check (`schedule_by_name`), at load rather than mid-run.
        octree_render::schedule_by_name("area", Some(s.spacing), s.colour_tolerance)
            .with_context(|| format!("{CONFIG}: `{name}.spacing` or `{name}.colour_tolerance`"))?;
    }
    Ok(cfg)
}

/// The first candidate that exists, workspace-relative and absolute.
pub fn find_scene(root: &Path, candidates: &[String]) -> Option<(String, PathBuf)> {
    candidates.iter().find_map(|c| {
        let p = root.join(c);
        p.is_file().then(|| (c.clone(), p))
    })
}

/// Load `path` and apply `overrides` in order (later maps win).
pub fn load_scene(path: &Path, overrides: &[&Map<String, Value>]) -> anyhow::Result<Scene> {
    let scene = Scene::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    if overrides.iter().all(|m| m.is_empty()) {
        return Ok(scene);
    }
    let mut v = serde_json::to_value(scene.def()).context("scene definition to JSON")?;
    for m in overrides {
        for (k, val) in m.iter() {
            set_path(&mut v, k, val.clone()).with_context(|| format!("override `{k}`"))?;
        }
    }
    let def: SceneDef = serde_json::from_value(v).context("overridden scene definition")?;
    Scene::from_def(def, scene.file()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Set the existing field at the dotted `path` of `v` to `val`.
pub fn set_path(v: &mut Value, path: &str, val: Value) -> anyhow::Result<()> {
    let mut cur = v;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let here = cur;
        cur = match here {
            Value::Object(m) => {
                if !m.contains_key(*p) {
                    bail!(
                        "the scene has no field `{}` (it has: {})",
                        parts[..=i].join("."),
                        m.keys().cloned().collect::<Vec<_>>().join(", ")
                    );
                }
                m.get_mut(*p).expect("checked above")
            }
            Value::Array(a) => {
                let k: usize = p.parse().with_context(|| format!("`{p}` is not an index"))?;
                let n = a.len();
                a.get_mut(k).with_context(|| format!("index {k} out of {n}"))?
            }
            _ => bail!("`{}` is not a structure", parts[..i].join(".")),
        };
    }
    *cur = val;
    Ok(())
}

/// Whether `name` matches one of the comma-separated patterns: `*` is any
/// run of characters; a pattern without `*` matches as a substring.
pub fn matches(patterns: &str, name: &str) -> bool {
    patterns.split(',').map(str::trim).filter(|p| !p.is_empty()).any(|p| {
        if p.contains('*') {
            glob(p.as_bytes(), name.as_bytes())
        } else {
            name.contains(p)
        }
    })
}

fn glob(p: &[u8], s: &[u8]) -> bool {
    match p.split_first() {
        None => s.is_empty(),
        Some((b'*', rest)) => (0..=s.len()).any(|i| glob(rest, &s[i..])),
        Some((c, rest)) => s.first() == Some(c) && glob(rest, &s[1..]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns() {
        assert!(matches("iso", "iso-T-7"));
        assert!(matches("city,iso-T-*", "iso-T-9"));
        assert!(matches("*-9", "molecule-9"));
        assert!(!matches("iso-*-8", "iso-T-9"));
        assert!(!matches("mri", "ct"));
    }

    #[test]
    fn set_path_only_existing_fields() {
        let mut v = serde_json::json!({"depth": 8, "source": {"City": {"depths": [7, 9]}}});
        set_path(&mut v, "depth", 9.into()).unwrap();
        set_path(&mut v, "source.City.depths", serde_json::json!([10, 12])).unwrap();
        assert_eq!(v["depth"], 9);
        assert_eq!(v["source"]["City"]["depths"][1], 12);
        assert!(set_path(&mut v, "detph", 9.into()).is_err());
        assert!(set_path(&mut v, "source.Molecule.x", 9.into()).is_err());
    }

    #[test]
    fn the_committed_config_parses_and_overrides_fixtures() {
        let root = crate::workspace_root();
        let c = load(&root).unwrap();
        assert!(!c.rows.is_empty());
        let sphere = root.join("fixtures/scenes/sphere.ron");
        let mut m = Map::new();
        m.insert("depth".into(), 5.into());
        m.insert("channels.normal".into(), "F32x3".into());
        let s = load_scene(&sphere, &[&m]).unwrap();
        assert_eq!(s.def().depth, 5);
        let mut bad = Map::new();
        bad.insert("source.City.depths".into(), serde_json::json!([1, 2]));
        assert!(load_scene(&sphere, &[&bad]).is_err());
    }
}
