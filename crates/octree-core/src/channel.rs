//! Attribute channels of boundary leaves: normal, colour, precomputed
//! diffuse, and the sub-voxel surface plane (`surface`).
//!
//! Each channel is an array indexed by leaf index and exists only when a scene
//! asks for it ("model only what a scene needs"). Not here: shading (see
//! `octree-render`).

pub use crate::surface::{SurfaceEncoding, Surfaces};

/// How normals are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NormalEncoding {
    /// Three `f32`: 12 bytes, exact to the builder's value.
    F32x3,
    /// Octahedral, 16 bits per component: 4 bytes, error below 0.005 degrees.
    Oct32,
    /// Octahedral, 8 bits per component: 2 bytes, error below about 1 degree.
    Oct16,
}

impl NormalEncoding {
    /// Bytes per stored normal.
    pub fn bytes(self) -> usize {
        match self {
            NormalEncoding::F32x3 => 12,
            NormalEncoding::Oct32 => 4,
            NormalEncoding::Oct16 => 2,
        }
    }

    /// `n` as a channel of this encoding stores and returns it: what
    /// `Normals::encode(self, &[n]).get(0)` gives, without the channel.
    pub fn quantise(self, n: [f32; 3]) -> [f32; 3] {
        match self {
            NormalEncoding::F32x3 => n,
            NormalEncoding::Oct32 => oct_decode(oct_encode(n, 16), 16),
            NormalEncoding::Oct16 => oct_decode(oct_encode(n, 8), 8),
        }
    }
}

/// How colours are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ColourEncoding {
    /// Three bytes per leaf.
    Rgb8,
    /// One byte per leaf into a palette of at most 256 colours; the builder
    /// falls back to `Rgb8` when a scene has more colours.
    Palette,
}

/// Which channels a tree carries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ChannelSpec {
    /// Normals, if any.
    pub normal: Option<NormalEncoding>,
    /// Colours, if any.
    pub colour: Option<ColourEncoding>,
    /// A precomputed diffuse intensity per leaf (0..=255), filled by the
    /// renderer for fixed lights.
    pub diffuse: bool,
    /// The surface's plane inside each boundary leaf (needs `normal`, whose
    /// values become the planes' normals).
    pub surface: Option<SurfaceEncoding>,
}

/// Stored normals.
#[derive(Clone, Debug, PartialEq)]
pub enum Normals {
    /// See [`NormalEncoding::F32x3`].
    F32x3(Vec<[f32; 3]>),
    /// See [`NormalEncoding::Oct32`].
    Oct32(Vec<u32>),
    /// See [`NormalEncoding::Oct16`].
    Oct16(Vec<u16>),
}

impl Normals {
    /// Encode unit normals (zero vectors stay zero only for `F32x3`).
    pub fn encode(enc: NormalEncoding, normals: &[[f32; 3]]) -> Normals {
        match enc {
            NormalEncoding::F32x3 => Normals::F32x3(normals.to_vec()),
            NormalEncoding::Oct32 => Normals::Oct32(normals.iter().map(|n| oct_encode(*n, 16)).collect()),
            NormalEncoding::Oct16 => Normals::Oct16(normals.iter().map(|n| oct_encode(*n, 8) as u16).collect()),
        }
    }

    /// An empty channel with room for `n` normals.
    pub fn with_capacity(enc: NormalEncoding, n: usize) -> Normals {
        match enc {
            NormalEncoding::F32x3 => Normals::F32x3(Vec::with_capacity(n)),
            NormalEncoding::Oct32 => Normals::Oct32(Vec::with_capacity(n)),
            NormalEncoding::Oct16 => Normals::Oct16(Vec::with_capacity(n)),
        }
    }

    /// Encode and append one normal, exactly as [`Normals::encode`] would.
    #[inline]
    pub fn push(&mut self, n: [f32; 3]) {
        match self {
            Normals::F32x3(v) => v.push(n),
            Normals::Oct32(v) => v.push(oct_encode(n, 16)),
            Normals::Oct16(v) => v.push(oct_encode(n, 8) as u16),
        }
    }

    /// The encoding.
    pub fn encoding(&self) -> NormalEncoding {
        match self {
            Normals::F32x3(_) => NormalEncoding::F32x3,
            Normals::Oct32(_) => NormalEncoding::Oct32,
            Normals::Oct16(_) => NormalEncoding::Oct16,
        }
    }

