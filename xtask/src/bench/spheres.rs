//! The exact surface of sphere scenes, for the depth and normal errors of
//! the voxelisation: a small bounding-volume hierarchy over the balls and a
//! first-hit ray cast against their union, in world units (f64).
//!
//! Where the balls come from: a scene whose source is made only of
//! `Sphere` / `Spheres` / `Union` of those, or one that names a PDB file
//! (read with `octree_sources::pdb::read_pdb`, the molecule importer).
//! Anything else (boxes, fields, terrain) has no exact sphere surface here.

use std::path::{Path, PathBuf};

use serde_json::Value;

/// One exact ball, world units.
#[derive(Clone, Copy, Debug)]
pub struct Ball {
    pub centre: [f64; 3],
    pub radius: f64,
}

/// The union of balls, with `octree_sources::spheres::SphereSet`'s hierarchy for
/// first-hit and nearest-surface queries.
pub struct Exact {
    set: octree_sources::spheres::SphereSet,
    /// Where the balls came from (for the report).
    pub origin: String,
}

/// The first point where a ray meets the union.
#[derive(Clone, Copy, Debug)]
pub struct ExactHit {
    /// Distance along the unit ray.
    pub t: f64,
    /// Outward unit normal of the ball hit, at the hit point.
    pub normal: [f64; 3],
}

impl Exact {
    pub fn new(balls: Vec<Ball>, origin: String) -> Option<Exact> {
        let balls = balls
            .into_iter()
            .map(|b| octree_sources::spheres::Ball {
                centre: b.centre,
                radius: b.radius,
                colour: [0; 3],
            })
            .collect();
        let set = octree_sources::spheres::SphereSet::new(balls).ok()?;
        Some(Exact { set, origin })
    }

    #[cfg(test)]
    fn n_balls(&self) -> usize {
        self.set.balls().len()
    }

    /// The first hit of `o + t d` (`d` unit length, `t >= 0`) with the union.
    /// A ray starting inside a ball hits at `t = 0`.
    pub fn first_hit(&self, o: [f64; 3], d: [f64; 3]) -> Option<ExactHit> {
        self.set.first_hit(o, d).map(|(t, normal)| ExactHit { t, normal })
    }

    /// The outward normal of the ball whose surface passes nearest to `p`.
    pub fn nearest_normal(&self, p: [f64; 3]) -> [f64; 3] {
        self.nearest(p).1
    }

    /// The smallest signed distance `|p - c| - r` over the balls, and the
    /// outward normal of that ball at `p`.
    pub fn nearest(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        self.set.nearest_surface(p)
    }

    /// Whether these balls are the surface of `tree` in its world frame:
    /// the surface must pass through every boundary voxel (for a union of
    /// balls, a cell that is neither inside one ball nor outside all of
    /// them is crossed by the surface of the ball holding its centre), so
    /// the signed distance at a voxel centre is at most half its diagonal.
    /// Checks up to `samples` voxels spread over the leaf order.
    pub fn matches_tree(&self, tree: &octree_core::Tree, samples: usize) -> bool {
        let mut cells = Vec::new();
        tree.for_each_leaf(|cell, kind, _| {
            if kind == octree_core::NodeKind::BoundaryVoxel {
                cells.push(cell);
            }
        });
        if cells.is_empty() {
            return false;
        }
        let step = cells.len().div_ceil(samples.max(1)).max(1);
        let frame = tree.frame();
        cells.iter().step_by(step).all(|c| {
            let b = frame.cell_to_world(c);
            let p = [0, 1, 2].map(|a| (b.min[a] + b.max[a]) * 0.5);
            let half_diag = 0.5 * dist3(b.min, b.max);
            self.nearest(p).0.abs() <= half_diag * (1.0 + 1e-6) + 1e-9
        })
    }
}

