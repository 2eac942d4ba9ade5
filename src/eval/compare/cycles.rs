//! The sweep judged by Blender Cycles (`compare --referee cycles`): every point is a plan, baked
//! as a user bakes it and rendered from its glTF in Cycles ([`Cycles`]); the reference (every
//! texture at its reference size, each terrain its converged surface as in lodplan's renderer:
//! the texel grid, or uniform subdivision at the top level where no grid fits) is rendered
//! twice, with two seeds, and their difference is the noise floor: a difference between two
//! points below it is Cycles' noise, not a measurement. Every point renders at the reference's
//! seed, so much of that noise cancels; the first plan rendered again with the reference at the
//! second seed (`reference.paired_repeat`) shows how far a paired measurement moves. Geometry
//! scores are lodplan's own, as in the sweep.

use super::budget::{sizes_of, Geometry as CandidateGeometry};
use super::reference::ReferenceTerrain;
use super::report::{
    Comparison, PairedRepeat, Point, Reference, ReferenceTexture, Reuse, SeriesKind,
};
use super::reuse::{reference_surfaces, terrain_meshes, triangle_count, GeometryScores};
use super::reuse::{MeshKey, Sweep};
use super::{
    plan_key, point_of, scene_has_terrain, uniform_key, CompareSettings, ImageSink, SweepPoints,
};
use crate::eval::cycles::{Adaptive, Cycles, CyclesRender};
use crate::eval::{converged_mse, image_error, mse, psnr, Referee, Sampling, SeedNoise};
use crate::lod::Plan;
use crate::scene::Scene;
use anyhow::Result;
use std::ops::Range;
use std::path::Path;
use std::rc::Rc;

/// What a render is of: the texture sizes, the terrain meshes, the seed, and the dicing rate of
/// Cycles' own subdivision (its bits; `None`: the baked mesh as it is).
type RenderKey = (Vec<[u32; 2]>, MeshKey, u32, Option<u64>);

