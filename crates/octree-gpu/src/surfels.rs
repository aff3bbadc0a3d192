//! The surfel model of a tree: one record per boundary leaf, made once on
//! the CPU and uploaded as it is.

use octree_core::{CellBox, NodeKind, Tree};
use octree_render::{Lighting, Shading};

/// How a surfel is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SurfelShape {
    /// The leaf's cell as a cube (its three faces towards the eye): the
    /// same first leaf per pixel as the ray caster's, up to depth
    /// precision at shared edges. The default.
    #[default]
    Cube,
    /// A square across the leaf's normal through the cell centre (or the
    /// surface channel's plane), as wide as the cell.
    Square,
    /// A disc across the normal circumscribing that square (radius
    /// `edge / sqrt(2)`), so that neighbours overlap without holes.
    Disc,
}

impl SurfelShape {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SurfelShape::Cube => "cube",
            SurfelShape::Square => "square",
            SurfelShape::Disc => "disc",
        }
    }

    /// The shader's code for the shape.
    pub(crate) fn code(self) -> f32 {
        match self {
            SurfelShape::Cube => 0.0,
            SurfelShape::Square => 1.0,
            SurfelShape::Disc => 2.0,
        }
    }

    /// Vertices per instance.
    pub(crate) fn vertices(self) -> u32 {
        match self {
            SurfelShape::Cube => 18,
            SurfelShape::Square | SurfelShape::Disc => 6,
        }
    }
}

/// One surfel as the shader reads it (`Surfel` in `surfel.wgsl`): 32 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Surfel {
    /// Cell centre relative to [`Surfels::origin`], world units.
    pub centre: [f32; 3],
    /// Half the cell's edge, world units.
    pub half: f32,
    /// Unit normal as three 10-bit signed fields, `x` lowest.
    pub normal: u32,
    /// RGB8, `r` lowest: the final colour when [`FINAL_COLOUR`] is set in
    /// `flags`, else the base colour the shader lights by the cube face.
    pub rgb: u32,
    /// The leaf index.
    pub id: u32,
    /// [`FINAL_COLOUR`]; bits 8..16 the surface channel's offset code (0: no
    /// plane).
    pub flags: u32,
}

const _: () = assert!(std::mem::size_of::<Surfel>() == 32);

/// `Surfel::flags`: `rgb` is the leaf's final colour.
pub const FINAL_COLOUR: u32 = 1;

/// The surfels of a tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Surfels {
    /// World point the surfels' positions are relative to (the centre of the
    /// tree's cube, so that `f32` keeps the most bits where the cells are).
    pub origin: [f64; 3],
    /// One per boundary leaf, in leaf order.
    pub surfels: Vec<Surfel>,
}

/// Why a tree cannot be drawn as surfels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SurfelError(pub String);

impl std::fmt::Display for SurfelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SurfelError {}

/// Three 10-bit signed fields of a unit vector.
pub fn pack_normal(n: [f32; 3]) -> u32 {
    let q = |c: f32| ((c.clamp(-1.0, 1.0) * 511.0).round() as i32 as u32) & 0x3ff;
    q(n[0]) | q(n[1]) << 10 | q(n[2]) << 20
}

/// The unit vector of [`pack_normal`]'s fields (as the shader decodes them).
#[cfg(test)]
fn unpack_normal(p: u32) -> [f32; 3] {
    let f = |s: u32| (((p >> s) & 0x3ff) as i32) << 22 >> 22;
    let v = [f(0) as f32, f(10) as f32, f(20) as f32];
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / l)
}

impl Surfels {
    /// The surfels of `tree`'s boundary leaves, coloured by `shading`.
    ///
    /// # Errors
    /// When `shape` is not [`SurfelShape::Cube`] and the tree stores no
    /// normals (a square or a disc needs one to be oriented), or when the
    /// shading needs a channel the tree lacks.
    pub fn new(tree: &Tree, shading: &Shading, shape: SurfelShape) -> Result<Surfels, SurfelError> {
        shading.check(tree).map_err(|e| SurfelError(e.to_string()))?;
        let ch = tree.channels();
        if shape != SurfelShape::Cube && ch.normal.is_none() {
            return Err(SurfelError(format!(
                "surfel shape {} needs the tree's normal channel to orient the surfels; this tree has none (use --surfel cube, or build with channels.normal)",
                shape.name()
            )));
        }
        let frame = tree.frame();
        let half_root = octree_core::ROOT_EDGE as f64 / 2.0;
        let origin = frame.to_world([half_root; 3]);
        let final_colour = ch.normal.is_some() || shading.lighting == Lighting::Precomputed;
        let mut surfels = Vec::new();
        tree.for_each_leaf(|cell: CellBox, kind: NodeKind, leaf: u32| {
            if !matches!(kind, NodeKind::BoundaryVoxel | NodeKind::BoundaryTerm) {
                return;
            }
            let b = frame.cell_to_world(&cell);
            let centre = [0, 1, 2].map(|a| ((b.min[a] + b.max[a]) * 0.5 - origin[a]) as f32);
            let half = ((b.max[0] - b.min[0]) * 0.5) as f32;
            let i = leaf as usize;
            let normal = ch.normal.as_ref().map_or(0, |n| pack_normal(n.get(i)));
            let (rgb, flags) = if final_colour {
                // The CPU renderer's colour of this leaf: with a stored normal
                // or diffuse value it does not depend on the ray.
                let c = shading.shade_leaf(tree, leaf, kind, &cell, [0.0; 3], [0.0, 0.0, 1.0]);
                (c, FINAL_COLOUR)
            } else {
                let c = ch.colour.as_ref().map_or(shading.object_colour, |c| c.get(i));
                (c, 0)
            };
            let code = ch.surface.as_ref().map_or(0, |s| s.offsets[i] as u32);
            surfels.push(Surfel {
                centre,
                half,
                normal,
                rgb: rgb[0] as u32 | (rgb[1] as u32) << 8 | (rgb[2] as u32) << 16,
                id: leaf,
                flags: flags | code << 8,
            });
        });
        Ok(Surfels { origin, surfels })
    }

    /// Bytes of the surfel records.
    pub fn bytes(&self) -> u64 {
        std::mem::size_of_val(self.surfels.as_slice()) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_pack_to_within_a_thousandth() {
        for n in [
            [1.0f32, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.6, 0.0, -0.8],
            [0.577, 0.577, 0.577],
        ] {
            let m = unpack_normal(pack_normal(n));
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            for a in 0..3 {
                assert!((m[a] - n[a] / l).abs() < 2e-3, "{n:?} -> {m:?}");
            }
        }
    }
}
