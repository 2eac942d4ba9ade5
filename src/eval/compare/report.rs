//! What `compare` reports (`compare.json`): the points of the sweep, the reference, and each
//! plan against uniform subdivision at equal image error.

use crate::eval::TerrainError;
use crate::scene::ReflectionPolicy;
use serde::{Deserialize, Serialize};

/// Which series of the sweep a point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SeriesKind {
    /// Uniform subdivision at one level, reference-size textures.
    Uniform,
    /// The plan under the paper's `edge` metric.
    PlannedEdge,
    /// The plan under the default `error` metric.
    PlannedError,
    /// The scene's own plan under each reflection policy (scenes with a mirror only).
    ReflectionsScreenCap,
    /// See `ReflectionsScreenCap`.
    ReflectionsLargestMirror,
    /// See `ReflectionsScreenCap`.
    ReflectionsTraced,
    /// `--budget-mb` at each of `--budgets`.
    Budget,
    /// The unconstrained plan under one global bias, at the same memory.
    BudgetMipBias,
    /// Reference textures under a global mip bias with uniform subdivision, at the same memory.
    BudgetUniform,
    /// The greedy TIN peer (`--peers tin`): every terrain one TIN held to a vertical tolerance,
    /// reference-size textures, at several tolerances.
    Tin,
    /// Cycles' adaptive subdivision at render time (`--peers cycles-adaptive`), at several dicing
    /// rates; its cost is Blender's peak memory, its geometry scores the base mesh's.
    CyclesAdaptive,
}

impl SeriesKind {
    /// Every series, in the order the report lists them.
    pub const ALL: [Self; 11] = [
        Self::Uniform,
        Self::PlannedEdge,
        Self::PlannedError,
        Self::ReflectionsScreenCap,
        Self::ReflectionsLargestMirror,
        Self::ReflectionsTraced,
        Self::Budget,
        Self::BudgetMipBias,
        Self::BudgetUniform,
        Self::Tin,
        Self::CyclesAdaptive,
    ];

    /// The series' name in reports and labels.
    pub fn name(self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::PlannedEdge => "planned-edge",
            Self::PlannedError => "planned-error",
            Self::ReflectionsScreenCap => "reflections-screen-cap",
            Self::ReflectionsLargestMirror => "reflections-largest-mirror",
            Self::ReflectionsTraced => "reflections-traced",
            Self::Budget => "budget",
            Self::BudgetMipBias => "budget-mip-bias",
            Self::BudgetUniform => "budget-uniform",
            Self::Tin => "tin",
            Self::CyclesAdaptive => "cycles-adaptive",
        }
    }

    /// Whether the equal-error table measures this series' points against uniform and the
    /// peers: every series but uniform and the peers themselves.
    fn is_measured_against_peers(self) -> bool {
        !matches!(self, Self::Uniform | Self::Tin | Self::CyclesAdaptive)
    }

    pub(super) fn of_policy(policy: ReflectionPolicy) -> Self {
        match policy {
            ReflectionPolicy::ScreenCap => Self::ReflectionsScreenCap,
            ReflectionPolicy::LargestMirror => Self::ReflectionsLargestMirror,
            ReflectionPolicy::Traced => Self::ReflectionsTraced,
        }
    }
}

