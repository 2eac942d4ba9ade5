//! Stability sweeps: where a rasterization prepass is known to be fragile, how much the plan
//! moves. Four sweeps, each a list of plans compared with one another:
//!
//! - **perturbation**: every camera moved by 0.1 % of the scene's size along each axis and
//!   turned by 0.1 degree about its up and right axes; the largest region-level jump and the
//!   largest texture-size jump (in powers of two) against the unperturbed plan;
//! - **grazing**: a textured plane and a flat one-region terrain seen from 0 (facing) to 89.9
//!   degrees (edge-on), with checks that every requirement is finite, that the texture width
//!   (along the tilt axis) and the region level never drop as the angle grows, and that no size
//!   exceeds `max_size`;
//! - **raster**: the scene planned at several raster sizes, each against the largest: the
//!   smallest size whose plan is within one level and one power of two of it;
//! - **animation**: the scene's camera path (or, without one, a dolly and orbit from its first
//!   camera), frame by frame, with the union plan and the number of changes between frames.

mod animation;
mod charts;
mod grazing;
mod perturbation;
mod raster;

pub use animation::{AnimationFrame, AnimationSweep};
pub use charts::write_charts;
pub use grazing::{GrazingPoint, GrazingSweep, GRAZING_DROP_TOLERANCE};
pub use perturbation::{PerturbationSweep, Perturbed};
pub use raster::{RasterPoint, RasterSweep};

use animation::{animation, path_views};
use grazing::grazing;
use perturbation::perturbation;
use raster::raster;

use crate::lod::{plan_loaded, Plan, PlanRun};
use crate::prepass::Backend;
use crate::scene::{Camera, Scene};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

/// What the sweeps cover.
#[derive(Debug, Clone)]
pub struct StabilitySettings {
    /// Long sides of the raster sweep; the largest is the reference.
    pub raster_sizes: Vec<u32>,
    /// Tilt angles of the grazing sweep, degrees.
    pub grazing_angles: Vec<f32>,
    /// Frames of the synthesized animation (scenes without a camera path).
    pub frames: u32,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        Self {
            raster_sizes: vec![64, 128, 256, 512, 1024, 2048],
            grazing_angles: vec![
                0.0, 15.0, 30.0, 45.0, 60.0, 70.0, 80.0, 85.0, 88.0, 89.0, 89.5, 89.9,
            ],
            frames: 24,
        }
    }
}

/// How far one plan is from another.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanDistance {
    /// Largest difference of the mesh density at any place, in levels
    /// ([`crate::lod::ObjectPlan::leaf_levels`]: plans with different partitions compare),
    /// counting densities coarser than `min_level` on the leaf grid as `min_level` (a large
    /// region of unseen ground is coarse either way).
    pub levels: f64,
    /// Largest `|log2|` of a texture's width or height ratio.
    pub octaves: f64,
}

impl PlanDistance {
    /// How far plan `b` is from plan `a`.
    pub fn between(a: &Plan, b: &Plan) -> Self {
        let settings = a.prepass.subdivision;
        let floor = settings.min_level as f64;
        let levels = (a.objects.iter().zip(&b.objects))
            .flat_map(|(x, y)| {
                let scheme = settings.scheme;
                x.leaf_levels(scheme).into_iter().zip(y.leaf_levels(scheme))
            })
            .map(|(r, s)| (r.max(floor) - s.max(floor)).abs())
            .fold(0.0, f64::max);
        let octaves = (a.textures.iter().zip(&b.textures))
            .flat_map(|(t, u)| [(t.width, u.width), (t.height, u.height)])
            .map(|(x, y)| (y as f64 / x as f64).log2().abs())
            .fold(0.0, f64::max);
        Self { levels, octaves }
    }

    /// At most one level and one power of two apart.
    pub fn within_one(&self) -> bool {
        self.levels <= 1.0 + 1e-9 && self.octaves <= 1.0 + 1e-9
    }
}

/// `stability.json`: all four sweeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityReport {
    /// The scene file swept.
    pub scene: String,
    /// Small camera moves and turns.
    pub perturbation: PerturbationSweep,
    /// Views approaching edge-on.
    pub grazing: GrazingSweep,
    /// Prepass raster sizes.
    pub raster: RasterSweep,
    /// The camera path's frames.
    pub animation: AnimationSweep,
}

fn plan(scene: &Scene, backend: &Backend) -> Result<Plan> {
    plan_loaded(scene, backend, &PlanRun::default())
}

/// Runs the four sweeps on `scene` (the grazing one on its own scenes, with the scene's plan
/// settings), calling `step` after each plan.
pub fn stability(
    scene: &Scene,
    backend: &Backend,
    settings: &StabilitySettings,
    step: &dyn Fn(&str),
) -> Result<StabilityReport> {
    Ok(StabilityReport {
        scene: scene.path.display().to_string(),
        perturbation: perturbation(scene, backend, step).context("perturbation sweep")?,
        grazing: grazing(scene, backend, &settings.grazing_angles, step)
            .context("grazing sweep")?,
        raster: raster(scene, backend, &settings.raster_sizes, step).context("raster sweep")?,
        animation: animation(scene, backend, settings.frames, step).context("animation sweep")?,
    })
}

/// Plans the sweeps will make, for a progress bar.
pub fn plan_count(scene: &Scene, settings: &StabilitySettings) -> u64 {
    let frames = path_views(scene).map_or(settings.frames as usize, |v| v.len());
    (1 + 10 * scene.cameras.len()
        + 2 * settings.grazing_angles.len()
        + settings.raster_sizes.len()
        + frames
        + 1) as u64
}

fn with_cameras(scene: &Scene, cameras: Vec<(Camera, String)>) -> Scene {
    let mut s = scene.clone();
    (s.cameras, s.camera_names) = cameras.into_iter().unzip();
    s
}
