//! Building a checked scene's source: from a [`Source`] to loaded solids
//! (analytic ones here, data ones through `data`), the frame they are fitted
//! into with the clip box applied, and the tree of a boolean combination.
//!
//! Not here: checking values (`check`), reading data files (`data`).

use octree_core::{Aabb, BoxSolid, BuildOptions, Frame, Op, Progress, Solid, Sphere, Tree, Union};

use crate::clip::{ClipSolid, intersect};
use crate::data::{self, Ctx};
use crate::error::SceneError;
use crate::schema::{OpDef, SceneDef, Source, SphereDef};

/// A loaded source: one solid, or a boolean combination of two.
pub(crate) enum Expr {
    Leaf(Box<dyn Solid + Send>),
    Csg(Op, Box<Expr>, Box<Expr>),
}

impl Expr {
    /// Where the result can be non-empty; `None` for nowhere.
    fn bounds(&self) -> Option<Aabb> {
        match self {
            Expr::Leaf(s) => Some(s.bounds()),
            Expr::Csg(op, a, b) => {
                let (a, b) = (a.bounds(), b.bounds());
                match op {
                    Op::Union | Op::Xor => match (a, b) {
                        (Some(a), Some(b)) => Some(Aabb::new(
                            [0, 1, 2].map(|k| a.min[k].min(b.min[k])),
                            [0, 1, 2].map(|k| a.max[k].max(b.max[k])),
                        )),
                        (a, None) => a,
                        (None, b) => b,
                    },
                    Op::Intersection => intersect(&a?, &b?),
                    Op::Difference => a,
                }
            }
        }
    }

    pub(crate) fn n_leaves(&self) -> u64 {
        match self {
            Expr::Leaf(_) => 1,
            Expr::Csg(_, a, b) => a.n_leaves() + b.n_leaves(),
        }
    }

    /// Apply `f` to every leaf solid.
    fn map_leaves(self, f: &mut dyn FnMut(Box<dyn Solid + Send>) -> Option<Box<dyn Solid + Send>>) -> Option<Expr> {
        match self {
            Expr::Leaf(s) => f(s).map(Expr::Leaf),
            Expr::Csg(op, a, b) => {
                let a = a.map_leaves(f);
                let b = b.map_leaves(f);
                match (op, a, b) {
                    (op, Some(a), Some(b)) => Some(Expr::Csg(op, Box::new(a), Box::new(b))),
                    // An operand clipped away entirely is empty.
                    (Op::Union | Op::Xor | Op::Difference, Some(a), None) => Some(a),
                    (Op::Union | Op::Xor, None, Some(b)) => Some(b),
                    _ => None,
                }
            }
        }
    }
}

/// The frame of a loaded source, and the source with the scene's clip box
/// applied to every leaf (clipping distributes over all four operations).
pub(crate) fn fit(expr: Expr, def: &SceneDef, file: &str) -> Result<(Expr, Frame), SceneError> {
    let no_fit = || SceneError::invalid(file, "source", "its bounds cannot be fitted into a scene box");
    let bounds = expr.bounds().ok_or_else(no_fit)?;
    let fixed = def.scene_box.map(|b| Aabb::new(b.min, b.max));
    if let Some(b) = &fixed
        && intersect(&bounds, b).is_none()
    {
        return Err(SceneError::invalid(
            file,
            "scene_box",
            format!(
                "the scene box {:?}..{:?} misses the source's bounds {:?}..{:?}: the tree would be empty",
                b.min, b.max, bounds.min, bounds.max
            ),
        ));
    }
    let Some(c) = &def.clip else {
        if let (None, Some(h)) = (fixed, data::aligned_voxel(&def.source, &bounds, def.depth)) {
            // Voxel sources: one voxel one cell, the frame is their own (no margin).
            let frame = octree_sources::vox::aligned_frame(&bounds, h).ok_or_else(no_fit)?;
            return Ok((expr, frame));
        }
        let frame = Frame::fit(&fixed.unwrap_or(bounds), def.margin).ok_or_else(no_fit)?;
        return Ok((expr, frame));
    };
    let clip = Aabb::new(c.min, c.max);
    let misses = || {
        SceneError::invalid(
            file,
            "clip",
            format!(
                "the clip box {:?}..{:?} misses the source's bounds {bounds:?}",
                c.min, c.max
            ),
        )
    };
    let clipped = intersect(&bounds, &clip).ok_or_else(misses)?;
    // No margin: the clip faces on the longest axis are the scene box's
    // (unless a fixed scene box is asked for).
    let frame = match fixed {
        Some(b) => Frame::fit(&b, def.margin),
        None => Frame::fit(&clipped, 0.0),
    }
    .ok_or_else(no_fit)?;
    let expr = expr
        .map_leaves(&mut |s| ClipSolid::new(s, clip, &frame).map(|c| Box::new(c) as Box<dyn Solid + Send>))
        .ok_or_else(misses)?;
    Ok((expr, frame))
}

