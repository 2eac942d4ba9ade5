//! The cost-against-error sweep: uniform subdivision at levels 0..=N with reference-size
//! textures (what one bakes without a plan), and lodplan's plan at several `pixel_error` targets
//! under both level metrics, each baked, rendered and measured against one reference: every
//! terrain as its converged surface (`reference`; uniform level N in Cycles) with reference
//! textures, rendered from the scene's first camera.

mod budget;
mod cycles;
mod peers;
mod reference;
mod report;
mod reuse;

pub use peers::Peer;
pub use report::{
    budget_rank_correlation, cost_at_error, equal_error, Comparison, EqualError, Point, Reference,
    ReferenceTexture, Reuse, SeriesKind,
};

use super::{
    bake_texture_set, image_error, ImageError, MipTexture, Referee, Renderer, TextureCache,
};
use crate::lod::{plan_from_prepass, plan_loaded, prepass_of, PlanRun};
use crate::prepass::Backend;
use crate::scene::{Geometry, LevelMetric, ReflectionPolicy, Scene};
use crate::terrain::{estimate_triangles, Meshing};
use crate::texture::BakedTexture;
use crate::trace::SceneGeometry;
use anyhow::{bail, Context, Result};
use image::RgbImage;
use reference::ReferenceTerrain;
use reuse::{as_refs, reference_surfaces, terrain_meshes, triangle_count};
use reuse::{BuiltMeshes, GeometryScores, MeshKey, Sweep};
use std::path::Path;
use std::time::Instant;

/// What the sweep covers and how much it may build.
#[derive(Debug, Clone)]
pub struct CompareSettings {
    /// Highest uniform level (the reference's where that is uniform); default: one above the
    /// largest planned level, at most the scene's `max_level`.
    pub levels: Option<u32>,
    /// The plan's targets, run under both metrics.
    pub pixel_errors: Vec<f32>,
    /// Surface samples per mesh for the Hausdorff distance.
    pub hausdorff_samples: usize,
    /// The most triangles a uniform level may have: the default reference level (one above
    /// the largest planned) comes down to fit, so a plan that asks for more than this machine
    /// can render is compared against the finest uniform level that it can (the report says so).
    pub max_reference_triangles: u64,
    /// Budgets (MB) of the `budget` series and its baselines; none: no such series.
    pub budgets_mb: Vec<f64>,
    /// The renderer that judges every point (reference and points alike).
    pub referee: Referee,
    /// Rays per pixel per axis of every render; `None`: the referee's own
    /// ([`Referee::sampling`]).
    pub supersample: Option<u32>,
    /// Samples per pixel of the Cycles referee.
    pub cycles_samples: u32,
    /// Seeds the Cycles referee renders every point and the reference at; from 2, each
    /// point's error is the converged one estimated from them ([`crate::eval::converged_mse`]).
    pub cycles_seeds: u32,
    /// The Cycles referee shades normal-mapped terrains with their true normals
    /// ([`super::cycles::Cycles::true_normals`]).
    pub cycles_true_normals: bool,
    /// The peer series besides uniform subdivision.
    pub peers: Vec<Peer>,
    /// The `tin` peer's vertical tolerances (world units); empty: spanning the plans' own.
    pub tin_tolerances: Vec<f64>,
    /// The `cycles-adaptive` peer's dicing rates (pixels).
    pub dicing_rates: Vec<f64>,
}

/// Default of [`CompareSettings::max_reference_triangles`]: about 2 GB of renderer geometry.
pub const MAX_REFERENCE_TRIANGLES: u64 = 12_000_000;

/// Where the sweep hands its images: `(stem, image)`.
pub type ImageSink<'a> = dyn FnMut(&str, &RgbImage) -> Result<()> + 'a;