    /// Number of normals.
    pub fn len(&self) -> usize {
        match self {
            Normals::F32x3(v) => v.len(),
            Normals::Oct32(v) => v.len(),
            Normals::Oct16(v) => v.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The normal of leaf `i`, decoded. O(1).
    ///
    /// # Panics
    /// If `i >= len()`.
    #[inline]
    pub fn get(&self, i: usize) -> [f32; 3] {
        match self {
            Normals::F32x3(v) => v[i],
            Normals::Oct32(v) => oct_decode(v[i], 16),
            Normals::Oct16(v) => oct_decode(v[i] as u32, 8),
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.len() * self.encoding().bytes()
    }
}

/// Stored colours.
#[derive(Clone, Debug, PartialEq)]
pub enum Colours {
    /// One RGB triple per leaf.
    Rgb8(Vec<[u8; 3]>),
    /// A palette and one index per leaf.
    Palette {
        /// At most 256 colours.
        palette: Vec<[u8; 3]>,
        /// Index into `palette` per leaf.
        index: Vec<u8>,
    },
}

impl Colours {
    /// Encode colours; `Palette` falls back to `Rgb8` past 256 distinct colours.
    pub fn encode(enc: ColourEncoding, colours: &[[u8; 3]]) -> Colours {
        if enc == ColourEncoding::Palette {
            // At most 257 distinct colours are ever collected, so this costs no
            // copy of the leaves' colours.
            let mut set = std::collections::BTreeSet::new();
            for c in colours {
                set.insert(*c);
                if set.len() > 256 {
                    break;
                }
            }
            let palette: Vec<[u8; 3]> = set.into_iter().collect();
            if palette.len() <= 256 {
                let index = colours
                    .iter()
                    .map(|c| palette.binary_search(c).expect("colour is in the palette") as u8)
                    .collect();
                return Colours::Palette { palette, index };
            }
        }
        Colours::Rgb8(colours.to_vec())
    }

    /// Number of leaves covered.
    pub fn len(&self) -> usize {
        match self {
            Colours::Rgb8(v) => v.len(),
            Colours::Palette { index, .. } => index.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Colour of leaf `i`. O(1).
    ///
    /// # Panics
    /// If `i >= len()` (indices into the palette are validated at load).
    #[inline]
    pub fn get(&self, i: usize) -> [u8; 3] {
        match self {
            Colours::Rgb8(v) => v[i],
            Colours::Palette { palette, index } => palette[index[i] as usize],
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        match self {
            Colours::Rgb8(v) => v.len() * 3,
            Colours::Palette { palette, index } => palette.len() * 3 + index.len(),
        }
    }
}

/// The attribute channels of a tree; each `None` unless the scene asked.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Channels {
    /// Normals.
    pub normal: Option<Normals>,
    /// Colours.
    pub colour: Option<Colours>,
    /// Precomputed diffuse intensity, 0..=255 per leaf.
    pub diffuse: Option<Vec<u8>>,
    /// The surface planes (offsets along the normals).
    pub surface: Option<Surfaces>,
}

impl Channels {
    /// The spec these channels satisfy.
    pub fn spec(&self) -> ChannelSpec {
        ChannelSpec {
            normal: self.normal.as_ref().map(Normals::encoding),
            colour: self.colour.as_ref().map(|c| match c {
                Colours::Rgb8(_) => ColourEncoding::Rgb8,
                Colours::Palette { .. } => ColourEncoding::Palette,
            }),
            diffuse: self.diffuse.is_some(),
            surface: self.surface.as_ref().map(Surfaces::encoding),
        }
    }

    /// Channels with every element selected by `keep` (leaf indices in
    /// increasing order), in that order. A palette keeps only the colours
    /// still used, re-encoded exactly as [`Colours::encode`] would encode the
    /// selected colours, so a selection equals a fresh build of those leaves.
    /// The surface's fitting error is kept as it was (an upper bound).
    pub(crate) fn select(&self, keep: &[u32]) -> Channels {
        let pick = |i: &u32| *i as usize;
        Channels {
            normal: self.normal.as_ref().map(|n| match n {
                Normals::F32x3(v) => Normals::F32x3(keep.iter().map(|i| v[pick(i)]).collect()),
                Normals::Oct32(v) => Normals::Oct32(keep.iter().map(|i| v[pick(i)]).collect()),
                Normals::Oct16(v) => Normals::Oct16(keep.iter().map(|i| v[pick(i)]).collect()),
            }),
            colour: self.colour.as_ref().map(|c| match c {
                Colours::Rgb8(v) => Colours::Rgb8(keep.iter().map(|i| v[pick(i)]).collect()),
                Colours::Palette { .. } => {
                    let kept: Vec<[u8; 3]> = keep.iter().map(|i| c.get(pick(i))).collect();
                    Colours::encode(ColourEncoding::Palette, &kept)
                }
            }),
            diffuse: self.diffuse.as_ref().map(|d| keep.iter().map(|i| d[pick(i)]).collect()),
            surface: self.surface.as_ref().map(|s| Surfaces {
                offsets: keep.iter().map(|i| s.offsets[pick(i)]).collect(),
                fit: s.fit,
            }),
        }
    }

    /// Bytes held per channel: (normal, colour, diffuse, surface).
    pub fn bytes(&self) -> (usize, usize, usize, usize) {
        (
            self.normal.as_ref().map_or(0, Normals::bytes),
            self.colour.as_ref().map_or(0, Colours::bytes),
            self.diffuse.as_ref().map_or(0, Vec::len),
            self.surface.as_ref().map_or(0, Surfaces::bytes),
        )
    }
}

/// Octahedral encoding of a unit vector into two `bits`-bit components, packed
/// as `u << bits | v`. Zero and non-finite vectors encode as +Z.
pub fn oct_encode(n: [f32; 3], bits: u32) -> u32 {
    let l1 = n[0].abs() + n[1].abs() + n[2].abs();
    let (mut x, mut y, z) = if l1 > 0.0 && l1.is_finite() {
        (n[0] / l1, n[1] / l1, n[2] / l1)
    } else {
        (0.0, 0.0, 1.0)
    };
    if z < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * sign(ox);
        y = (1.0 - ox.abs()) * sign(oy);
    }
    let max = ((1u32 << bits) - 1) as f32;
    let q = |v: f32| (((v.clamp(-1.0, 1.0) * 0.5 + 0.5) * max).round() as u32).min(max as u32);
    (q(x) << bits) | q(y)
}

/// Inverse of [`oct_encode`]; the result has unit length.
pub fn oct_decode(code: u32, bits: u32) -> [f32; 3] {
    let max = ((1u32 << bits) - 1) as f32;
    let mask = (1u32 << bits) - 1;
    let mut x = ((code >> bits) & mask) as f32 / max * 2.0 - 1.0;
    let mut y = (code & mask) as f32 / max * 2.0 - 1.0;
    let z = 1.0 - x.abs() - y.abs();
    if z < 0.0 {
        let (ox, oy) = (x, y);
        x = (1.0 - oy.abs()) * sign(ox);
        y = (1.0 - ox.abs()) * sign(oy);
    }
    let len = (x * x + y * y + z * z).sqrt();
    [x / len, y / len, z / len]
}

fn sign(v: f32) -> f32 {
    if v >= 0.0 { 1.0 } else { -1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Angle in degrees, in f64 from the cross and dot products: an f32
    /// `acos` near 1 cannot resolve angles below about 0.02 degrees.
    fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
        let (a, b) = (a.map(f64::from), b.map(f64::from));
        let cross = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
        let cos = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        sin.atan2(cos).to_degrees()
    }

    #[test]
    fn octahedral_error_bounds() {
        let mut worst16: f64 = 0.0;
        let mut worst32: f64 = 0.0;
        let mut s = 12345u64;
        for _ in 0..20000 {
            let mut v = [0.0f32; 3];
            for c in v.iter_mut() {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                *c = ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0;
            }
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if l < 1e-3 {
                continue;
            }
            let n = v.map(|c| c / l);
            worst16 = worst16.max(angle_deg(n, oct_decode(oct_encode(n, 8), 8)));
            worst32 = worst32.max(angle_deg(n, oct_decode(oct_encode(n, 16), 16)));
        }
        // The bounds stated on `NormalEncoding`.
        assert!(worst16 < 1.0, "oct16 worst {worst16}");
        assert!(worst32 < 0.005, "oct32 worst {worst32}");
    }

    #[test]
    fn palette_falls_back_past_256_colours() {
        let few = vec![[1, 2, 3], [4, 5, 6], [1, 2, 3]];
        let c = Colours::encode(ColourEncoding::Palette, &few);
        assert!(matches!(c, Colours::Palette { .. }));
        assert_eq!(c.get(2), [1, 2, 3]);
        let many: Vec<[u8; 3]> = (0..300u32).map(|i| [i as u8, (i >> 8) as u8, 0]).collect();
        assert!(matches!(
            Colours::encode(ColourEncoding::Palette, &many),
            Colours::Rgb8(_)
        ));
    }
}
