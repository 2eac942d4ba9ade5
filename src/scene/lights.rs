//! The scene's lights: one sun and the sky. The evaluation renderer shades with them, the
//! Cycles referee sets them up the same way, and the prepass traces the sun's shadows (ground
//! that no camera sees but that shadows what a camera sees is planned from those shadows).

use super::format::LightsFile;
use anyhow::{bail, Result};
use glam::Vec3;

/// The sun and the sky, as the renderer, the Cycles script and the shadow pass use them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Unit vector towards the sun.
    pub sun_direction: Vec3,
    /// Sun irradiance on a surface facing it (linear RGB); zero for no sun (and no shadows).
    pub sun: Vec3,
    /// Uniform sky irradiance (no occlusion): the ambient term.
    pub ambient: Vec3,
    /// Radiance of rays that miss everything, at the horizon and straight up.
    pub sky_horizon: Vec3,
    /// Sky radiance at the zenith, linear RGB.
    pub sky_zenith: Vec3,
}

/// The lights of a scene that names none. Documented in the guide (docs/src/scene-format.md); tests derive expected
/// pixels from it.
pub const DEFAULT_LIGHTING: Lighting = Lighting {
    sun_direction: Vec3::new(-0.408_248_3, 0.816_496_6, 0.408_248_3),
    sun: Vec3::new(1.0, 0.96, 0.9),
    ambient: Vec3::new(0.25, 0.28, 0.33),
    sky_horizon: Vec3::new(0.75, 0.8, 0.88),
    sky_zenith: Vec3::new(0.3, 0.45, 0.75),
};

impl Lighting {
    /// The scene file's lights over the defaults, checked: finite, non-negative colours and a
    /// sun direction that is not zero (normalized here).
    pub fn from_file(file: &LightsFile) -> Result<Self> {
        let d = DEFAULT_LIGHTING;
        let colour = |name: &str, v: Option<[f32; 3]>, default: Vec3| -> Result<Vec3> {
            let c = v.map_or(default, Vec3::from);
            if !c.is_finite() || c.min_element() < 0.0 {
                bail!(
                    "lights.{name} {:?} must be finite and non-negative",
                    c.to_array()
                );
            }
            Ok(c)
        };
        let direction = file.sun_direction.map_or(d.sun_direction, Vec3::from);
        if !direction.is_finite() || direction.length() < 1e-6 {
            bail!(
                "lights.sun_direction {:?} must be a finite, non-zero vector (towards the sun)",
                direction.to_array()
            );
        }
        Ok(Self {
            sun_direction: direction.normalize(),
            sun: colour("sun", file.sun, d.sun)?,
            ambient: colour("ambient", file.ambient, d.ambient)?,
            sky_horizon: colour("sky_horizon", file.sky_horizon, d.sky_horizon)?,
            sky_zenith: colour("sky_zenith", file.sky_zenith, d.sky_zenith)?,
        })
    }

    /// Whether there is a sun to cast shadows.
    pub fn has_sun(&self) -> bool {
        self.sun.max_element() > 0.0
    }

    /// Radiance of the sky in direction `d`: horizon to zenith, and the horizon colour below it.
    pub fn sky(&self, d: Vec3) -> Vec3 {
        self.sky_horizon.lerp(self.sky_zenith, d.y.max(0.0))
    }
}