/// One baked, rendered and measured configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Its series.
    pub series: SeriesKind,
    /// The uniform level (uniform series).
    pub level: Option<u32>,
    /// The plan's target (planned series).
    pub pixel_error: Option<f32>,
    /// The vertical tolerance, world units (the `tin` series).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub tolerance: Option<f64>,
    /// Pixels per diced edge (the `cycles-adaptive` series).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub dicing_rate: Option<f64>,
    /// Blender's peak memory while it rendered this point, MB (the Cycles referee).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub peak_memory_mb: Option<f64>,
    /// How much this point's error looks like Cycles' own noise
    /// ([`crate::eval::SeedNoise::correlation`], against the reference at its second seed).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub noise_correlation: Option<f64>,
    /// File stem of this point's images.
    pub label: String,
    /// Terrain geometry bytes (planned or uniform meshes).
    pub geometry_bytes: u64,
    /// Texture bytes as baked for this point.
    pub texture_bytes: u64,
    /// Terrain triangles.
    pub triangles: usize,
    /// Prepass time of its plan (0 for uniform points).
    pub prepass_ms: f64,
    /// Terrain meshes plus every texture.
    pub bake_ms: f64,
    /// Time to render its image.
    pub render_ms: f64,
    /// Mean squared error of its image against the reference (8-bit units). With the Cycles
    /// referee at several seeds (`reference.seeds`), the converged images' error estimated
    /// from them ([`crate::eval::converged_mse`]), and `paired_mse` the seed-0 pair's.
    pub mse: f64,
    /// The Cycles referee at several seeds: the MSE of this point and the reference at seed 0
    /// alone, Cycles' noise where their samples part ways included (what `mse` is at one seed).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub paired_mse: Option<f64>,
    /// MSE of this point's geometry rendered with the reference textures, so that it measures
    /// the geometry alone (for uniform points, which use those textures, `mse` itself).
    pub geometry_mse: f64,
    /// PSNR in dB; `null` for the reference itself (infinite).
    pub psnr: Option<f64>,
    /// Mean FLIP difference against the reference, 0..1.
    pub flip: f64,
    /// Symmetric Hausdorff distance to the reference terrain (largest over terrains), world units.
    pub hausdorff: f64,
    /// Height-field error of the terrain (largest over terrains).
    pub terrain: TerrainError,
    /// The budget it was made for (budget series).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub budget_mb: Option<f64>,
    /// The budget plan's predicted error (`budget` series).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub predicted_error: Option<f64>,
}

impl Point {
    /// A uniform point measured against the reference, not a uniform reference's own point
    /// (scored against itself, MSE 0): what plans are compared with. Told by the seed-0 pair
    /// where there is one: a converged estimate may floor at 0 for a level that is not the
    /// reference, and that level must stay a peer.
    pub fn is_measured_uniform(&self) -> bool {
        self.series == SeriesKind::Uniform && self.paired_mse.unwrap_or(self.mse) > 0.0
    }

    /// Geometry plus texture bytes.
    pub fn memory_bytes(&self) -> u64 {
        self.geometry_bytes + self.texture_bytes
    }

    /// What the point was made at, as reports print it: `level 3`, `2 px`, `0.05 vertical`,
    /// `dicing 1 px`, or nothing (the reflection series).
    pub fn setting(&self) -> String {
        match (self.level, self.pixel_error, self.tolerance) {
            (Some(level), ..) => format!("level {level}"),
            (_, Some(pe), _) => format!("{pe} px"),
            (.., Some(tolerance)) => format!("{tolerance} vertical"),
            _ => (self.dicing_rate).map_or_else(String::new, |r| format!("dicing {r} px")),
        }
    }

    /// Prepass, bake and render time together.
    pub fn total_ms(&self) -> f64 {
        self.prepass_ms + self.bake_ms + self.render_ms
    }
}

/// What the reference is, stated in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// The finest uniform level the sweep may measure (one above the finest planned, within
    /// `max_reference_triangles`), and the reference itself when `cells_per_texel` is absent.
    pub level: u32,
    /// The reference's terrains are their height maps' texel grids with this many cells per
    /// texel side (the converged surface, [`crate::terrain::Meshing::TexelGrid`]); absent:
    /// uniform level `level` (the Cycles referee, and grids too large to build).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub cells_per_texel: Option<u32>,
    /// Triangles of the reference's terrains.
    #[serde(default)]
    pub triangles: usize,
    /// MSE between the reference and the texel grid at half its cells per texel (rounded
    /// down): how converged the reference is. The grid's image error falls about as `1 / k^2`,
    /// so the reference's own is about a third of this.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub half_grid_mse: Option<f64>,
    /// The level the sweep would have used, when `max_reference_triangles` brought it down.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub wanted_level: Option<u32>,
    /// Render size `[width, height]`.
    pub render: [u32; 2],
    /// The renderer that judged every point (sweeps before it was named: mip-filtered).
    #[serde(default)]
    pub referee: crate::eval::Referee,
    /// Rays per pixel per axis of every render of the sweep (lodplan's referees).
    #[serde(default = "one")]
    pub supersample: u32,
    /// Samples per pixel of every render (the Cycles referee).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub samples: Option<u32>,
    /// Seeds every point and the reference were rendered at (the Cycles referee with
    /// `--seeds`, 2 or more): each point's `mse` and `geometry_mse` are then the converged
    /// error estimated from them. Absent: one seed, the paired error.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub seeds: Option<u32>,
    /// MSE between two renders of the reference with different seeds (the Cycles referee):
    /// differences below it are the referee's noise, not measurements. Absent for lodplan's
    /// referees, which are deterministic (0).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub noise_floor_mse: Option<f64>,
    /// The Cycles referee: the first plan measured as every point is (it and the reference at
    /// seed 0) and again with both at seed 1. Points share the reference's seed, so their
    /// differences sit below `noise_floor_mse`; the spread of these two is the noise of such a
    /// paired measurement.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub paired_repeat: Option<PairedRepeat>,
    /// The camera rendered from, as eye -> target.
    pub camera: String,
    /// Every texture's reference size.
    pub textures: Vec<ReferenceTexture>,
}