/// Build a combination's operands as volume trees (in `opts.frame`) and
/// combine them. Progress runs over all `n` leaves; `k` counts those done.
pub(crate) fn build_expr(
    e: &Expr,
    opts: &BuildOptions,
    progress: &(dyn Fn(Progress) + Sync),
    k: &mut u64,
    n: u64,
) -> Result<Tree, octree_core::Error> {
    const UNITS: u64 = 1 << 20;
    match e {
        Expr::Leaf(s) => {
            let before = *k * UNITS;
            let t = octree_core::build(s.as_ref(), opts, &|p: Progress| {
                progress(Progress {
                    done: before + p.done * UNITS / p.total.max(1),
                    total: n * UNITS,
                })
            })?;
            *k += 1;
            Ok(t)
        }
        Expr::Csg(op, a, b) => {
            let ta = build_expr(a, opts, progress, k, n)?;
            let tb = build_expr(b, opts, progress, k, n)?;
            octree_core::combine(&ta, &tb, *op)
        }
    }
}

/// Load a source: its solid, or for `Csg` its operands'.
pub(crate) fn expr_of(s: &Source, field: &str, ctx: &Ctx<'_>) -> Result<Expr, SceneError> {
    match s {
        Source::Csg(c) => {
            let op = match c.op {
                OpDef::Union => Op::Union,
                OpDef::Intersection => Op::Intersection,
                OpDef::Difference => Op::Difference,
                OpDef::Xor => Op::Xor,
            };
            let a = expr_of(&c.a, &format!("{field}.Csg.a"), ctx)?;
            let b = expr_of(&c.b, &format!("{field}.Csg.b"), ctx)?;
            Ok(Expr::Csg(op, Box::new(a), Box::new(b)))
        }
        _ => solid_of(s, field, ctx).map(Expr::Leaf),
    }
}

fn solid_of(s: &Source, field: &str, ctx: &Ctx<'_>) -> Result<Box<dyn Solid + Send>, SceneError> {
    let sphere = |d: &SphereDef| Sphere {
        centre: d.centre,
        radius: d.radius,
        colour: d.colour,
    };
    let union = |members: Vec<Box<dyn Solid + Send>>| -> Box<dyn Solid + Send> {
        Box::new(Union::new(members).expect("checked: a union has members"))
    };
    Ok(match s {
        Source::Sphere(d) => Box::new(sphere(d)),
        Source::Spheres(v) if v.len() == 1 => Box::new(sphere(&v[0])),
        Source::Spheres(v) => union(v.iter().map(|d| Box::new(sphere(d)) as Box<dyn Solid + Send>).collect()),
        Source::Box(b) => Box::new(BoxSolid {
            aabb: Aabb::new(b.min, b.max),
            colour: b.colour,
        }),
        Source::Union(v) => union(
            v.iter()
                .enumerate()
                .map(|(i, m)| solid_of(m, &format!("{field}.Union[{i}]"), ctx))
                .collect::<Result<_, _>>()?,
        ),
        Source::Molecule(d) => data::molecule(d, &format!("{field}.Molecule"), ctx)?,
        Source::Ocean(d) => data::ocean(d, &format!("{field}.Ocean"), ctx)?,
        Source::Volume(d) => data::volume(d, &format!("{field}.Volume"), ctx)?,
        Source::CtPhantom(d) => data::ct_phantom(d, &format!("{field}.CtPhantom"), ctx)?,
        Source::Blobs(d) => data::blobs(d, &format!("{field}.Blobs"), ctx)?,
        Source::City(d) => data::city(d, &format!("{field}.City"), ctx)?,
        Source::Vox(d) => data::vox(d, &format!("{field}.Vox"), ctx)?,
        Source::PointCloud(d) => data::point_cloud(d, &format!("{field}.PointCloud"), ctx)?,
        Source::Csg(_) => {
            return Err(SceneError::invalid(
                ctx.file,
                format!("{field}.Csg"),
                "a Csg source may stand only at the top of `source` or inside another Csg",
            ));
        }
        Source::Tree(_) => {
            return Err(SceneError::invalid(
                ctx.file,
                format!("{field}.Tree"),
                "a Tree source is a built tree, not a solid: Scene::build loads it",
            ));
        }
    })
}
