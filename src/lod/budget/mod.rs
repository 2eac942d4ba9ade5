//! Fitting a memory budget (`--budget-mb`): from the unconstrained plan, take the step with the
//! least predicted error per byte saved (one axis of a texture halved, one level off a
//! terrain region) until textures and terrain geometry fit.
//!
//! The prediction (`spare`): a pixel that has `s` levels of detail to spare at the plan loses
//! `k - s` levels when its item is `k` levels coarser, weighted by where it was seen. A texture
//! is measured at each size it may take (its footprint in texels at that size, against the
//! target's texels per pixel); a region step multiplies the position error
//! by the edge shrink (`edge` metric) or its square (`error`), so a pixel whose own footprint
//! is `f` times the region's worst has `log f / log shrink` (or half that) levels to spare. A
//! texture's levels are weighted by the energy of its content in the bands lost, relative to
//! the scene's typical texture band (`detail`), so a typical level of either is one unit: the
//! model ranks steps, it does not claim an image error. Steps of equal cost per byte go by
//! name, so a scene and a budget give one plan, bit for bit.

mod cost;
mod detail;
pub(super) mod report;
mod sizes;
mod spare;

pub use cost::GeometryCosts;

use super::plan::{Plan, TextureLimit};
use super::LevelLimit;
use crate::prepass::Footprints;
use crate::scene::{Geometry, Scene};
use anyhow::{bail, Result};
use sizes::SizeLattice;
use spare::{spare_levels, Filter};

pub use report::{BudgetReport, GivenUp};

/// A texture or region the budget can make coarser: its bytes, its size or level and its
/// predicted error at each number of steps off (index 0: the plan's).
struct BudgetItem {
    name: String,
    target: Target,
    bytes: Vec<u64>,
    coarser: Vec<Coarser>,
    errors: Vec<f64>,
}

