//! Per-region subdivision levels from the prepass's world-position footprint.
//!
//! Per footprint the prepass stores `sigma_min`, the world length that one rendered pixel spans
//! in its finest screen direction; per region lodplan keeps the smallest over all footprints
//! (direct, through glass, reflected) and views: the worst pixel. A step of the plan's scheme shrinks edges by `s` (sqrt(3) for sqrt(3), 2 for
//! Loop and Catmull-Clark; written sqrt(3) below), so:
//!
//! - `edge` (the paper's): the smallest `L` with `e0 * stretch / sqrt(3)^L <= pixel_error * sigma`,
//!   `e0` the longest base edge (the cell diagonal) and `stretch = sqrt(1 + slope^2)` for the
//!   region's steepest slope (a displaced edge is longer than its (u, v) shadow);
//! - `error` (beyond the paper): the smallest `L` with `K h_L^2 / 8 <= pixel_error * sigma`, the
//!   classic bound on how far a linear interpolant with edges `h_L = e0 / sqrt(3)^L` strays from a
//!   surface whose second derivatives are at most `K` (measured on the height map per region):
//!   flat regions need nothing, cliffs need much.
//!
//! Both are capped by `max_level` and by the height map: no level beyond the first whose vertex
//! spacing (the shortest base edge over sqrt(3)^L) is at most one texel, since finer detail does
//! not exist. (Stopping one level short, above a texel, undersamples the map: on the demo DEM
//! that level still differs from the next by an MSE of 289 in the rendered image.) Regions no
//! pixel sees get `min_level`.

use crate::prepass::{Footprints, Source};
use crate::scene::{LevelMetric, Scene, SubdivisionSettings};
use crate::terrain::Terrain;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LevelLimit {
    MaxLevel,
    /// The height map's texel spacing.
    Heightmap,
}

/// What lodplan decided for one region, with both metrics' answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionPlan {
    pub index: u32,
    pub level: u32,
    pub status: super::Visibility,
    pub pixels: u64,
    /// The worst pixel's world units per rendered pixel; `null` when unseen.
    pub world_per_pixel: Option<f64>,
    /// Where that pixel was observed.
    pub source: Source,
    /// The level under each metric, after the caps.
    pub edge_level: u32,
    pub error_level: u32,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub limited_by: Option<LevelLimit>,
}

/// The finest footprint seen of one region (of a terrain; a mesh is one region).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionFootprint {
    /// Smallest world length per rendered pixel; infinite when no footprint had a finite one.
    pub sigma: f64,
    /// Footprints of the region.
    pub pixels: u64,
    /// Where the smallest was observed (the earliest source seen when none was finite).
    pub source: Source,
}

impl RegionFootprint {
    pub const UNSEEN: Self = Self {
        sigma: f64::INFINITY,
        pixels: 0,
        source: Source::Unseen,
    };

    fn add(&mut self, sigma: f64, source: Source) {
        let sigma = if sigma.is_finite() && sigma > 0.0 {
            sigma
        } else {
            f64::INFINITY
        };
        *self = self.merge(Self {
            sigma,
            pixels: 1,
            source,
        });
    }

    /// Both footprints together: the finer of the two (on a tie the earlier source, so that
    /// the order of views does not matter), their counts summed.
    pub fn merge(self, other: Self) -> Self {
        let finer = if (other.sigma, other.source) < (self.sigma, self.source) {
            other
        } else {
            self
        };
        Self {
            pixels: self.pixels + other.pixels,
            ..finer
        }
    }
}

/// Per object (scene order), per region (one for a mesh), the finest footprint of one view.
pub fn object_footprints(scene: &Scene, view: &[Footprints]) -> Vec<Vec<RegionFootprint>> {
    let mut out: Vec<Vec<RegionFootprint>> = scene
        .objects
        .iter()
        .map(|o| vec![RegionFootprint::UNSEEN; o.region_count()])
        .collect();
    for set in view {
        for (ids, footprint) in set.ids.iter().zip(&set.world_footprint) {
            let Some(object) = (ids[0] as usize).checked_sub(1) else {
                continue;
            };
            if let Some(slot) = out.get_mut(object).and_then(|r| r.get_mut(ids[1] as usize)) {
                slot.add(footprint[0] as f64, set.source);
            }
        }
    }
    out
}