/// Runs the sweep. Textures are baked under `work` (reference and planned sets); `save` gets the
/// reference image, every point's image, and its FLIP difference map (`<label>.diff`).
pub fn compare(
    scene: &Scene,
    backend: &Backend,
    settings: &CompareSettings,
    work: &Path,
    save: &mut ImageSink,
    progress: &indicatif::ProgressBar,
) -> Result<Comparison> {
    let Some(camera) = scene.cameras.first() else {
        bail!("the scene has no camera to render from");
    };
    if settings.pixel_errors.is_empty() {
        bail!("no pixel-error targets to plan for");
    }
    // Blender first: a missing referee is refused before any planning.
    let judge = match settings.referee.sampling(settings.supersample) {
        Some(_) if settings.peers.contains(&Peer::CyclesAdaptive) => {
            bail!("the cycles-adaptive peer is Cycles' own subdivision: it needs --referee cycles")
        }
        Some(_) if settings.cycles_true_normals => {
            bail!("--true-normals shades terrains in Cycles: it needs --referee cycles")
        }
        Some(_) if settings.cycles_seeds != 1 => {
            bail!("--seeds averages out Cycles' noise: it needs --referee cycles (lodplan's referees have none)")
        }
        Some(sampling) => Judge::Lodplan(sampling),
        None => {
            let mut cycles = super::cycles::Cycles::find(settings.cycles_samples, work)?;
            cycles.true_normals = settings.cycles_true_normals;
            Judge::Cycles(cycles)
        }
    };
    let dicing_rates = match settings.peers.contains(&Peer::CyclesAdaptive) {
        true => {
            super::cycles::Adaptive::of(scene, 1.0)?;
            settings.dicing_rates.clone()
        }
        false => Vec::new(),
    };
    let plans = plan_sweep(scene, backend, settings)?;
    let (top, wanted) = reference_level(scene, settings, &plans)?;
    let candidates = budget::candidates(scene, backend, &settings.budgets_mb)?;
    let tin_tolerances = match settings.peers.contains(&Peer::Tin) && scene_has_terrain(scene) {
        true => peers::tin_tolerances(scene, &plans, &settings.tin_tolerances),
        false => Vec::new(),
    };
    let points = SweepPoints {
        camera,
        plans,
        top,
        wanted,
        candidates,
        tin_tolerances,
        dicing_rates,
    };
    let mut comparison = match judge {
        Judge::Lodplan(sampling) => {
            in_lodplans_renderer(scene, settings, sampling, points, work, save, progress)
        }
        Judge::Cycles(cycles) => {
            cycles::compare_in_cycles(scene, settings, &cycles, points, work, save, progress)
        }
    }?;
    comparison.peak_rss_bytes = crate::bake::peak_rss_bytes();
    Ok(comparison)
}

/// The renderer that draws the sweep's images.
enum Judge {
    Lodplan(super::Sampling),
    Cycles(super::cycles::Cycles),
}

/// What every referee's sweep measures: the camera, the plans, the reference level (and the one
/// wanted), the budget candidates, the TIN peer's tolerances and Cycles' dicing rates.
struct SweepPoints<'a> {
    camera: &'a crate::scene::Camera,
    plans: Vec<SweepPlan>,
    top: u32,
    wanted: u32,
    candidates: Vec<budget::Candidate>,
    tin_tolerances: Vec<f64>,
    dicing_rates: Vec<f64>,
}