impl Reference {
    /// What the reference's terrain is, in words (the report's and the page's).
    pub fn terrain(&self) -> String {
        match self.cells_per_texel {
            Some(k) => format!(
                "the terrain's texel grid at {k} x {k} cells per texel ({} triangles; MSE {} against the grid at {} cells)",
                self.triangles,
                self.half_grid_mse.map_or_else(|| "-".to_string(), |m| format!("{m:.3}")),
                k / 2
            ),
            None => format!("uniform level {} ({} triangles)", self.level, self.triangles),
        }
    }
}

/// One point measured at two seeds, each against the reference at the same seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedRepeat {
    /// The point's label.
    pub point: String,
    /// Its MSE at seed 0 (as reported) and at seed 1.
    pub mse: [f64; 2],
}

/// Sweeps written before `supersample` existed rendered one ray per pixel.
fn one() -> u32 {
    1
}

/// One texture at its reference size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceTexture {
    /// The scene's texture name.
    pub name: String,
    /// `[width, height]` in texels.
    pub size: [u32; 2],
}

/// A planned point against uniform subdivision at the same image error. A uniform reference's
/// own point (MSE 0 by construction) is never a match: only the levels measured against it are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EqualError {
    /// The planned point's label.
    pub planned: String,
    /// The cheapest uniform point whose MSE (textures as each was baked: reference sizes for
    /// uniform, planned sizes for the plan) is no larger than the plan's; `null` when only the
    /// reference is.
    pub uniform: Option<String>,
    /// Its memory (geometry + textures) over the plan's.
    pub memory_ratio: Option<f64>,
    /// Geometry alone, textures held equal (both at reference sizes): the cheapest uniform
    /// level whose `geometry_mse` is no larger than the plan's, and its geometry over the plan's.
    /// `null` without a terrain, or when only the reference is as good.
    pub next_level: Option<String>,
    /// That level's geometry over the plan's.
    pub next_level_geometry_ratio: Option<f64>,
    /// The greedy TIN's geometry at the plan's `geometry_mse`, read off the `tin` series'
    /// memory-error curve as uniform's is, over the plan's geometry; `null` without that series
    /// or when no two of its points bracket the plan's error.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub tin_geometry_ratio: Option<f64>,
    /// Cycles' adaptive subdivision's peak memory in Blender at the plan's MSE, read off the
    /// `cycles-adaptive` series' (peak memory, MSE) curve, over the plan's own peak; `null`
    /// without that series or when its points do not bracket the plan's error.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub cycles_adaptive_memory_ratio: Option<f64>,
    /// Uniform geometry at exactly the plan's `geometry_mse`, read off uniform's memory-error
    /// curve by log-log interpolation between the two levels that bracket it, over the plan's
    /// geometry; `null` when no two levels below the reference bracket it.
    pub interpolated_geometry_ratio: Option<f64>,
}

/// `compare.json`: the whole sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The scene file compared.
    pub scene: String,
    /// What every point is measured against.
    pub reference: Reference,
    /// Every uniform and planned point, uniform first.
    pub points: Vec<Point>,
    /// Each planned point against uniform subdivision at equal image error.
    pub equal_error: Vec<EqualError>,
    /// Spearman's rank correlation of the `budget` points' predicted error with their measured
    /// MSE (1: the prediction orders the plans as the images do); `null` with fewer than two.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub budget_rank_correlation: Option<f64>,
    /// What the sweep made and what it reused.
    pub reuse: Reuse,
    /// The process's peak resident memory when the sweep was done (Linux's `VmHWM`; 0 where
    /// there is none): what the comparison cost the machine, its reference's mesh and tracer
    /// the largest part.
    #[serde(default)]
    pub peak_rss_bytes: u64,
}

