//! Shading: Lambert plus ambient under 1 to 4 directional lights, in the
//! paper's two modes (normals read at render time, or a diffuse intensity
//! precomputed per leaf for fixed lights), with per-voxel or per-object
//! colour.
//!
//! Normals, in order of preference: the tree's normal channel (the builder
//! stores the surface normal for boundary voxels and the root-face normal for
//! boundary terms); without one, a boundary term takes the normal of its face
//! on the scene box that the ray sees, and every other leaf the normal of the
//! cell face the ray entered through. The world <-> integer transform is a
//! uniform scale plus an offset, so directions are the same in both frames.
//!
//! Not here: tracing (see `octree_trace`), colour coherence (a schedule),
//! the lights themselves and the precomputed diffuse channel
//! (`octree_light`).

use octree_core::{CellBox, NodeKind, ROOT_EDGE, Tree};

use octree_light::Lights;

use crate::error::RenderError;

/// Where the diffuse intensity comes from (the paper's two modes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Lighting {
    /// Mode A: Lambert from the normal at render time.
    #[default]
    Normals,
    /// Mode B: the tree's precomputed diffuse channel (see
    /// [`octree_light::precompute_diffuse`]); the lights are fixed when it is
    /// filled.
    Precomputed,
}

/// How hits become colours.
#[derive(Clone, Debug, PartialEq)]
pub struct Shading {
    /// Lights and ambient (mode A; mode B baked them into the tree).
    pub lights: Lights,
    /// Mode A or B.
    pub lighting: Lighting,
    /// Colour of every leaf when the tree has no colour channel.
    pub object_colour: [u8; 3],
    /// Colour of pixels whose ray hits nothing.
    pub background: [u8; 3],
}

impl Default for Shading {
    fn default() -> Shading {
        Shading {
            lights: Lights::default(),
            lighting: Lighting::Normals,
            object_colour: [200, 200, 200],
            background: [24, 26, 32],
        }
    }
}

impl Shading {
    /// Check that `tree` carries what this shading reads.
    ///
    /// # Errors
    /// `RenderErrorKind::Tree` for precomputed lighting on a tree without a
    /// diffuse channel.
    pub fn check(&self, tree: &Tree) -> Result<(), RenderError> {
        if self.lighting == Lighting::Precomputed && tree.channels().diffuse.is_none() {
            return Err(RenderError::new(crate::RenderErrorKind::Tree(
                "precomputed lighting needs a diffuse channel (build with diffuse: true, or use normals)".into(),
            )));
        }
        Ok(())
    }

    /// The intensity of every 16-bit octahedral normal code under these
    /// lights, for a tree whose normals are `Oct16` and are what it is
    /// shaded from (not a precomputed diffuse term): the table
    /// [`Shading::shade_leaf_in`] reads instead of decoding a normal and
    /// summing the lights at every hit, the same values bit for bit
    /// (`Lights::intensity` of `oct_decode` of the code). `None` for other
    /// trees. 65,536 entries, made on the pool's threads.
    pub fn oct16_table(&self, tree: &Tree) -> Option<Vec<f32>> {
        use rayon::prelude::*;
        let ch = tree.channels();
        if self.lighting == Lighting::Precomputed && ch.diffuse.is_some() {
            return None;
        }
        let Some(octree_core::Normals::Oct16(_)) = &ch.normal else {
            return None;
        };
        Some(
            (0..=u16::MAX as u32)
                .into_par_iter()
                .map(|c| self.lights.intensity(octree_core::channel::oct_decode(c, 8)))
                .collect(),
        )
    }

