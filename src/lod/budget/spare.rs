//! What the prepass saw, kept for the budget. Per terrain region, how many pixels have how many
//! levels of detail to spare at the unconstrained plan: a pixel with `s` levels to spare loses
//! nothing until the region is `s` levels coarser, then `k - s` levels for `k`. Per texture and
//! per candidate size (`sizes::SizeLattice`), the levels its pixels would be short by beyond
//! the plan's own, each pixel's footprint measured at that size against the target's texels per
//! pixel: a size halved on one axis costs what that axis's footprints say, not half a level
//! guessed; each level lost weighted by the texture's content in that band (`detail`). That is
//! the predicted cost of a step.

use super::detail::Detail;
use crate::lod::texture::{finite, footprint_in_texels, Usages};
use crate::lod::Plan;
use crate::prepass::{Footprints, Source};
use crate::scene::{Geometry, LevelMetric, RenderTarget, Scene};

/// Histogram bins per level: spare levels are kept to a quarter level.
const PER_LEVEL: f64 = 4.0;
/// Bins: up to 16 levels to spare (more counts as 16: no budget takes 16 steps off anything).
const BINS: usize = 64;
/// The sources a footprint can have, in `Source` order (`Unseen` has none).
const SOURCES: usize = 6;
/// Texture shortfalls are summed in fixed point, 2^-20 of a level: integer sums are the same
/// in any order, so the plan is bit for bit on any number of threads.
const FIXED_POINT: f64 = (1u64 << 20) as f64;
/// The most levels a pixel counts as short (as the spare histogram's last bin).
const MOST_LEVELS: f64 = BINS as f64 / PER_LEVEL;

/// How much a pixel of each source counts: what a camera sees directly, through glass or in a
/// mirror shows the item itself; a shadow caster's error shows only as a shadow's edge moving,
/// and hidden ground only where a coarser mesh would rise into view.
fn weight(source: Source) -> f64 {
    match source {
        Source::Direct | Source::Transparent | Source::Reflection => 1.0,
        Source::Shadow => 0.5,
        Source::Silhouette => 1.0,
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
    Source::Silhouette,
    Source::Hidden,
];

/// How a target's filter sees a texture's size, so how a pixel falls short when it shrinks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Filter {
    /// A mip filter reads the level of the pixel's widest footprint, both axes alike: a pixel
    /// is short by `log2(contract / rho)`, `rho` its footprint in texels (the max-norm, as the
    /// plan's sizes are measured). Halving one axis mostly leaves that level where it was, so
    /// this filter's textures step both axes at once.
    Isotropic,
    /// Samples resolve each axis on its own (level 0, no mips): a pixel is short by the mean
    /// over the two axes of `log2(contract / rho_axis)`, where `rho_u` is the texels of u per
    /// pixel step (`width x max(|du/dx|, |du/dy|)`). A grazing street has texels to spare
    /// along it and none across it, which the max-norm cannot tell apart.
    PerAxis,
}

impl Filter {
    pub fn of(target: RenderTarget) -> Self {
        match target {
            RenderTarget::MipFiltered => Self::Isotropic,
            RenderTarget::Supersampled => Self::PerAxis,
        }
    }

    /// What a pixel with UV derivatives `d` loses at `size` beyond what it lacks at the
    /// plan's `planned` size, under `contract` texels per pixel: the levels it is short by
    /// beyond the plan's, each weighted by `detail` at the band it falls in. The bands lost are
    /// the coarsest the candidate drops: they end where the candidate's size is, counted in
    /// levels below the plan's.
    fn lost(
        self,
        d: [f64; 4],
        size: [f64; 2],
        planned: [f64; 2],
        contract: f64,
        detail: &Detail,
    ) -> f64 {
        let short = |rho: f64| (contract / rho).log2().clamp(0.0, MOST_LEVELS);
        let lost = |at_size: f64, at_plan: f64, below: f64| {
            detail.between(below - (at_size - at_plan).max(0.0), below)
        };
        let below = |axis: usize| (planned[axis] / size[axis]).log2();
        match self {
            Self::Isotropic => lost(
                short(footprint_in_texels(d, size)),
                short(footprint_in_texels(d, planned)),
                below(0).max(below(1)),
            ),
            Self::PerAxis => {
                let [dudx, dvdx, dudy, dvdy] = d;
                let per_step = [dudx.abs().max(dudy.abs()), dvdx.abs().max(dvdy.abs())];
                let axis = |a: usize| {
                    lost(
                        short(size[a] * per_step[a]),
                        short(planned[a] * per_step[a]),
                        below(a),
                    )
                };
                (axis(0) + axis(1)) / 2.0
            }
        }
    }
}

/// Per candidate size of one texture and per source, the fixed-point levels short beyond the
/// plan's size, summed over pixels.
#[derive(Debug, Clone, PartialEq)]
struct Shortfall {
    sums: Vec<[u64; SOURCES]>,
}

impl Shortfall {
    fn new(candidates: usize) -> Self {
        Self {
            sums: vec![[0; SOURCES]; candidates],
        }
    }

    /// A pixel seen from `source` that loses `lost[c]` at candidate `c`.
    fn add(&mut self, source: Source, lost: impl Iterator<Item = f64>) {
        let source = (source as usize).min(SOURCES - 1);
        for (sums, lost) in self.sums.iter_mut().zip(lost) {
            sums[source] += (lost.max(0.0) * FIXED_POINT).round() as u64;
        }
    }

    /// Per candidate, the predicted error: levels short, weighted by source.
    fn errors(&self) -> Vec<f64> {
        (self.sums.iter())
            .map(|sums| {
                (sums.iter().zip(SOURCE_ORDER))
                    .map(|(&sum, source)| weight(source) * sum as f64 / FIXED_POINT)
                    .sum()
            })
            .collect()
    }
}

/// Per texture (scene order), the predicted error at each of its `candidates` sizes, its
/// levels weighted by its `details`; per object and region (terrains; empty for meshes), the
/// spare levels of every footprint. Over every view, at `plan`'s sizes and levels.
pub(super) fn spare_levels(
    scene: &Scene,
    views: &[Vec<Footprints>],
    plan: &Plan,
    candidates: &[Vec<[u32; 2]>],
    details: &[Detail],
) -> (Vec<Vec<f64>>, Vec<Vec<Spare>>) {
    let mut textures: Vec<Shortfall> = candidates.iter().map(|c| Shortfall::new(c.len())).collect();
    let candidates: Vec<Vec<[f64; 2]>> = (candidates.iter())
        .map(|sizes| sizes.iter().map(|s| s.map(f64::from)).collect())
        .collect();
    let mut regions: Vec<Vec<Spare>> = plan
        .objects
        .iter()
        .map(|o| vec![Spare::default(); o.regions.len()])
        .collect();
    let usages = Usages::of(scene);
    // Levels to spare are counted against the plan's texel contract: a supersampled target's
    // extra texels per pixel are what its renderer shows, not detail to give up for free.
    let contract = plan.prepass.texels_per_pixel;
    let filter = Filter::of(plan.prepass.target);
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
                        let t = usage.texture;
                        let lost = (candidates[t].iter())
                            .map(|&c| filter.lost(d, c, sizes[t], contract, &details[t]));
                        textures[t].add(set.source, lost);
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
    (textures.iter().map(Shortfall::errors).collect(), regions)
}