/// The sweep in lodplan's own renderer, sampled as `sampling` says.
fn in_lodplans_renderer(
    scene: &Scene,
    settings: &CompareSettings,
    sampling: super::Sampling,
    points: SweepPoints,
    work: &Path,
    save: &mut ImageSink,
    progress: &indicatif::ProgressBar,
) -> Result<Comparison> {
    let SweepPoints {
        camera,
        plans,
        top,
        wanted,
        candidates,
        tin_tolerances,
        dicing_rates: _,
    } = points;
    let has_terrain = scene_has_terrain(scene);
    let count = (top + 1) as usize + plans.len() + tin_tolerances.len() + candidates.len();
    progress.set_length(count as u64);

    // What one bakes without lodplan: every texture at its reference size.
    let reference_sizes: Vec<[u32; 2]> = plans[0].2.textures.iter().map(|t| t.reference).collect();
    let mut texture_cache = TextureCache::default();
    progress.set_message("baking reference textures");
    let reference_dir = work.join("reference");
    let reference_terrain = ReferenceTerrain::choose(scene, settings, &plans);
    let reference_key = reference_terrain.key(scene, top);
    // The reference meshes are built serially, beside the parallel texture bake.
    let bake_reference = || {
        let cache = &mut texture_cache;
        timed(|| bake_texture_set(scene, &reference_sizes, &reference_dir, cache, &|| {}))
    };
    let build_reference = || timed(|| terrain_meshes(scene, &reference_key));
    let ((reference_set, reference_ms), (reference_meshes, reference_mesh_ms)) =
        rayon::join(bake_reference, build_reference);
    let (reference_bakes, reference_textures) = reference_set?;
    let texture_bytes = |bakes: &[BakedTexture]| bakes.iter().map(|b| b.bytes).sum();
    let reference_meshes = reference_meshes?;
    let reference_triangles = triangle_count(&reference_meshes);

    progress.set_message("rendering the reference");
    let reference_geometry = SceneGeometry::build(scene, &as_refs(&reference_meshes))?;
    // The reference's closest-point BVH is built serially, beside the parallel render.
    let render_reference = || {
        timed(|| {
            Renderer::new(scene, &reference_geometry, &reference_textures).render(
                camera,
                scene.render,
                sampling,
            )
        })
    };
    let prepare_surfaces = || reference_surfaces(&reference_meshes, settings.hausdorff_samples);
    let ((reference_image, reference_render_ms), surfaces) =
        rayon::join(render_reference, prepare_surfaces);
    // The reference's triangles, BVH and shading are the sweep's largest: nothing renders
    // them again.
    drop(reference_geometry);
    save("reference", &reference_image)?;
    let half_grid_mse = match reference_terrain {
        ReferenceTerrain::TexelGrid(k) if k >= 2 => {
            progress.set_message("rendering the reference at half its cells");
            let half = terrain_meshes(scene, &ReferenceTerrain::TexelGrid(k / 2).key(scene, top))?;
            let geometry = SceneGeometry::build(scene, &as_refs(&half))?;
            let image = Renderer::new(scene, &geometry, &reference_textures).render(
                camera,
                scene.render,
                sampling,
            );
            Some(super::mse(&reference_image, &image))
        }
        _ => None,
    };
    let mut sweep = Sweep::new(scene, camera, sampling, &reference_image, surfaces);

    // Plans with the same texture sizes share one set (and each texture is made once).
    let mut sets = TextureSets {
        baked: Vec::new(),
        cache: texture_cache,
        work,
    };
    let reference_set: (&[[u32; 2]], &[MipTexture]) = (&reference_sizes, &reference_textures);
    let mut measure = |label: String, sizes: Vec<[u32; 2]>, key: MeshKey| -> Result<Point> {
        progress.set_message(label.clone());
        let set = sets.of(scene, sizes)?;
        let set = &sets.baked[set];
        let meshes = sweep.meshes(key)?;
        // With a terrain, the same meshes with the reference textures too: geometry alone.
        let planned: (&[[u32; 2]], &[MipTexture]) = (&set.sizes, &set.textures);
        let renders = if has_terrain {
            vec![planned, reference_set]
        } else {
            vec![planned]
        };
        let images = sweep.render(meshes, &renders)?;
        let BuiltMeshes {
            scores,
            ms: built_ms,
            ..
        } = *sweep.built(meshes);
        let (rendered, scored) = sweep.scored(images[0])?;
        save(&label, &rendered.image)?;
        save(&format!("{label}.diff"), &scored.difference)?;
        let mut point = point_of(label, scores, scored.error, rendered.ms);
        // The last image is the geometry-only one (the planned one itself without a terrain).
        point.geometry_mse = sweep.rendered(images[renders.len() - 1]).mse;
        point.texture_bytes = texture_bytes(&set.bakes);
        point.bake_ms = built_ms + set.ms;
        progress.inc(1);
        Ok(point)
    };
    // The plans first: the peers' series stop once they are finer than every plan.
    let mut planned = Vec::new();
    for (series, pe, plan) in &plans {
        let label = match pe {
            Some(pe) => format!("{}-{pe}", series.name()),
            None => series.name().to_string(),
        };
        let sizes = plan.textures.iter().map(|t| [t.width, t.height]).collect();
        let mut point = measure(label, sizes, plan_key(scene, plan))?;
        point.series = *series;
        point.pixel_error = *pe;
        point.prepass_ms = plan.prepass.millis;
        planned.push(point);
    }
    for candidate in candidates {
        let label = format!("{}-{}", candidate.series.name(), candidate.budget_mb);
        let key = match &candidate.geometry {
            budget::Geometry::Planned(plan) => plan_key(scene, plan),
            budget::Geometry::Uniform(level) => uniform_key(scene, *level),
        };
        let mut point = measure(label, candidate.sizes, key)?;
        point.series = candidate.series;
        point.budget_mb = Some(candidate.budget_mb);
        point.predicted_error = candidate.predicted_error;
        point.prepass_ms = candidate.prepass_ms;
        planned.push(point);
    }
    // The points below draw with the reference textures alone: the plans' mip chains (12 bytes
    // a texel, in the cache and in their sets) go before the finest uniform levels come.
    let (textures_made, texture_hits) = (sets.cache.made_count, sets.cache.hits);
    drop(sets);
    let finest = finest_error(&planned);

    // A uniform reference is the top uniform level itself: scored, not rendered again.
    let mut top_point = match reference_terrain {
        ReferenceTerrain::Uniform => {
            let (error, difference) = image_error(&reference_image, &reference_image)?;
            let scores = sweep.geometry_scores(&reference_meshes);
            let mut point = point_of(format!("uniform-{top}"), scores, error, reference_render_ms);
            point.texture_bytes = texture_bytes(&reference_bakes);
            point.bake_ms = reference_mesh_ms + reference_ms;
            Some((point, difference))
        }
        ReferenceTerrain::TexelGrid(_) => None,
    };
    // A point of geometry alone, with every texture at its reference size: uniform and peers.
    let with_reference_textures =
        |sweep: &mut Sweep, save: &mut ImageSink, label: String, key| -> Result<Point> {
            progress.set_message(label.clone());
            let meshes = sweep.meshes(key)?;
            let images = sweep.render(meshes, &[(&reference_sizes, &reference_textures)])?;
            let BuiltMeshes {
                scores,
                ms: built_ms,
                ..
            } = *sweep.built(meshes);
            let (rendered, scored) = sweep.scored(images[0])?;
            save(&label, &rendered.image)?;
            save(&format!("{label}.diff"), &scored.difference)?;
            let mut point = point_of(label, scores, scored.error, rendered.ms);
            point.texture_bytes = texture_bytes(&reference_bakes);
            point.bake_ms = built_ms + reference_ms;
            progress.inc(1);
            Ok(point)
        };
    let mut points = Vec::new();
    for level in 0..=top {
        let label = format!("uniform-{level}");
        let mut point = match top_point.take_if(|_| level == top) {
            Some((point, difference)) => {
                save(&label, &reference_image)?;
                save(&format!("{label}.diff"), &difference)?;
                progress.inc(1);
                point
            }
            None => with_reference_textures(&mut sweep, save, label, uniform_key(scene, level))?,
        };
        point.level = Some(level);
        let done = point.mse <= finest;
        points.push(point);
        if done {
            break;
        }
    }
    for &tolerance in &tin_tolerances {
        let plan = peers::tin_plan(&plans[0].2, scene, &reference_sizes, tolerance);
        let label = peers::tin_label(tolerance);
        let mut point = with_reference_textures(&mut sweep, save, label, plan_key(scene, &plan))?;
        point.series = SeriesKind::Tin;
        point.tolerance = Some(tolerance);
        let done = point.mse <= finest;
        points.push(point);
        if done {
            break;
        }
    }
    points.append(&mut planned);
    let mut reuse = sweep.reuse;
    reuse.textures_made = textures_made;
    reuse.texture_hits = texture_hits;
    Ok(Comparison {
        scene: scene.path.display().to_string(),
        reference: Reference {
            level: top,
            cells_per_texel: match reference_terrain {
                ReferenceTerrain::TexelGrid(k) => Some(k),
                ReferenceTerrain::Uniform => None,
            },
            triangles: reference_triangles,
            half_grid_mse,
            wanted_level: (top < wanted).then_some(wanted),
            render: [scene.render.width, scene.render.height],
            referee: settings.referee,
            supersample: sampling.rays,
            samples: None,
            seeds: None,
            noise_floor_mse: None,
            paired_repeat: None,
            camera: format!("{:?} -> {:?}", camera.eye, camera.target),
            textures: reference_bakes
                .iter()
                .map(|b| ReferenceTexture {
                    name: b.name.clone(),
                    size: [b.width, b.height],
                })
                .collect(),
        },
        equal_error: equal_error(&points),
        budget_rank_correlation: budget_rank_correlation(&points),
        points,
        reuse,
        peak_rss_bytes: 0,
    })
}