fn dist3(p: [f64; 3], q: [f64; 3]) -> f64 {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// First `t >= 0` where the unit ray meets the ball (0 from inside): the
/// brute-force oracle of the tests.
#[cfg(test)]
fn ball_hit(b: &Ball, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    let oc = [o[0] - b.centre[0], o[1] - b.centre[1], o[2] - b.centre[2]];
    let bb = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
    let c = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - b.radius * b.radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let disc = bb * bb - c;
    if disc < 0.0 || bb > 0.0 {
        return None;
    }
    let t = -bb - disc.sqrt();
    (t >= 0.0).then_some(t)
}

/// The exact balls of a scene definition (as JSON), if its source is made of
/// spheres only or names a PDB file. `scene_dir` and `root` resolve relative
/// PDB paths (the scene's folder first, then the workspace root).
pub fn from_scene(source: &Value, scene_dir: &Path, root: &Path) -> Result<Option<Exact>, String> {
    if let Some(pdb) = find_pdb(source) {
        let candidates = [scene_dir.join(&pdb), root.join(&pdb), PathBuf::from(&pdb)];
        let path = candidates
            .iter()
            .find(|p| p.is_file())
            .ok_or_else(|| format!("PDB file {pdb} not found next to the scene or the workspace root"))?;
        let m = octree_sources::pdb::read_pdb(path).map_err(|e| e.to_string())?;
        let balls = m
            .spheres()
            .balls()
            .iter()
            .map(|b| Ball {
                centre: b.centre,
                radius: b.radius,
            })
            .collect();
        return Ok(Exact::new(balls, format!("{} atoms of {pdb}", m.atoms().len())));
    }
    let mut balls = Vec::new();
    if collect_balls(source, &mut balls) {
        let n = balls.len();
        return Ok(Exact::new(balls, format!("{n} sphere(s) of the scene file")));
    }
    Ok(None)
}

/// A string anywhere in the source that names a PDB file.
fn find_pdb(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => {
            let l = s.to_ascii_lowercase();
            [".pdb", ".pdb.gz", ".ent", ".ent.gz"]
                .iter()
                .any(|e| l.ends_with(e))
                .then(|| s.clone())
        }
        Value::Array(a) => a.iter().find_map(find_pdb),
        Value::Object(m) => m.values().find_map(find_pdb),
        _ => None,
    }
}

/// Balls of a source made only of `Sphere`, `Spheres` and `Union`; false for
/// anything else.
fn collect_balls(v: &Value, out: &mut Vec<Ball>) -> bool {
    let Value::Object(m) = v else { return false };
    if m.len() != 1 {
        return false;
    }
    let (k, inner) = m.iter().next().expect("one entry");
    let ball = |s: &Value| -> Option<Ball> {
        let c = s.get("centre")?.as_array()?;
        let centre = [c.first()?.as_f64()?, c.get(1)?.as_f64()?, c.get(2)?.as_f64()?];
        Some(Ball {
            centre,
            radius: s.get("radius")?.as_f64()?,
        })
    };
    match k.as_str() {
        "Sphere" => ball(inner).map(|b| out.push(b)).is_some(),
        "Spheres" => inner.as_array().is_some_and(|a| {
            a.iter().all(|s| match ball(s) {
                Some(b) => {
                    out.push(b);
                    true
                }
                None => false,
            })
        }),
        "Union" => inner
            .as_array()
            .is_some_and(|a| a.iter().all(|m| collect_balls(m, out))),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_hit_matches_brute_force() {
        let mut s = 1u64;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let balls: Vec<Ball> = (0..300)
            .map(|_| Ball {
                centre: [r() * 10.0, r() * 10.0, r() * 10.0],
                radius: 0.2 + r() * 0.8,
            })
            .collect();
        let e = Exact::new(balls.clone(), String::new()).unwrap();
        for _ in 0..2000 {
            let o = [r() * 30.0 - 10.0, r() * 30.0 - 10.0, -20.0];
            let t = [r() * 10.0, r() * 10.0, r() * 10.0];
            let d = [t[0] - o[0], t[1] - o[1], t[2] - o[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let d = d.map(|c| c / l);
            let want = balls
                .iter()
                .filter_map(|b| ball_hit(b, o, d))
                .fold(f64::INFINITY, f64::min);
            match e.first_hit(o, d) {
                Some(h) => assert!((h.t - want).abs() < 1e-9, "{} vs {want}", h.t),
                None => assert!(want.is_infinite()),
            }
        }
    }

    #[test]
    fn balls_from_scene_json() {
        let v: Value = serde_json::json!({"Union": [
            {"Sphere": {"centre": [0.0, 1.0, 2.0], "radius": 1.0, "colour": [1, 2, 3]}},
            {"Spheres": [{"centre": [3.0, 0.0, 0.0], "radius": 0.5, "colour": [1, 2, 3]}]}
        ]});
        let e = from_scene(&v, Path::new("."), Path::new(".")).unwrap().unwrap();
        assert_eq!(e.n_balls(), 2);
        let boxy = serde_json::json!({"Union": [{"Box": {"min": [0, 0, 0], "max": [1, 1, 1]}}]});
        assert!(from_scene(&boxy, Path::new("."), Path::new(".")).unwrap().is_none());
    }
}