/// What a sweep made and what it took from its own earlier work: points whose plans agree
/// share meshes, images and textures. A reused result keeps the times of when it was made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Reuse {
    /// Distinct terrain mesh sets built (the reference's not counted).
    pub meshes_built: usize,
    /// Points whose meshes had been built already.
    pub mesh_hits: usize,
    /// Distinct (meshes, textures) images rendered (the reference's not counted).
    pub renders: usize,
    /// Images that had been rendered already (a plan's geometry-only image is often uniform's).
    pub render_hits: usize,
    /// Mesh sets traced again to render with other textures after other sets (the sweep keeps
    /// one set's tracer geometry at a time).
    #[serde(default)]
    pub geometry_rebuilds: usize,
    /// Distinct (texture, size) bakes made.
    pub textures_made: usize,
    /// Textures copied from an earlier bake at the same size.
    pub texture_hits: usize,
}

/// Every planned point against the uniform points below the reference and the `tin` peer (see
/// [`EqualError`]).
pub fn equal_error(points: &[Point]) -> Vec<EqualError> {
    // The reference's own point is no peer: every plan would match it.
    let mut uniform: Vec<&Point> = points.iter().filter(|p| p.is_measured_uniform()).collect();
    uniform.sort_by_key(|u| u.level);
    // The TIN from its coarsest tolerance to its finest.
    let mut tin: Vec<&Point> = (points.iter())
        .filter(|p| p.series == SeriesKind::Tin)
        .collect();
    tin.sort_by(|a, b| {
        b.tolerance
            .unwrap_or(0.0)
            .total_cmp(&a.tolerance.unwrap_or(0.0))
    });
    // Cycles' dicing from its coarsest rate to its finest, costed by Blender's peak memory.
    let mut diced: Vec<&Point> = (points.iter())
        .filter(|p| p.series == SeriesKind::CyclesAdaptive)
        .collect();
    diced.sort_by(|a, b| {
        b.dicing_rate
            .unwrap_or(0.0)
            .total_cmp(&a.dicing_rate.unwrap_or(0.0))
    });
    let diced: Vec<(f64, f64)> = (diced.iter())
        .filter_map(|p| Some((p.peak_memory_mb?, p.mse)))
        .collect();
    points
        .iter()
        .filter(|p| p.series.is_measured_against_peers())
        .map(|planned| {
            let cheapest = |error: fn(&Point) -> f64| {
                uniform
                    .iter()
                    .filter(|u| error(u) <= error(planned))
                    .min_by_key(|u| u.memory_bytes())
                    .copied()
            };
            let full = cheapest(|p| p.mse);
            let has_geometry = planned.geometry_bytes > 0;
            let geometry = cheapest(|p| p.geometry_mse).filter(|_| has_geometry);
            let geometry_ratio = |bytes: f64| bytes / planned.geometry_bytes as f64;
            EqualError {
                planned: planned.label.clone(),
                uniform: full.map(|u| u.label.clone()),
                memory_ratio: full
                    .map(|u| u.memory_bytes() as f64 / planned.memory_bytes().max(1) as f64),
                next_level: geometry.map(|u| u.label.clone()),
                next_level_geometry_ratio: geometry
                    .map(|u| geometry_ratio(u.geometry_bytes as f64)),
                interpolated_geometry_ratio: has_geometry
                    .then(|| interpolate_geometry(&uniform, planned.geometry_mse))
                    .flatten()
                    .map(geometry_ratio),
                tin_geometry_ratio: has_geometry
                    .then(|| interpolate_geometry(&tin, planned.geometry_mse))
                    .flatten()
                    .map(geometry_ratio),
                cycles_adaptive_memory_ratio: planned.peak_memory_mb.and_then(|own| {
                    Some(cost_at_error(&diced, planned.mse)? / own.max(f64::MIN_POSITIVE))
                }),
            }
        })
        .collect()
}

/// Errors within this fraction of each other rank as a tie: two plans that differ only where
/// no pixel shows it render alike to float rounding (the dungeon's budget at half its need and
/// the plan: MSE 5.665898 and 5.665910), and an order by that rounding is noise.
const TIE: f64 = 1e-3;

