//! The raster sweep: the same scene planned at several raster sizes.
use super::{plan, PlanDistance};
use crate::prepass::Backend;
use crate::scene::{Resolution, Scene};
use anyhow::Result;
use serde::{Deserialize, Serialize};

/// One prepass raster size of the raster sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RasterPoint {
    /// The raster's long side.
    pub long_side: u32,
    /// The raster `[width, height]`.
    pub raster: [u32; 2],
    /// Its prepass time.
    pub prepass_ms: f64,
    /// Against the plan at the largest size.
    pub distance: PlanDistance,
}

/// The raster sweep: the same scene planned at several raster sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RasterSweep {
    /// Every size, in increasing order.
    pub points: Vec<RasterPoint>,
    /// The smallest long side whose plan is within one level and one power of two of the
    /// largest's.
    pub smallest_stable: Option<u32>,
}

pub(super) fn raster(
    scene: &Scene,
    backend: &Backend,
    sizes: &[u32],
    step: &dyn Fn(&str),
) -> Result<RasterSweep> {
    let mut sizes = sizes.to_vec();
    sizes.sort_unstable();
    sizes.dedup();
    let mut plans = Vec::new();
    for &long in &sizes {
        let r = scene.render;
        let scale = long as f64 / r.width.max(r.height) as f64;
        let raster = Resolution {
            width: ((r.width as f64 * scale).round() as u32).max(1),
            height: ((r.height as f64 * scale).round() as u32).max(1),
        };
        let mut s = scene.clone();
        s.raster = raster;
        let p = plan(&s, backend)?;
        step("raster");
        plans.push((long, raster, p));
    }
    let Some((_, _, reference)) = plans.last() else {
        anyhow::bail!("no raster sizes to sweep");
    };
    let points: Vec<RasterPoint> = plans
        .iter()
        .map(|(long, raster, p)| RasterPoint {
            long_side: *long,
            raster: [raster.width, raster.height],
            prepass_ms: p.prepass.millis,
            distance: PlanDistance::between(reference, p),
        })
        .collect();
    // The smallest size from which every larger one stays within one of the reference.
    let smallest_stable = points
        .iter()
        .rposition(|p| !p.distance.within_one())
        .map_or(Some(0), |i| Some(i + 1))
        .and_then(|i| points.get(i))
        .map(|p| p.long_side);
    Ok(RasterSweep {
        points,
        smallest_stable,
    })
}