/// A texture's size or a region's level.
#[derive(Debug, Clone, Copy)]
enum Coarser {
    Size([u32; 2]),
    Level(u32),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Target {
    Texture(usize),
    Region { object: usize, region: usize },
}

impl BudgetItem {
    /// Predicted error per byte saved of its next step, `None` when it has none left.
    fn next_cost(&self, steps: usize) -> Option<f64> {
        let saved = self.bytes[steps].checked_sub(*self.bytes.get(steps + 1)?)?;
        let extra = self.errors[steps + 1] - self.errors[steps];
        Some(extra / saved.max(1) as f64)
    }
}

/// The plan for at most `budget_bytes`: `plan` unchanged when it fits, else coarsened step by
/// step; refused when even the smallest plan does not fit. `views` are the prepass's footprints
/// the plan was made from.
pub fn fit_budget(
    scene: &Scene,
    views: &[Vec<Footprints>],
    mut plan: Plan,
    budget_bytes: u64,
) -> Result<Plan> {
    let costs = GeometryCosts::of(scene, &plan)?;
    let details = detail::details(scene, &plan)?;
    let items = budget_items(scene, views, &plan, &costs, &details);
    let total =
        |steps: &[usize]| -> u64 { items.iter().zip(steps).map(|(i, &k)| i.bytes[k]).sum() };
    let mut steps = vec![0usize; items.len()];
    let need_bytes = total(&steps);
    let minimum: Vec<usize> = items.iter().map(|i| i.bytes.len() - 1).collect();
    let minimum_bytes = total(&minimum);
    if budget_bytes < minimum_bytes {
        bail!(
            "a budget of {:.3} MB is below the smallest plan of this scene, {:.3} MB (every texture at {} texels, every terrain region at level {})",
            budget_bytes as f64 / 1e6,
            minimum_bytes as f64 / 1e6,
            scene.plan.min_size,
            scene.plan.subdivision.min_level
        );
    }
    let mut current = need_bytes;
    while current > budget_bytes {
        let (best, _) = (items.iter().enumerate())
            .filter_map(|(i, item)| item.next_cost(steps[i]).map(|c| (i, c)))
            .min_by(|(a, ca), (b, cb)| {
                ca.total_cmp(cb)
                    .then_with(|| items[*a].name.cmp(&items[*b].name))
                    .then_with(|| items[*a].target.cmp(&items[*b].target))
            })
            .expect("the minimum fits, so a step is left");
        current -= items[best].bytes[steps[best]] - items[best].bytes[steps[best] + 1];
        steps[best] += 1;
    }
    // The last step may have overshot: give back, best error saved per byte first, every step
    // that still fits and saves any error.
    loop {
        let back = (items.iter().enumerate())
            .filter(|(i, item)| {
                steps[*i] > 0
                    && current + item.bytes[steps[*i] - 1] - item.bytes[steps[*i]] <= budget_bytes
            })
            .map(|(i, item)| (i, item.next_cost(steps[i] - 1).unwrap_or(0.0)))
            .filter(|&(_, gain)| gain > 0.0)
            .max_by(|(a, ca), (b, cb)| {
                ca.total_cmp(cb)
                    .then_with(|| items[*b].name.cmp(&items[*a].name))
                    .then_with(|| items[*b].target.cmp(&items[*a].target))
            });
        let Some((i, _)) = back else { break };
        steps[i] -= 1;
        current += items[i].bytes[steps[i]] - items[i].bytes[steps[i] + 1];
    }
    let pixels = (scene.render.width as f64) * (scene.render.height as f64) * views.len() as f64;
    let mut given_up = Vec::new();
    let mut predicted = 0.0;
    for (item, &k) in items.iter().zip(&steps) {
        if k == 0 {
            continue;
        }
        let error = item.errors[k];
        predicted += error;
        given_up.push(GivenUp {
            item: item.name.clone(),
            steps: k as u32,
            bytes_saved: item.bytes[0] - item.bytes[k],
            predicted_error: error,
        });
        apply(&mut plan, item.target, item.coarser[k], item.bytes[k]);
    }
    given_up.sort_by(|a, b| a.item.cmp(&b.item));
    plan.totals.texture_bytes = plan.textures.iter().map(|t| t.bytes).sum();
    plan.budget = Some(BudgetReport {
        budget_bytes,
        need_bytes,
        planned_bytes: current,
        minimum_bytes,
        mip_chains: false,
        predicted_error: predicted / pixels.max(1.0),
        given_up,
    });
    Ok(plan)
}

/// Every texture and every terrain region of `plan`, with the bytes of each step off.
fn budget_items(
    scene: &Scene,
    views: &[Vec<Footprints>],
    plan: &Plan,
    costs: &GeometryCosts,
    details: &[detail::Detail],
) -> Vec<BudgetItem> {
    let floor = scene.plan.min_size;
    let filter = Filter::of(plan.prepass.target);
    let lattices: Vec<SizeLattice> = (plan.textures.iter())
        .map(|t| SizeLattice::of([t.width, t.height], floor, filter))
        .collect();
    let candidates: Vec<Vec<[u32; 2]>> = lattices.iter().map(|l| l.sizes().collect()).collect();
    let (texture_errors, region_spare) = spare_levels(scene, views, plan, &candidates, details);
    let mut items = Vec::new();
    let textures = plan.textures.iter().zip(&lattices).zip(candidates);
    for (t, (((texture, lattice), sizes), errors)) in textures.zip(texture_errors).enumerate() {
        let path = lattice.path(&errors);
        items.push(BudgetItem {
            name: texture.name.clone(),
            target: Target::Texture(t),
            bytes: (path.iter())
                .map(|&k| texture.usage.bytes_at(sizes[k]))
                .collect(),
            errors: path.iter().map(|&k| errors[k]).collect(),
            coarser: path.iter().map(|&k| Coarser::Size(sizes[k])).collect(),
        });
    }
    let min_level = scene.plan.subdivision.min_level;
    for (object, (o, spares)) in plan.objects.iter().zip(region_spare).enumerate() {
        if !matches!(scene.objects[object].geometry, Geometry::Terrain(_)) {
            continue;
        }
        for (region, (r, spare)) in o.regions.iter().zip(spares).enumerate() {
            let levels: Vec<u32> = (min_level.min(r.level)..=r.level).rev().collect();
            items.push(BudgetItem {
                name: format!("{}#{region}", o.name),
                target: Target::Region { object, region },
                bytes: (levels.iter())
                    .map(|&level| costs.region_bytes(scene, object, region, level))
                    .collect(),
                errors: (0..levels.len() as u32).map(|k| spare.error(k)).collect(),
                coarser: levels.into_iter().map(Coarser::Level).collect(),
            });
        }
    }
    items
}

/// A texture one power of two coarser: each side halved (rounded up), none below `floor` nor
/// grown to it.
pub fn coarser_size(size: [u32; 2], floor: u32) -> [u32; 2] {
    size.map(|s| s.div_ceil(2).max(floor).min(s))
}

/// Puts `target`'s coarser size or level into the plan.
fn apply(plan: &mut Plan, target: Target, coarser: Coarser, bytes: u64) {
    match (target, coarser) {
        (Target::Texture(t), Coarser::Size([width, height])) => {
            let texture = &mut plan.textures[t];
            (texture.width, texture.height, texture.bytes) = (width, height, bytes);
            texture.limited_by = Some(TextureLimit::Budget);
        }
        (Target::Region { object, region }, Coarser::Level(level)) => {
            let region = &mut plan.objects[object].regions[region];
            region.level = level;
            region.limited_by = Some(LevelLimit::Budget);
        }
        _ => unreachable!("a texture has sizes, a region levels"),
    }
}