    /// [`Shading::shade_leaf`], reading the intensity from `table` (this
    /// shading's [`Shading::oct16_table`] for `tree`) when there is one:
    /// the same colour.
    #[inline]
    #[allow(clippy::too_many_arguments)] // shade_leaf's arguments and the table.
    pub fn shade_leaf_in(
        &self,
        tree: &Tree,
        leaf: u32,
        kind: NodeKind,
        cell: &CellBox,
        origin: [f64; 3],
        dir: [f64; 3],
        table: Option<&[f32]>,
    ) -> [u8; 3] {
        let ch = tree.channels();
        let i = leaf as usize;
        let base = ch.colour.as_ref().map_or(self.object_colour, |c| c.get(i));
        let intensity = match (self.lighting, &ch.diffuse, table, &ch.normal) {
            (Lighting::Precomputed, Some(d), _, _) => d[i] as f32 / 255.0,
            // The table is `oct16_table`'s: `intensity` of each code's normal.
            (_, _, Some(t), Some(octree_core::Normals::Oct16(codes))) => t[codes[i] as usize],
            _ => {
                let n = match &ch.normal {
                    Some(nm) => nm.get(i),
                    None => unstored_normal(kind, cell, origin, dir),
                };
                self.lights.intensity(n)
            }
        };
        base.map(|c| channel(c as f32 * intensity))
    }

    /// Whether [`Shading::shade_leaf`] on `tree` depends on the leaf alone
    /// (not on its cell or the ray): a stored normal, or the precomputed
    /// diffuse term.
    pub fn colour_per_leaf(&self, tree: &Tree) -> bool {
        let ch = tree.channels();
        ch.normal.is_some() || (self.lighting == Lighting::Precomputed && ch.diffuse.is_some())
    }

    /// The colour of leaf `leaf` (of kind `kind`, cell `cell`) seen along the
    /// integer-frame ray `origin + t dir`. The tree must have passed
    /// [`Shading::check`]. O(lights), no allocation.
    #[inline]
    pub fn shade_leaf(
        &self,
        tree: &Tree,
        leaf: u32,
        kind: NodeKind,
        cell: &CellBox,
        origin: [f64; 3],
        dir: [f64; 3],
    ) -> [u8; 3] {
        self.shade_leaf_in(tree, leaf, kind, cell, origin, dir, None)
    }
}

/// `x.round().clamp(0.0, 255.0) as u8` (half away from zero; NaN and
/// negatives give 0) without the library call `round` is on baseline
/// x86-64, three per shaded pixel: 24 instructions a pixel less on the
/// iso512 frame (callgrind, 800x600, 44 % of the pixels hit). Truncation,
/// then the exact fraction decides (`x - trunc(x)` is exact below 2^24).
#[inline]
pub(crate) fn channel(x: f32) -> u8 {
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    if x >= 255.0 {
        return 255;
    }
    let t = x as u32;
    (t + (x - t as f32 >= 0.5) as u32) as u8
}

/// The normal of a leaf without a stored one: for a boundary term, its face
/// on the scene box facing the ray (the entry face when that is one);
/// otherwise the face the ray entered through.
fn unstored_normal(kind: NodeKind, cell: &CellBox, origin: [f64; 3], dir: [f64; 3]) -> [f32; 3] {
    let entry = entry_face_normal(cell, origin, dir);
    if kind != NodeKind::BoundaryTerm {
        return entry;
    }
    let o = cell.origin();
    let e = cell.edge();
    let on_root = |axis: usize, sign: f32| {
        if sign < 0.0 {
            o[axis] == 0
        } else {
            o[axis] + e == ROOT_EDGE
        }
    };
    let axis = entry.iter().position(|&c| c != 0.0).unwrap_or(2);
    if on_root(axis, entry[axis]) {
        return entry;
    }
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            if on_root(axis, sign) && (sign as f64) * dir[axis] < 0.0 {
                let mut n = [0.0; 3];
                n[axis] = sign;
                return n;
            }
        }
    }
    entry
}

