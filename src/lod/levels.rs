//! Per-region subdivision levels from the prepass's world-position footprint.
//!
//! Per footprint the prepass stores `sigma_min`, the world length that one rendered pixel spans
//! in its finest screen direction; per terrain leaf lodplan keeps the smallest over all
//! footprints (direct, through glass, reflected, shadowed) and views: the worst pixel. A step of
//! the plan's scheme shrinks edges by `s` (sqrt(3) for sqrt(3), 2 for Loop and Catmull-Clark;
//! written sqrt(3) below). For a region with base cells of diagonal `e0`, each of its leaves
//! asks for a level and the region gets the largest:
//!
//! - `edge` (the paper's): the smallest `L` with `e0 * stretch / sqrt(3)^L <= pixel_error * sigma`,
//!   `stretch = sqrt(1 + slope^2)` for the leaf's steepest slope (a displaced edge is longer
//!   than its (u, v) shadow);
//! - `error` (beyond the paper, the default): the smallest `L` whose mesh stays within
//!   `pixel_error * sigma` of the continuous surface: a bound on the screen-space *position*
//!   error (silhouettes, parallax, occlusion, shadows). Shading is not its business: vertices
//!   carry the surface's own normals and the terrain has a planned normal map, so a coarse mesh
//!   whose positions are right is shaded right. With edges `h = e0 / sqrt(3)^L` the deviation
//!   of the linear interpolant is bounded by the classic `K h^2 / 8` ([`SurfaceBound`]) for the
//!   second derivatives `K` of the smooth surface through the samples, measured on the height
//!   map per leaf (axis and twist). Flat ground needs nothing however close it is seen; cliffs
//!   need much; nothing caps the level at the height map's texel.
//!
//! `edge` is capped by the height map, as in the paper: no level beyond the first whose vertex
//! spacing (the shortest base edge over sqrt(3)^L) is at most one texel. Both metrics are capped
//! by `max_level`. Regions no footprint reaches get `min_level`.

use crate::prepass::{Footprints, Source};
use crate::scene::{LevelMetric, Scene, SubdivisionSettings};
use crate::terrain::{LeafRect, Partition, Terrain};
use serde::{Deserialize, Serialize};

/// What capped a region's level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LevelLimit {
    /// `plan.subdivision.max_level`.
    MaxLevel,
    /// The height map's texel spacing.
    Heightmap,
    /// `--budget-mb`: made coarser to fit (see the plan's `budget`).
    Budget,
}

/// What lodplan decided for one region, with both metrics' answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionPlan {
    /// Its index in the plan's `regions`.
    pub index: u32,
    /// The leaves it is made of.
    pub leaves: LeafRect,
    /// Its (u, v) rectangle `[u0, v0, u1, v1]`.
    pub uv_rect: [f32; 4],
    /// The planned level (of the plan's scheme).
    pub level: u32,
    /// Whether any footprint showed one of its leaves.
    pub status: super::Visibility,
    /// Footprints on its leaves.
    pub pixels: u64,
    /// The worst pixel's world units per rendered pixel; `null` when unseen.
    pub world_per_pixel: Option<f64>,
    /// Where that pixel was observed.
    pub source: Source,
    /// The level under each metric, after the caps.
    pub edge_level: u32,
    /// The `error` metric's level.
    pub error_level: u32,
    /// What capped the level, when something did.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub limited_by: Option<LevelLimit>,
}

impl RegionPlan {
    /// Region `index`, the leaves `rect` of `partition`, at `level` whatever is seen: a region
    /// of uniform subdivision.
    pub fn uniform(index: u32, rect: LeafRect, partition: &Partition, level: u32) -> Self {
        let (lo, hi) = partition.uv_rect(&rect);
        Self {
            index,
            leaves: rect,
            uv_rect: [lo.x, lo.y, hi.x, hi.y],
            level,
            status: super::Visibility::Unseen,
            pixels: 0,
            world_per_pixel: None,
            source: Source::Unseen,
            edge_level: level,
            error_level: level,
            limited_by: None,
        }
    }