/// Spearman's rho between the `budget` points' predicted error and measured MSE (ties, values
/// within [`TIE`] of the smallest of their run, get their mean rank).
pub fn budget_rank_correlation(points: &[Point]) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = (points.iter())
        .filter(|p| p.series == SeriesKind::Budget)
        .filter_map(|p| Some((p.predicted_error?, p.mse)))
        .collect();
    if pairs.len() < 2 {
        return None;
    }
    let ranks = |values: Vec<f64>| -> Vec<f64> {
        let mut order: Vec<usize> = (0..values.len()).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        let mut ranks = vec![0.0; values.len()];
        let mut i = 0;
        while i < order.len() {
            let mut j = i;
            while j + 1 < order.len()
                && values[order[j + 1]] - values[order[i]] <= TIE * values[order[j + 1]].abs()
            {
                j += 1;
            }
            for &k in &order[i..=j] {
                ranks[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        ranks
    };
    let a = ranks(pairs.iter().map(|p| p.0).collect());
    let b = ranks(pairs.iter().map(|p| p.1).collect());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ma, mb) = (mean(&a), mean(&b));
    let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let var = |v: &[f64], m: f64| v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
    let denominator = (var(&a, ma) * var(&b, mb)).sqrt();
    (denominator > 0.0).then(|| cov / denominator)
}

/// Geometry bytes at image error `mse` on a series' points ordered coarse to fine
/// ([`cost_at_error`]).
fn interpolate_geometry(series: &[&Point], mse: f64) -> Option<f64> {
    let curve: Vec<(f64, f64)> = (series.iter())
        .map(|p| (p.geometry_bytes as f64, p.geometry_mse))
        .collect();
    cost_at_error(&curve, mse)
}

/// The cost at image error `mse` on a curve of `(cost, error)` points from coarse to fine,
/// interpolated log-log between the consecutive points whose errors bracket it; `None` outside
/// their range or where an error is 0 (no logarithm). What "uniform at equal error" means in
/// every report, lodplan's renderer or Cycles (`compare --referee cycles`).
pub fn cost_at_error(curve: &[(f64, f64)], mse: f64) -> Option<f64> {
    if mse <= 0.0 {
        return None;
    }
    curve.windows(2).find_map(|pair| {
        let [(g0, e0), (g1, e1)] = [pair[0], pair[1]];
        if !(e0 > 0.0 && e1 > 0.0 && e1 <= mse && mse <= e0) {
            return None;
        }
        if e0 == e1 {
            return Some(g0.min(g1));
        }
        let t = (mse.ln() - e0.ln()) / (e1.ln() - e0.ln());
        Some((g0.ln() + t * (g1.ln() - g0.ln())).exp())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(series: SeriesKind, level: Option<u32>, geometry_bytes: u64, mse: f64) -> Point {
        Point {
            series,
            level,
            pixel_error: level.is_none().then_some(1.0),
            tolerance: None,
            dicing_rate: None,
            peak_memory_mb: None,
            noise_correlation: None,
            paired_mse: None,
            label: format!("{}-{level:?}", series.name()),
            geometry_bytes,
            texture_bytes: 100,
            triangles: 0,
            prepass_ms: 0.0,
            bake_ms: 0.0,
            render_ms: 0.0,
            mse,
            geometry_mse: mse,
            psnr: None,
            flip: 0.0,
            hausdorff: 0.0,
            terrain: TerrainError::default(),
            budget_mb: None,
            predicted_error: None,
        }
    }

    #[test]
    fn a_uniform_level_estimated_at_zero_stays_a_peer_and_the_reference_does_not() {
        let estimated_zero = Point {
            paired_mse: Some(0.05),
            ..point(SeriesKind::Uniform, Some(7), 1000, 0.0)
        };
        assert!(estimated_zero.is_measured_uniform());
        let own = Point {
            paired_mse: Some(0.0),
            ..point(SeriesKind::Uniform, Some(7), 1000, 0.0)
        };
        assert!(!own.is_measured_uniform());
        assert!(!point(SeriesKind::Uniform, Some(7), 1000, 0.0).is_measured_uniform());
    }

    #[test]
    fn budget_rank_correlation_is_spearmans_rho_with_mean_ranks_for_ties() {
        let budget = |predicted: f64, mse: f64| Point {
            predicted_error: Some(predicted),
            ..point(SeriesKind::Budget, None, 0, mse)
        };
        let same_order = [budget(0.0, 1.0), budget(0.5, 2.0), budget(2.0, 9.0)];
        assert_eq!(budget_rank_correlation(&same_order), Some(1.0));
        let reversed = [budget(0.0, 9.0), budget(0.5, 2.0), budget(2.0, 1.0)];
        assert_eq!(budget_rank_correlation(&reversed), Some(-1.0));
        // Ranks (0, 1.5, 1.5) against (0, 1, 2): rho = 1.5 / sqrt(1.5 * 2).
        let tie = [budget(0.0, 1.0), budget(1.0, 2.0), budget(1.0, 3.0)];
        let rho = budget_rank_correlation(&tie).unwrap();
        assert!((rho - 1.5 / 3f64.sqrt()).abs() < 1e-12, "{rho}");
        // Within a thousandth of each other: a tie too, whichever is lower.
        let near = [
            budget(0.0, 1.0),
            budget(1.0, 2.0),
            budget(2.0, 2.0 * (1.0 - 1e-6)),
        ];
        assert_eq!(budget_rank_correlation(&near), Some(rho));
        assert_eq!(budget_rank_correlation(&same_order[..1]), None);
    }

    #[test]
    fn equal_error_interpolates_log_log_and_never_matches_the_reference() {
        // Uniform: 1000 bytes at MSE 16, 9000 at MSE 4, and the reference (MSE 0).
        let uniform = |level, bytes, mse| point(SeriesKind::Uniform, Some(level), bytes, mse);
        let points = vec![
            uniform(0, 1000, 16.0),
            uniform(1, 9000, 4.0),
            uniform(2, 81000, 0.0),
            // At MSE 8, halfway in log error: sqrt(1000 * 9000) = 3000 bytes of uniform.
            point(SeriesKind::PlannedError, None, 1500, 8.0),
            // Better than every level below the reference: no match.
            point(SeriesKind::PlannedEdge, None, 20000, 1.0),
            // The TIN, finest tolerance first: read coarse to fine, sqrt(500 * 2000) at MSE 8.
            Point {
                tolerance: Some(0.5),
                ..point(SeriesKind::Tin, None, 2000, 4.0)
            },
            Point {
                tolerance: Some(2.0),
                ..point(SeriesKind::Tin, None, 500, 16.0)
            },
        ];
        let e = equal_error(&points);
        assert_eq!(e.len(), 2, "the TIN's points are peers, not plans");
        let ratio = e[0].interpolated_geometry_ratio.unwrap();
        assert!((ratio - 2.0).abs() < 1e-9, "{ratio}");
        let tin = e[0].tin_geometry_ratio.unwrap();
        assert!((tin - 1000.0 / 1500.0).abs() < 1e-9, "{tin}");
        assert_eq!(e[1].tin_geometry_ratio, None, "finer than the TIN's finest");
        assert_eq!(e[0].next_level.as_deref(), Some("uniform-Some(1)"));
        assert_eq!(e[0].next_level_geometry_ratio, Some(6.0));
        assert_eq!(e[1].uniform, None, "the reference is not a match");
        assert_eq!(e[1].next_level, None);
        assert_eq!(e[1].interpolated_geometry_ratio, None);
    }

    #[test]
    fn cost_at_error_reads_the_bracketing_pair_log_log() {
        // Cost x3 per level, error /4: halfway in log error is sqrt(3) times the coarser cost.
        let curve = [(1.0, 64.0), (3.0, 16.0), (9.0, 4.0)];
        let at = |mse| cost_at_error(&curve, mse);
        let close = |got: Option<f64>, want: f64| (got.unwrap() - want).abs() < 1e-12;
        assert!(close(at(64.0), 1.0));
        assert!(close(at(32.0), 3f64.sqrt()));
        assert!(close(at(8.0), 3.0 * 3f64.sqrt()));
        assert!(close(at(4.0), 9.0));
        // Outside the curve, or no logarithm: no reading.
        assert_eq!(at(100.0), None);
        assert_eq!(at(2.0), None);
        assert_eq!(at(0.0), None);
        // A flat pair reads as its cheaper point; an error of 0 takes no part.
        assert_eq!(cost_at_error(&[(2.0, 5.0), (6.0, 5.0)], 5.0), Some(2.0));
        assert_eq!(cost_at_error(&[(2.0, 5.0), (6.0, 0.0)], 1.0), None);
    }
}