/// Levels for every region of a terrain.
pub fn region_levels(
    terrain: &Terrain,
    footprints: &[RegionFootprint],
    settings: &SubdivisionSettings,
) -> Vec<RegionPlan> {
    let [nx, nz] = terrain.base_cells();
    let (cell_w, cell_h) = terrain.world_extent(1.0 / nx as f32, 1.0 / nz as f32);
    let (texel_w, texel_h) = terrain.world_extent(
        1.0 / (terrain.heightmap.width - 1) as f32,
        1.0 / (terrain.heightmap.height - 1) as f32,
    );
    let (cell_w, cell_h, texel) = (cell_w as f64, cell_h as f64, texel_w.min(texel_h) as f64);
    let diagonal = cell_w.hypot(cell_h);
    // Local-space texel spacing: slopes and curvatures are ratios, unchanged by a uniform scale.
    let local_texel = (terrain.size.x as f64 / (terrain.heightmap.width - 1) as f64)
        .min(terrain.size.y as f64 / (terrain.heightmap.height - 1) as f64);
    let height_scale = terrain.height_scale.abs() as f64;
    let shrink = settings.scheme.edge_shrink();
    let heightmap_cap = levels_until(cell_w.min(cell_h) / texel, shrink);
    let cap = settings.max_level.min(heightmap_cap);
    let pixel_error = settings.pixel_error as f64;
    footprints
        .iter()
        .enumerate()
        .map(|(r, footprint)| {
            let RegionFootprint {
                sigma,
                pixels,
                source,
            } = *footprint;
            let seen = pixels > 0 && sigma.is_finite();
            let (lo, hi) = terrain.region_rect(r as u32);
            let clamp = |level: u32| level.clamp(settings.min_level, cap.max(settings.min_level));
            let (edge, error) = if seen {
                let slope = terrain.heightmap.max_first_difference(lo, hi) as f64 * height_scale
                    / local_texel;
                let curvature = terrain.heightmap.max_second_difference(lo, hi) as f64
                    * height_scale
                    / (local_texel * local_texel)
                    * (local_texel / texel); // per world unit: undo the transform's scale
                let edge =
                    levels_until(diagonal * slope.hypot(1.0) / (pixel_error * sigma), shrink);
                let error = levels_until(
                    (curvature * diagonal * diagonal / (8.0 * pixel_error * sigma)).sqrt(),
                    shrink,
                );
                (edge, error)
            } else {
                (settings.min_level, settings.min_level)
            };
            let wanted = match settings.metric {
                LevelMetric::Edge => edge,
                LevelMetric::Error => error,
            };
            let limited_by = if !seen || wanted <= cap {
                None
            } else if cap == settings.max_level && settings.max_level < heightmap_cap {
                Some(LevelLimit::MaxLevel)
            } else {
                Some(LevelLimit::Heightmap)
            };
            RegionPlan {
                index: r as u32,
                level: clamp(wanted),
                status: if seen {
                    super::Visibility::Seen
                } else {
                    super::Visibility::Unseen
                },
                pixels,
                world_per_pixel: seen.then_some(sigma),
                source: if seen { source } else { Source::Unseen },
                edge_level: clamp(edge),
                error_level: clamp(error),
                limited_by,
            }
        })
        .collect()
}

/// The smallest number of steps, each shrinking edges by `shrink`, that shrinks a length by at
/// least `ratio`: `ceil(log_shrink(ratio))`, 0 for ratios up to 1 (with a little slack for
/// float noise).
fn levels_until(ratio: f64, shrink: f64) -> u32 {
    if ratio.is_nan() || ratio <= 1.0 {
        return 0;
    }
    let steps = (ratio.ln() / shrink.ln() - 1e-9).ceil();
    steps.min(64.0) as u32
}

#[cfg(test)]
mod tests {
    use super::levels_until;

    #[test]
    fn levels_until_counts_sqrt3_steps() {
        assert_eq!(levels_until(0.5, 3f64.sqrt()), 0);
        assert_eq!(levels_until(1.0, 3f64.sqrt()), 0);
        assert_eq!(levels_until(1.7, 3f64.sqrt()), 1);
        assert_eq!(levels_until(3.0, 3f64.sqrt()), 2);
        assert_eq!(levels_until(3.0001, 3f64.sqrt()), 3);
        assert_eq!(levels_until(f64::NAN, 3f64.sqrt()), 0);
        assert_eq!(levels_until(f64::INFINITY, 3f64.sqrt()), 64);
    }

    #[test]
    fn levels_until_counts_halving_steps() {
        assert_eq!(levels_until(2.0, 2.0), 1);
        assert_eq!(levels_until(2.01, 2.0), 2);
        assert_eq!(levels_until(16.0, 2.0), 4);
    }
}
