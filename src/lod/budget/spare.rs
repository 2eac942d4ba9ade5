//! What the prepass saw, kept for the budget: per texture and per terrain region, how many
//! pixels have how many levels of detail to spare at the unconstrained plan (beyond the
//! target's texels per pixel). A pixel with `s`
//! levels to spare loses nothing until the item is `s` steps coarser, then `k - s` levels for
//! `k` steps: that is the predicted cost of a step.

use crate::lod::texture::{finite, footprint_in_texels, Usages};
use crate::lod::Plan;
use crate::prepass::{Footprints, Source};
use crate::scene::{Geometry, LevelMetric, Scene};

/// Histogram bins per level: spare levels are kept to a quarter level.
const PER_LEVEL: f64 = 4.0;
/// Bins: up to 16 levels to spare (more counts as 16: no budget takes 16 steps off anything).
const BINS: usize = 64;
/// The sources a footprint can have, in `Source` order (`Unseen` has none).
const SOURCES: usize = 5;

/// How much a pixel of each source counts: what a camera sees directly, through glass or in a
/// mirror shows the item itself; a shadow caster's error shows only as a shadow's edge moving,
/// and hidden ground only where a coarser mesh would rise into view.
fn weight(source: Source) -> f64 {
    match source {
        Source::Direct | Source::Transparent | Source::Reflection => 1.0,
        Source::Shadow => 0.5,
        Source::Hidden | Source::Unseen => 0.25,
    }
}

/// Pixels by source and spare levels (integer counts: the same in any order of summation).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Spare {
    counts: Vec<[u64; BINS]>,
}

impl Default for Spare {
    fn default() -> Self {
        Self {
            counts: vec![[0; BINS]; SOURCES],
        }
    }
}

impl Spare {
    fn add(&mut self, source: Source, levels: f64) {
        let bin = if levels > 0.0 {
            ((levels * PER_LEVEL) as usize).min(BINS - 1)
        } else {
            0
        };
        self.counts[(source as usize).min(SOURCES - 1)][bin] += 1;
    }

    /// The predicted error of `steps` steps off: per pixel, weighted by its source, the levels
    /// it would be short by (the bin's middle as its spare).
    pub fn error(&self, steps: u32) -> f64 {
        let mut total = 0.0;
        for (source, counts) in self.counts.iter().enumerate() {
            let w = weight(SOURCE_ORDER[source]);
            for (bin, &n) in counts.iter().enumerate() {
                let spare = (bin as f64 + 0.5) / PER_LEVEL;
                total += w * n as f64 * (steps as f64 - spare).max(0.0);
            }
        }
        total
    }
}

const SOURCE_ORDER: [Source; SOURCES] = [
    Source::Direct,
    Source::Transparent,
    Source::Reflection,
    Source::Shadow,
    Source::Hidden,
];

/// Per texture (scene order) and per object and region (terrains; empty for meshes), the spare
/// levels of every footprint over every view, at `plan`'s sizes and levels.
pub(super) fn spare_levels(
    scene: &Scene,
    views: &[Vec<Footprints>],
    plan: &Plan,
) -> (Vec<Spare>, Vec<Vec<Spare>>) {
    let mut textures = vec![Spare::default(); scene.textures.len()];
    let mut regions: Vec<Vec<Spare>> = plan
        .objects
        .iter()
        .map(|o| vec![Spare::default(); o.regions.len()])
        .collect();
    let usages = Usages::of(scene);
    // Levels to spare are counted against the plan's texel contract: a supersampled target's
    // extra texels per pixel are what its renderer shows, not detail to give up for free.
    let contract = plan.prepass.texels_per_pixel;
    let sizes: Vec<[f64; 2]> = (plan.textures.iter())
        .map(|t| [t.width as f64, t.height as f64])
        .collect();
    // Per terrain: each leaf's region, and per region the plan's worst world footprint.
    let leaf_region: Vec<Vec<u32>> = (plan.objects.iter())
        .map(|o| o.partition().map_or(Vec::new(), |p| p.region_of_leaf()))
        .collect();
    // A step off a region multiplies its position error by the edge shrink (the `edge`
    // metric) or its square (`error`: the interpolation error goes as the edge squared).
    let settings = &scene.plan.subdivision;
    let per_step = match settings.metric {
        LevelMetric::Edge => settings.scheme.edge_shrink().ln(),
        LevelMetric::Error => 2.0 * settings.scheme.edge_shrink().ln(),
    };
    for set in views.iter().flatten() {
        let pixels = set
            .ids
            .iter()
            .zip(&set.uv_derivatives)
            .zip(&set.world_footprint);
        for ((ids, d), world) in pixels {
            let Some(object) = (ids[0] as usize).checked_sub(1) else {
                continue;
            };
            if set.source.shows_surface() {
                for &u in usages.of_object(object) {
                    let usage = usages.usage(u);
                    if let Some(d) = finite(&usage.map(d)) {
                        let rho = footprint_in_texels(d, sizes[usage.texture]);
                        textures[usage.texture].add(set.source, (rho / contract).log2());
                    }
                }
            }
            if !matches!(scene.objects[object].geometry, Geometry::Terrain(_)) {
                continue;
            }
            let Some(&r) = leaf_region[object].get(ids[1] as usize) else {
                continue;
            };
            let region = &plan.objects[object].regions[r as usize];
            let sigma = world[0] as f64;
            if let Some(worst) = region.world_per_pixel.filter(|_| sigma.is_finite()) {
                regions[object][r as usize].add(set.source, (sigma / worst).ln() / per_step);
            }
        }
    }
    (textures, regions)
}