/// The smallest error of `planned`, with its textures or with the reference's: below it a
/// peer's series has passed every plan, and its finer points would match none.
fn finest_error(planned: &[Point]) -> f64 {
    (planned.iter())
        .map(|p| p.mse.min(p.geometry_mse))
        .fold(f64::INFINITY, f64::min)
}

/// A uniform point (the caller sets series, level, sizes and times other than rendering) from
/// its scores. A reused result keeps the times of when it was made: each point says what it
/// costs to make.
fn point_of(label: String, scores: GeometryScores, error: ImageError, render_ms: f64) -> Point {
    Point {
        series: SeriesKind::Uniform,
        level: None,
        pixel_error: None,
        tolerance: None,
        dicing_rate: None,
        peak_memory_mb: None,
        noise_correlation: None,
        paired_mse: None,
        label,
        geometry_bytes: scores.geometry_bytes,
        texture_bytes: 0,
        triangles: scores.triangles,
        prepass_ms: 0.0,
        bake_ms: 0.0,
        render_ms,
        mse: error.mse,
        geometry_mse: error.mse,
        psnr: error.psnr,
        flip: error.flip,
        hausdorff: scores.hausdorff,
        terrain: scores.terrain,
        budget_mb: None,
        predicted_error: None,
    }
}

/// A plan of the sweep: its series, its target (`None` for the reflection-policy series).
type SweepPlan = (SeriesKind, Option<f32>, crate::lod::Plan);

