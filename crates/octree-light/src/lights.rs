//! Directional lights and the ambient term: Lambert plus ambient for a unit
//! normal, and its quantisation to the diffuse channel's byte.
//!
//! Not here: filling a tree's diffuse channel (`diffuse`), colours and
//! pixels (`octree-render`).

use glam::{DVec3, Vec3};

use crate::error::LightError;

/// Most lights a scene may have.
pub const MAX_LIGHTS: usize = 4;

/// A directional light.
///
/// Invariant: `dir` is a finite unit vector pointing from the surface
/// towards the light; `intensity` is finite and `>= 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    dir: Vec3,
    intensity: f32,
}

impl Light {
    /// A light shining from direction `towards_light` (it need not be unit
    /// length) with `intensity` (1 = full white on a surface facing it).
    ///
    /// # Errors
    /// `LightError::Lights` for a non-finite or zero direction or a
    /// negative or non-finite intensity.
    pub fn new(towards_light: [f64; 3], intensity: f64) -> Result<Light, LightError> {
        if towards_light.iter().any(|c| !c.is_finite()) {
            return Err(LightError::lights(format!("light dir {towards_light:?} is not finite")));
        }
        let l = DVec3::from(towards_light).length();
        if !(l > 0.0 && l.is_finite()) {
            return Err(LightError::lights(format!(
                "light dir {towards_light:?} has zero length"
            )));
        }
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(LightError::lights(format!(
                "light intensity {intensity} must be finite and >= 0"
            )));
        }
        Ok(Light {
            dir: (DVec3::from(towards_light) / l).as_vec3(),
            intensity: intensity as f32,
        })
    }

    /// Unit direction towards the light.
    pub fn dir(&self) -> [f32; 3] {
        self.dir.to_array()
    }

    /// Intensity.
    pub fn intensity(&self) -> f32 {
        self.intensity
    }
}

/// The lights of a frame and the ambient term.
///
/// Invariant: 1 to [`MAX_LIGHTS`] lights; `ambient` finite in `[0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lights {
    lights: Vec<Light>,
    ambient: f32,
}

impl Lights {
    /// Validated lights.
    ///
    /// # Errors
    /// `LightError::Lights` for no lights, more than [`MAX_LIGHTS`], or
    /// an ambient term outside `[0, 1]`.
    pub fn new(lights: Vec<Light>, ambient: f64) -> Result<Lights, LightError> {
        if lights.is_empty() || lights.len() > MAX_LIGHTS {
            return Err(LightError::lights(format!(
                "{} lights given; 1 to {MAX_LIGHTS} are supported",
                lights.len()
            )));
        }
        if !(ambient.is_finite() && (0.0..=1.0).contains(&ambient)) {
            return Err(LightError::lights(format!("ambient {ambient} is outside [0, 1]")));
        }
        Ok(Lights {
            lights,
            ambient: ambient as f32,
        })
    }

    /// The lights.
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// The ambient term.
    pub fn ambient(&self) -> f32 {
        self.ambient
    }

    /// Lambert plus ambient for unit normal `n`, clamped to `[0, 1]`. O(lights).
    #[inline]
    pub fn intensity(&self, n: [f32; 3]) -> f32 {
        let mut i = self.ambient;
        let n = Vec3::from(n);
        for l in &self.lights {
            let c = n.dot(l.dir);
            if c > 0.0 {
                i += l.intensity * c;
            }
        }
        i.clamp(0.0, 1.0)
    }

    /// [`Lights::intensity`] quantised to the diffuse channel's `0..=255`.
    #[inline]
    pub fn intensity_u8(&self, n: [f32; 3]) -> u8 {
        (self.intensity(n) * 255.0).round() as u8
    }
}

impl Default for Lights {
    /// A key light from the upper right front and a weaker fill light from
    /// the left, ambient 0.2.
    fn default() -> Lights {
        Lights {
            lights: vec![
                Light {
                    dir: unit(Vec3::new(0.5, 0.8, 0.6)),
                    intensity: 0.75,
                },
                Light {
                    dir: unit(Vec3::new(-0.7, 0.3, 0.2)),
                    intensity: 0.3,
                },
            ],
            ambient: 0.2,
        }
    }
}

/// `v / |v|` (divided, not multiplied by the reciprocal as
/// `Vec3::normalize` does, so the default lights keep their bits).
fn unit(v: Vec3) -> Vec3 {
    v / v.length()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lights_validate() {
        assert!(Light::new([0.0; 3], 1.0).is_err());
        assert!(Light::new([f64::NAN, 1.0, 0.0], 1.0).is_err());
        assert!(Light::new([0.0, 1.0, 0.0], -1.0).is_err());
        let l = Light::new([0.0, 2.0, 0.0], 0.5).unwrap();
        assert_eq!(l.dir(), [0.0, 1.0, 0.0]);
        assert!(Lights::new(vec![], 0.2).is_err());
        assert!(Lights::new(vec![l; 5], 0.2).is_err());
        assert!(Lights::new(vec![l], 1.5).is_err());
        let ls = Lights::new(vec![l; 4], 0.25).unwrap();
        assert_eq!(ls.intensity([0.0, -1.0, 0.0]), 0.25);
        assert_eq!(ls.intensity([0.0, 1.0, 0.0]), 1.0);
        assert_eq!(ls.intensity_u8([1.0, 0.0, 0.0]), 64);
    }
}