/// Runs the sweep's `points` in Cycles with `cycles`, baking under `work`.
pub(super) fn compare_in_cycles(
    scene: &Scene,
    settings: &CompareSettings,
    cycles: &Cycles,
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
        dicing_rates,
    } = points;
    let has_terrain = scene_has_terrain(scene);
    let uniform_levels = if has_terrain { top } else { 0 };
    let peers = tin_tolerances.len() + dicing_rates.len();
    let count = uniform_levels as usize + 2 + plans.len() + peers + candidates.len();
    progress.set_length(count as u64);

    let base = &plans[0].2;
    let reference_sizes: Vec<[u32; 2]> = base.textures.iter().map(|t| t.reference).collect();
    let uniform = |sizes: &[[u32; 2]], level: u32| {
        base.with_content(scene, sizes, has_terrain.then_some(level))
    };
    // Points that bake the same content (the two level metrics of a scene without a terrain,
    // a budget that keeps the plan) share one render: Cycles takes seconds to minutes a frame.
    let mut made: Vec<(RenderKey, Rc<CyclesRender>)> = Vec::new();
    let mut hits = 0;
    // Each of `seeds`, in order.
    let mut render = |label: &str, plan: &Plan, seeds: Range<u32>, adaptive: Option<&Adaptive>| {
        let dicing = adaptive.map(|a| a.dicing_rate.to_bits());
        let (sizes, meshes) = (sizes_of(plan), plan_key(scene, plan));
        seeds
            .map(|seed| {
                let key = (sizes.clone(), meshes.clone(), seed, dicing);
                if let Some((_, done)) = made.iter().find(|(k, _)| *k == key) {
                    hits += 1;
                    return Ok(done.clone());
                }
                progress.set_message(match seed {
                    0 => format!("{label} in Cycles"),
                    _ => format!("{label} in Cycles, seed {seed}"),
                });
                let dir = work.join(format!("{}-{label}", made.len() + 1));
                let done = Rc::new(cycles.render_plan(scene, plan, &dir, seed, adaptive)?);
                made.push((key, done.clone()));
                anyhow::Ok(done)
            })
            .collect::<Result<Vec<_>>>()
    };
    let seeds = 0..settings.cycles_seeds;
    // The converged surface, as in lodplan's renderer ([`ReferenceTerrain`]): each terrain's
    // texel grid, baked and rendered like every point.
    let reference_terrain = ReferenceTerrain::choose(scene, settings, &plans);
    let reference_plan = match reference_terrain {
        ReferenceTerrain::TexelGrid(k) => base.with_texel_grid(scene, &reference_sizes, k),
        ReferenceTerrain::Uniform => uniform(&reference_sizes, top),
    };
    // At every seed the points are, and at least at two: their difference is the noise floor.
    let references = render("reference", &reference_plan, 0..seeds.end.max(2), None)?;
    let (reference, second_seed) = (&references[0], &references[1]);
    let noise_floor_mse = mse(&reference.image, &second_seed.image);
    save("reference", &reference.image)?;
    save("reference-seed-1", &second_seed.image)?;
    progress.inc(2);
    // How converged the reference is: the grid at half its cells, at the reference's seed.
    let half_grid_mse = match reference_terrain {
        ReferenceTerrain::TexelGrid(k) if k >= 2 => {
            let half = base.with_texel_grid(scene, &reference_sizes, k / 2);
            Some(mse(
                &reference.image,
                &render("reference-half", &half, 0..1, None)?[0].image,
            ))
        }
        _ => None,
    };

    let reference_key = reference_terrain.key(scene, top);
    let reference_meshes = terrain_meshes(scene, &reference_key)?;
    let reference_triangles = triangle_count(&reference_meshes);
    let surfaces = reference_surfaces(&reference_meshes, settings.hausdorff_samples);
    // Geometry scores only: lodplan's renderer draws nothing here.
    let sweep = Sweep::new(
        scene,
        camera,
        Sampling::MIP_FILTERED,
        &reference.image,
        surfaces,
    );
    // Each distinct terrain is built and measured once: points that share a terrain share its
    // scores (the reference's serve a uniform reference's top level).
    let mut scored: Vec<(MeshKey, GeometryScores)> =
        vec![(reference_key, sweep.geometry_scores(&reference_meshes))];
    // The reference's noise between its seeds, made once: each point's error is held against it.
    let seed_noise = SeedNoise::new(&reference.image, &second_seed.image);
    // A point's error at the sweep's seeds, each against the reference at the same seed.
    let error_at_seeds = |rendered: &[Rc<CyclesRender>]| {
        let pairs: Vec<_> = (references.iter().zip(rendered))
            .map(|(r, p)| (&r.image, &p.image))
            .collect();
        converged_mse(&pairs)
    };
    let several_seeds = seeds.len() > 1;
    let mut measure =
        |label: String, plan: &Plan, key, renders: &[Rc<CyclesRender>]| -> Result<Point> {
            let rendered = &renders[0];
            let (error, difference) = image_error(&reference.image, &rendered.image)?;
            save(&label, &rendered.image)?;
            save(&format!("{label}.diff"), &difference)?;
            let scores = match scored.iter().find(|(k, _)| *k == key) {
                Some(&(_, scores)) => scores,
                None => {
                    let scores = sweep.geometry_scores(&terrain_meshes(scene, &key)?);
                    scored.push((key, scores));
                    scores
                }
            };
            let mut point = point_of(label, scores, error, rendered.render_ms);
            if several_seeds {
                point.paired_mse = Some(point.mse);
                point.mse = error_at_seeds(renders);
                point.geometry_mse = point.mse;
                point.psnr = psnr(point.mse);
            }
            point.peak_memory_mb = Some(rendered.peak_memory_mb);
            point.noise_correlation = seed_noise
                .as_ref()
                .and_then(|n| n.correlation(&rendered.image));
            point.texture_bytes = rendered.manifest.gltf_texture_bytes();
            point.bake_ms = rendered.bake_ms;
            point.prepass_ms = plan.prepass.millis;
            Ok(point)
        };

    let mut points = Vec::new();
    for level in 0..=uniform_levels {
        let label = format!("uniform-{level}");
        let plan = uniform(&reference_sizes, level);
        let rendered = render(&label, &plan, seeds.clone(), None)?;
        let mut point = measure(label, &plan, uniform_key(scene, level), &rendered)?;
        point.level = Some(level);
        point.prepass_ms = 0.0;
        points.push(point);
        progress.inc(1);
    }
    for (series, pe, plan) in &plans {
        let label = match pe {
            Some(pe) => format!("{}-{pe}", series.name()),
            None => series.name().to_string(),
        };
        let rendered = render(&label, plan, seeds.clone(), None)?;
        let mut point = measure(label.clone(), plan, plan_key(scene, plan), &rendered)?;
        point.series = *series;
        point.pixel_error = *pe;
        // With a terrain, the same meshes with the reference textures too: geometry alone.
        if has_terrain {
            let geometry_only = plan.with_content(scene, &reference_sizes, None);
            let alone = render(
                &format!("{label}-geometry"),
                &geometry_only,
                seeds.clone(),
                None,
            )?;
            point.geometry_mse = error_at_seeds(&alone);
        }
        points.push(point);
        progress.inc(1);
    }
    // The first plan once more, it and the reference both at the second seed: how much a
    // paired measurement (point and reference at one seed) moves with the seed.
    let paired_repeat = match (plans.first(), points.get(uniform_levels as usize + 1)) {
        (Some((_, _, plan)), Some(first)) => {
            let again = &render(&format!("{}-seed-1", first.label), plan, 1..2, None)?[0];
            Some(PairedRepeat {
                point: first.label.clone(),
                mse: [
                    first.paired_mse.unwrap_or(first.mse),
                    mse(&second_seed.image, &again.image),
                ],
            })
        }
        _ => None,
    };
    for &tolerance in &tin_tolerances {
        let plan = super::peers::tin_plan(base, scene, &reference_sizes, tolerance);
        let label = super::peers::tin_label(tolerance);
        let rendered = render(&label, &plan, seeds.clone(), None)?;
        let mut point = measure(label, &plan, plan_key(scene, &plan), &rendered)?;
        point.series = SeriesKind::Tin;
        point.tolerance = Some(tolerance);
        point.prepass_ms = 0.0;
        points.push(point);
        progress.inc(1);
    }
    // Cycles' own adaptive subdivision of uniform level 0 (the base mesh), displaced by the
    // height map at render time. Its geometry scores and bytes are the base mesh's: the diced
    // mesh lives only inside Cycles, and what it costs is Blender's peak memory.
    for &rate in &dicing_rates {
        let adaptive = Adaptive::of(scene, rate)?;
        let plan = uniform(&reference_sizes, 0);
        let label = format!("{}-{rate}", SeriesKind::CyclesAdaptive.name());
        let rendered = render(&label, &plan, seeds.clone(), Some(&adaptive))?;
        let mut point = measure(label, &plan, uniform_key(scene, 0), &rendered)?;
        point.series = SeriesKind::CyclesAdaptive;
        point.dicing_rate = Some(rate);
        point.prepass_ms = 0.0;
        points.push(point);
        progress.inc(1);
    }
    for candidate in candidates {
        let label = format!("{}-{}", candidate.series.name(), candidate.budget_mb);
        let (plan, key) = match &candidate.geometry {
            CandidateGeometry::Planned(plan) => (plan.as_ref().clone(), plan_key(scene, plan)),
            CandidateGeometry::Uniform(level) => (
                uniform(&candidate.sizes, *level),
                uniform_key(scene, *level),
            ),
        };
        let rendered = render(&label, &plan, seeds.clone(), None)?;
        let mut point = measure(label, &plan, key, &rendered)?;
        point.series = candidate.series;
        point.budget_mb = Some(candidate.budget_mb);
        point.predicted_error = candidate.predicted_error;
        point.prepass_ms = candidate.prepass_ms;
        points.push(point);
        progress.inc(1);
    }
    // Each distinct bake is rendered once at each seed (the reference's renders, the half
    // grid's and the paired repeat's not counted, as the sweep does not count its reference;
    // at several seeds the repeat is the first plan's seed-1 render, a hit not counted either).
    let repeat_made = paired_repeat.is_some() && !several_seeds;
    let repeat_hit = paired_repeat.is_some() && several_seeds;
    let repeats = references.len() + repeat_made as usize + half_grid_mse.is_some() as usize;
    let reuse = Reuse {
        renders: made.len().saturating_sub(repeats),
        render_hits: hits - repeat_hit as usize,
        ..Reuse::default()
    };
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
            referee: Referee::Cycles,
            supersample: 1,
            samples: Some(cycles.samples),
            seeds: several_seeds.then_some(seeds.end),
            noise_floor_mse: Some(noise_floor_mse),
            paired_repeat,
            camera: format!("{:?} -> {:?}", camera.eye, camera.target),
            textures: (reference.manifest.textures.iter())
                .map(|t| ReferenceTexture {
                    name: t.name.clone(),
                    size: [t.width, t.height],
                })
                .collect(),
        },
        equal_error: super::equal_error(&points),
        budget_rank_correlation: super::budget_rank_correlation(&points),
        points,
        reuse,
        peak_rss_bytes: 0,
    })
}