/// The plans of the sweep: every target under both level metrics, and with a mirror in the
/// scene, its own settings under each reflection policy.
fn plan_sweep(
    scene: &Scene,
    backend: &Backend,
    settings: &CompareSettings,
) -> Result<Vec<SweepPlan>> {
    let metrics = [LevelMetric::Edge, LevelMetric::Error];
    let mut by_metric: [Vec<SweepPlan>; 2] = Default::default();
    for &pe in &settings.pixel_errors {
        if !(pe.is_finite() && pe > 0.0) {
            bail!("pixel-error targets must be positive, got {pe}");
        }
        let mut s = scene.clone();
        s.plan.subdivision.pixel_error = pe;
        // The prepass reads the target (hidden ground's margins), not the metric.
        let prepass =
            prepass_of(&s, backend).with_context(|| format!("plan at pixel error {pe}"))?;
        for (metric, plans) in metrics.into_iter().zip(&mut by_metric) {
            s.plan.subdivision.metric = metric;
            let plan = plan_from_prepass(&s, backend, &prepass, &PlanRun::default())
                .with_context(|| format!("plan at pixel error {pe} ({metric:?} metric)"))?;
            let series = match metric {
                LevelMetric::Edge => SeriesKind::PlannedEdge,
                LevelMetric::Error => SeriesKind::PlannedError,
            };
            plans.push((series, Some(pe), plan));
        }
    }
    let mut plans: Vec<SweepPlan> = by_metric.into_iter().flatten().collect();
    // With a mirror in the scene, its own settings under each reflection policy.
    if scene.materials.iter().any(|m| m.reflective) {
        for policy in [
            ReflectionPolicy::ScreenCap,
            ReflectionPolicy::LargestMirror,
            ReflectionPolicy::Traced,
        ] {
            let mut s = scene.clone();
            s.plan.reflections.policy = policy;
            let plan = plan_loaded(&s, backend, &PlanRun::default())
                .with_context(|| format!("plan under reflection policy {policy:?}"))?;
            plans.push((SeriesKind::of_policy(policy), None, plan));
        }
    }
    Ok(plans)
}