/// The outward normal of the face of `cell` through which the integer-frame
/// ray `origin + t dir` enters it: the axis whose slab is entered last. For a
/// ray starting inside the cell, the face facing back along the ray's
/// largest component. O(1).
pub fn entry_face_normal(cell: &CellBox, origin: [f64; 3], dir: [f64; 3]) -> [f32; 3] {
    let lo = cell.origin().map(f64::from);
    let e = cell.edge() as f64;
    let mut best = (f64::NEG_INFINITY, 2usize);
    for a in 0..3 {
        if dir[a] == 0.0 {
            continue;
        }
        let face = if dir[a] > 0.0 { lo[a] } else { lo[a] + e };
        let t = (face - origin[a]) / dir[a];
        if t > best.0 {
            best = (t, a);
        }
    }
    let axis = if best.0 < 0.0 {
        // Inside the cell: the largest component decides.
        let m = dir.map(f64::abs);
        if m[0] >= m[1] && m[0] >= m[2] {
            0
        } else if m[1] >= m[2] {
            1
        } else {
            2
        }
    } else {
        best.1
    };
    let mut n = [0.0f32; 3];
    n[axis] = if dir[axis] > 0.0 { -1.0 } else { 1.0 };
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every leaf of a sphere with 16-bit normals (and colours) shaded
    /// through the frame's table is `shade_leaf`'s colour, under several
    /// lights; the table is made only for such trees.
    #[test]
    fn the_oct16_table_shades_as_shade_leaf() {
        use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Sphere, build};
        let tree_with = |normal| {
            let opts = BuildOptions {
                depth: 6,
                form: Form::Shell,
                channels: ChannelSpec {
                    normal: Some(normal),
                    colour: Some(ColourEncoding::Rgb8),
                    ..ChannelSpec::default()
                },
                ..BuildOptions::default()
            };
            let ball = Sphere {
                centre: [0.1, -0.2, 0.05],
                radius: 0.9,
                colour: [180, 90, 40],
            };
            build(&ball, &opts, &|_| {}).unwrap()
        };
        let tree = tree_with(NormalEncoding::Oct16);
        let lights = [
            Lights::default(),
            Lights::new(
                vec![
                    octree_light::Light::new([0.3, -0.9, 0.2], 0.8).unwrap(),
                    octree_light::Light::new([-0.5, 0.1, -0.8], 0.45).unwrap(),
                ],
                0.05,
            )
            .unwrap(),
        ];
        let mut checked = 0;
        for l in lights {
            let sh = Shading {
                lights: l,
                ..Shading::default()
            };
            let table = sh.oct16_table(&tree).expect("Oct16 normals get a table");
            tree.for_each_leaf(|cell, kind, leaf| {
                let (o, d) = ([1.0, 2.0, 3.0], [0.0, 0.0, 1.0]);
                let want = sh.shade_leaf(&tree, leaf, kind, &cell, o, d);
                assert_eq!(sh.shade_leaf_in(&tree, leaf, kind, &cell, o, d, Some(&table)), want);
                checked += 1;
            });
        }
        assert!(checked > 1000, "{checked} leaves");
        assert!(
            Shading::default()
                .oct16_table(&tree_with(NormalEncoding::Oct32))
                .is_none()
        );
    }

    #[test]
    fn channel_equals_round_clamp() {
        let reference = |x: f32| x.round().clamp(0.0, 255.0) as u8;
        let mut vals = vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            254.5,
            255.0,
            255.5,
            300.0,
            -3.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        // Every half-integer and its neighbours, and a dense sweep.
        for k in -2..=300 {
            let h = k as f32 + 0.5;
            vals.extend([
                h,
                f32::from_bits(h.to_bits() - 1),
                f32::from_bits(h.to_bits() + 1),
                k as f32,
            ]);
        }
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..2_000_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            vals.push((x >> 40) as f32 / (1u64 << 24) as f32 * 300.0 - 20.0);
        }
        for v in vals {
            assert_eq!(channel(v), reference(v), "channel({v})");
        }
    }

    #[test]
    fn entry_face_is_the_last_slab_entered() {
        let c = CellBox::from_cell([1, 1, 1], 2).unwrap(); // [4096, 8192)^3
        assert_eq!(
            entry_face_normal(&c, [0.0, 5000.0, 5000.0], [1.0, 0.0, 0.0]),
            [-1.0, 0.0, 0.0]
        );
        assert_eq!(
            entry_face_normal(&c, [5000.0, 9000.0, 5000.0], [0.0, -1.0, 0.1]),
            [0.0, 1.0, 0.0]
        );
        // Diagonal from below in z, more steeply than in x.
        assert_eq!(
            entry_face_normal(&c, [4000.0, 5000.0, 0.0], [0.1, 0.0, 1.0]),
            [0.0, 0.0, -1.0]
        );
        // From inside.
        assert_eq!(entry_face_normal(&c, [5000.0; 3], [0.0, 0.0, -2.0]), [0.0, 0.0, 1.0]);
    }
}