    /// The deviation from the surface (world units) the RTIN mesher holds the region to:
    /// `pixel_error` rendered pixels of its finest footprint, like the `error` metric's bound,
    /// moved by the levels its planned level lies off the metric's own (a budget's coarsening):
    /// a level is worth the scheme's edge shrink squared, as the interpolation error goes with
    /// the edge squared. Infinite where unseen.
    pub fn tolerance(&self, settings: &SubdivisionSettings) -> f64 {
        let Some(sigma) = self.world_per_pixel else {
            return f64::INFINITY;
        };
        let asked = match settings.metric {
            LevelMetric::Edge => self.edge_level,
            LevelMetric::Error => self.error_level,
        };
        let coarser = asked as f64 - self.level as f64;
        let shrink = settings.scheme.edge_shrink();
        settings.pixel_error as f64 * sigma * shrink.powf(2.0 * coarser)
    }

    /// The level on the leaf grid that has this region's edge length: its level less the steps
    /// that its size (in leaves, the longer side) is worth. What compares regions of different
    /// sizes, and a plan with uniform subdivision.
    pub fn leaf_level(&self, scheme: crate::subdiv::Scheme) -> f64 {
        let side = self.leaves.size().into_iter().max().unwrap_or(1) as f64;
        self.level as f64 - side.ln() / scheme.edge_shrink().ln()
    }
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
    /// No footprint at all.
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

/// Per object (scene order), per leaf (one for a mesh), the finest footprint of one view.
pub fn object_footprints(scene: &Scene, view: &[Footprints]) -> Vec<Vec<RegionFootprint>> {
    let mut out: Vec<Vec<RegionFootprint>> = scene
        .objects
        .iter()
        .map(|o| vec![RegionFootprint::UNSEEN; o.leaf_count()])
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

/// What one leaf asks of the mesh over it: its finest footprint and the height map's slope and
/// curvature under it. A region's level is the finest any of its leaves' pixels asks for at the
/// region's own cell size and the region's steepest surface: a region that holds both near
/// and far ground can only be as coarse as its near part allows, which is what the quadtree
/// ([`super::partition`]) splits away.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeafNeed {
    /// The leaf's finest footprint over all views and sources.
    pub footprint: RegionFootprint,
    /// Steepest slope (world rise per world run).
    slope: f64,
    surface: SurfaceBound,
}

/// Per leaf of `terrain` (its footprints from [`object_footprints`]), what it asks.
pub fn leaf_needs(terrain: &Terrain, footprints: &[RegionFootprint]) -> Vec<LeafNeed> {
    let texel = world_texel(terrain);
    // Local-space texel spacing: slopes and curvatures are ratios, unchanged by a uniform scale.
    let local_texel = (terrain.size.x as f64 / (terrain.heightmap.width - 1) as f64)
        .min(terrain.size.y as f64 / (terrain.heightmap.height - 1) as f64);
    let height_scale = terrain.height_scale.abs() as f64;
    // Per world unit: slopes are ratios, unchanged by a uniform scale, but second derivatives
    // scale by 1 / scale.
    let per_world = height_scale / (local_texel * local_texel) * (local_texel / texel);
    let grid = terrain.leaf_grid();
    grid.regions
        .iter()
        .zip(footprints)
        .map(|(leaf, &footprint)| {
            // Unseen leaves too: a seen neighbour's triangles may reach over them.
            let (lo, hi) = grid.uv_rect(leaf);
            let second = terrain.heightmap.max_second_differences(lo, hi);
            LeafNeed {
                footprint,
                slope: terrain.heightmap.max_first_difference(lo, hi) as f64 * height_scale
                    / local_texel,
                surface: SurfaceBound {
                    axis: second.axis as f64 * per_world,
                    twist: second.twist as f64 * per_world,
                },
            }
        })
        .collect()
}

/// The height map's finer texel spacing in world units.
fn world_texel(terrain: &Terrain) -> f64 {
    let (w, h) = terrain.world_extent(
        1.0 / (terrain.heightmap.width - 1) as f32,
        1.0 / (terrain.heightmap.height - 1) as f32,
    );
    w.min(h) as f64
}

/// The level of each region of `partition` from its leaves' needs.
pub fn region_levels(
    terrain: &Terrain,
    partition: &Partition,
    needs: &[LeafNeed],
    settings: &SubdivisionSettings,
) -> Vec<RegionPlan> {
    (partition.regions.iter().enumerate())
        .map(|(r, rect)| region_plan(terrain, partition, r as u32, rect, needs, settings))
        .collect()
}

/// The plan of one region: per leaf the level each metric asks for at this region's cell
/// size, the largest of them, then the caps.
pub fn region_plan(
    terrain: &Terrain,
    partition: &Partition,
    index: u32,
    rect: &LeafRect,
    needs: &[LeafNeed],
    settings: &SubdivisionSettings,
) -> RegionPlan {
    let (lo, hi) = partition.uv_rect(rect);
    let [cx, cz] = terrain.cells_per_region.map(|n| n as f32);
    let (cell_w, cell_h) = terrain.world_extent((hi.x - lo.x) / cx, (hi.y - lo.y) / cz);
    let (cell_w, cell_h, texel) = (cell_w as f64, cell_h as f64, world_texel(terrain));
    let diagonal = cell_w.hypot(cell_h);
    let shrink = settings.scheme.edge_shrink();
    let heightmap_cap = levels_until(cell_w.min(cell_h) / texel, shrink);
    let pixel_error = settings.pixel_error as f64;
    // The surface anywhere in the region: a triangle over a seen leaf may reach into its
    // neighbours, so each leaf's pixels are held to the region's steepest slope and curvature.
    let (slope, surface) = rect.leaf_indices(partition.leaves).fold(
        (0.0f64, SurfaceBound::default()),
        |(slope, surface), leaf| {
            let need = &needs[leaf];
            (slope.max(need.slope), surface.max(need.surface))
        },
    );
    let mut footprint = RegionFootprint::UNSEEN;
    let (mut edge, mut error) = (settings.min_level, settings.min_level);
    for leaf in rect.leaf_indices(partition.leaves) {
        let need = &needs[leaf];
        footprint = footprint.merge(need.footprint);
        let sigma = need.footprint.sigma;
        if need.footprint.pixels == 0 || !sigma.is_finite() {
            continue;
        }
        edge = edge.max(levels_until(
            diagonal * slope.hypot(1.0) / (pixel_error * sigma),
            shrink,
        ));
        error = error.max(first_level_within(
            |level| surface.deviation(diagonal / shrink.powi(level as i32)),
            pixel_error * sigma,
            settings.max_level,
        ));
    }
    let RegionFootprint {
        sigma,
        pixels,
        source,
    } = footprint;
    let seen = pixels > 0 && sigma.is_finite();
    let clamp = |level: u32, cap: u32| level.clamp(settings.min_level, cap.max(settings.min_level));
    let edge_cap = settings.max_level.min(heightmap_cap);
    let (wanted, cap) = match settings.metric {
        LevelMetric::Edge => (edge, edge_cap),
        LevelMetric::Error => (error, settings.max_level),
    };
    let limited_by = if !seen || wanted <= cap {
        None
    } else if cap == settings.max_level {
        Some(LevelLimit::MaxLevel)
    } else {
        Some(LevelLimit::Heightmap)
    };
    RegionPlan {
        index,
        leaves: *rect,
        uv_rect: [lo.x, lo.y, hi.x, hi.y],
        level: clamp(wanted, cap),
        status: if seen {
            super::Visibility::Seen
        } else {
            super::Visibility::Unseen
        },
        pixels,
        world_per_pixel: seen.then_some(sigma),
        source: if seen { source } else { Source::Unseen },
        edge_level: clamp(edge, edge_cap),
        error_level: clamp(error, settings.max_level),
        limited_by,
    }
}

/// How far a linear interpolant strays from the displaced surface, per region (world units).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct SurfaceBound {
    /// Largest `|h_xx|`, `|h_yy|` (world units^-1).
    axis: f64,
    /// Largest `2 |h_xy|`.
    twist: f64,
}

impl SurfaceBound {
    /// The bound of a surface made of both parts.
    fn max(self, other: Self) -> Self {
        Self {
            axis: self.axis.max(other.axis),
            twist: self.twist.max(other.twist),
        }
    }

    /// Largest deviation of a mesh with edges of length `h` from the surface: `K h^2 / 8` for
    /// the curvature `K = axis + twist`.
    fn deviation(&self, h: f64) -> f64 {
        (self.axis + self.twist) * h * h / 8.0
    }
}

/// The smallest level up to `max_level` whose `deviation` is within `tolerance`; `max_level + 1`
/// when none is (so that the caller reports the cap).
fn first_level_within(deviation: impl Fn(u32) -> f64, tolerance: f64, max_level: u32) -> u32 {
    (0..=max_level)
        .find(|&level| deviation(level) <= tolerance * (1.0 + 1e-9))
        .unwrap_or(max_level + 1)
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
