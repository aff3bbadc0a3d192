//! The precomputed diffuse channel (the paper's lighting mode B): one
//! intensity per leaf for fixed lights, from the stored normals.
//!
//! Not here: the lights themselves (`lights`), reading the channel at
//! render time (`octree-render`).

use octree_core::Tree;

use crate::error::LightError;
use crate::lights::Lights;

/// Fill `tree`'s diffuse channel for fixed `lights` (mode B): one intensity
/// in `0..=255` per leaf, from the stored normal. O(leaves).
///
/// # Errors
/// `LightError::NoNormals` if the tree has no normal channel; `LightError::Tree`
/// if the tree refuses the channel.
pub fn precompute_diffuse(tree: &mut Tree, lights: &Lights) -> Result<(), LightError> {
    let Some(normals) = &tree.channels().normal else {
        return Err(LightError::NoNormals);
    };
    let diffuse: Vec<u8> = (0..tree.n_leaves() as usize)
        .map(|i| lights.intensity_u8(normals.get(i)))
        .collect();
    tree.set_diffuse(Some(diffuse)).map_err(LightError::Tree)
}

#[cfg(test)]
mod tests {
    use super::*;
    use octree_core::{BuildOptions, ChannelSpec, NormalEncoding, Sphere, build};

    /// A unit ball at depth 4 with the normal channel `normal`.
    fn ball(normal: Option<NormalEncoding>) -> Tree {
        let channels = ChannelSpec {
            normal,
            ..ChannelSpec::default()
        };
        let opts = BuildOptions {
            depth: 4,
            channels,
            ..BuildOptions::default()
        };
        let ball = Sphere {
            centre: [0.0; 3],
            radius: 1.0,
            colour: [255; 3],
        };
        build(&ball, &opts, &|_| {}).unwrap()
    }

    #[test]
    fn fills_one_byte_per_leaf_from_the_normals() {
        let mut t = ball(Some(NormalEncoding::F32x3));
        let lights = Lights::default();
        precompute_diffuse(&mut t, &lights).unwrap();
        let ch = t.channels();
        let (d, n) = (ch.diffuse.as_ref().unwrap(), ch.normal.as_ref().unwrap());
        assert_eq!(d.len(), t.n_leaves() as usize);
        assert!((0..d.len()).all(|i| d[i] == lights.intensity_u8(n.get(i))));
        assert!(d.iter().any(|&v| v != d[0]), "a lit sphere is not one shade");
    }

    #[test]
    fn needs_normals() {
        let mut t = ball(None);
        let e = precompute_diffuse(&mut t, &Lights::default()).unwrap_err();
        assert!(matches!(e, LightError::NoNormals), "{e}");
        assert!(t.channels().diffuse.is_none());
    }
}