/// Whether the scene has anything to subdivide: without a terrain every uniform level would be
/// the same point.
fn scene_has_terrain(scene: &Scene) -> bool {
    (scene.objects.iter()).any(|o| matches!(o.geometry, Geometry::Terrain(_)))
}

/// The reference level `top` and the one the sweep wanted: one above the largest planned
/// level (or `--levels`), at most `max_level`, brought down to fit `max_reference_triangles`.
fn reference_level(
    scene: &Scene,
    settings: &CompareSettings,
    plans: &[SweepPlan],
) -> Result<(u32, u32)> {
    let scheme = scene.plan.subdivision.scheme;
    let largest_planned = plans
        .iter()
        .flat_map(|(_, _, p)| p.objects.iter().map(|o| o.finest_uniform_level(scheme)))
        .max()
        .unwrap_or(0);
    let max_level = scene.plan.subdivision.max_level;
    let reference_triangles = |level: u32| -> u64 {
        scene
            .objects
            .iter()
            .filter_map(|o| match &o.geometry {
                Geometry::Terrain(t) => {
                    Some(estimate_triangles(t, &vec![level; o.leaf_count()], scheme))
                }
                Geometry::Mesh(_) => None,
            })
            .sum()
    };
    let wanted = match settings.levels {
        _ if !scene_has_terrain(scene) => 0,
        Some(levels) => levels,
        None => (largest_planned + 1).min(max_level),
    };
    let mut top = wanted;
    while top > 0 && reference_triangles(top) > settings.max_reference_triangles {
        top -= 1;
    }
    if top < wanted && settings.levels.is_some() {
        bail!(
            "uniform level {wanted} would need {} triangles, over the {} this sweep may build \
             (level {top} fits); give a lower --levels",
            reference_triangles(wanted),
            settings.max_reference_triangles
        );
    }
    Ok((top, wanted))
}

/// One set of planned textures, baked once for every plan that asks for the same sizes.
struct BakedSet {
    sizes: Vec<[u32; 2]>,
    bakes: Vec<BakedTexture>,
    textures: Vec<MipTexture>,
    ms: f64,
}

/// The sweep's texture sets, each distinct set of sizes baked once (under `work`), each
/// (texture, size) made once.
struct TextureSets<'a> {
    baked: Vec<BakedSet>,
    cache: TextureCache,
    work: &'a Path,
}

impl TextureSets<'_> {
    /// The index of the set at `sizes`, baked when new.
    fn of(&mut self, scene: &Scene, sizes: Vec<[u32; 2]>) -> Result<usize> {
        if let Some(i) = self.baked.iter().position(|b| b.sizes == sizes) {
            return Ok(i);
        }
        let dir = self.work.join(format!("planned-{}", self.baked.len()));
        let (set, ms) = timed(|| bake_texture_set(scene, &sizes, &dir, &mut self.cache, &|| {}));
        let (bakes, textures) = set?;
        self.baked.push(BakedSet {
            sizes,
            bakes,
            textures,
            ms,
        });
        Ok(self.baked.len() - 1)
    }
}

/// Uniform subdivision at `level` of every terrain: every leaf a region.
fn uniform_key(scene: &Scene, level: u32) -> MeshKey {
    (scene.objects.iter())
        .map(|object| match &object.geometry {
            Geometry::Terrain(t) => {
                let grid = t.leaf_grid();
                let levels = vec![level; grid.regions.len()];
                let scheme = scene.plan.subdivision.scheme;
                Some((grid, Meshing::Levels { scheme, levels }))
            }
            Geometry::Mesh(_) => None,
        })
        .collect()
}

/// The terrains as `plan` cuts and refines them.
fn plan_key(scene: &Scene, plan: &crate::lod::Plan) -> MeshKey {
    (scene.objects.iter().zip(&plan.objects).enumerate())
        .map(|(i, (object, planned))| match &object.geometry {
            Geometry::Terrain(t) => Some((
                planned.partition().unwrap_or_else(|| t.leaf_grid()),
                plan.meshing(i, t),
            )),
            Geometry::Mesh(_) => None,
        })
        .collect()
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let value = f();
    (value, start.elapsed().as_secs_f64() * 1e3)
}
