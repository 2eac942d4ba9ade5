//! The `budget` series of the sweep: per budget the plan `--budget-mb` makes, and two baselines
//! at the same memory that choose without a budget model. `budget-mip-bias`: the unconstrained
//! plan with one global bias on everything (every texture the same powers of two smaller,
//! every region the same levels coarser), the least that fits: what a user of lodplan without
//! a budget would do. `budget-uniform`: what a user without lodplan does: every texture at its
//! reference size under one global mip bias and uniform subdivision, the textures kept to the
//! unconstrained plan's share of the memory and the finest uniform level that fits the rest.

use super::report::SeriesKind;
use crate::lod::{coarser_size, plan_loaded, GeometryCosts, Plan, PlanRun};
use crate::prepass::Backend;
use crate::scene::{Geometry as ObjectGeometry, Scene};
use crate::terrain::estimate_geometry_bytes;
use anyhow::{bail, Context, Result};

/// A point's terrain: a plan's regions and levels, or uniform subdivision at a level.
pub(super) enum Geometry {
    Planned(Box<Plan>),
    Uniform(u32),
}

/// One configuration of the budget series, to be measured like any plan.
pub(super) struct Candidate {
    pub series: SeriesKind,
    pub budget_mb: f64,
    pub sizes: Vec<[u32; 2]>,
    pub geometry: Geometry,
    /// The plan's own prediction (`budget` only).
    pub predicted_error: Option<f64>,
    pub prepass_ms: f64,
}

/// Per budget (MB) the budget plan and the baselines that fit it (a baseline that cannot get
/// under the budget at all is left out).
pub(super) fn candidates(
    scene: &Scene,
    backend: &Backend,
    budgets_mb: &[f64],
) -> Result<Vec<Candidate>> {
    if budgets_mb.is_empty() {
        return Ok(Vec::new());
    }
    let free = plan_loaded(scene, backend, &PlanRun::default()).context("unconstrained plan")?;
    let costs = GeometryCosts::of(scene, &free)?;
    let mut out = Vec::new();
    for &mb in budgets_mb {
        if !(mb.is_finite() && mb > 0.0) {
            bail!("budgets must be positive numbers of MB, got {mb}");
        }
        let bytes = (mb * 1e6).round() as u64;
        let run = PlanRun {
            budget_bytes: Some(bytes),
            ..PlanRun::default()
        };
        let plan =
            plan_loaded(scene, backend, &run).with_context(|| format!("budget of {mb} MB"))?;
        out.push(Candidate {
            series: SeriesKind::Budget,
            budget_mb: mb,
            sizes: sizes_of(&plan),
            predicted_error: plan.budget.as_ref().map(|b| b.predicted_error),
            prepass_ms: plan.prepass.millis,
            geometry: Geometry::Planned(Box::new(plan)),
        });
        out.extend(
            global_bias(scene, &free, &costs, bytes).map(|plan| Candidate {
                series: SeriesKind::BudgetMipBias,
                budget_mb: mb,
                sizes: sizes_of(&plan),
                predicted_error: None,
                prepass_ms: free.prepass.millis,
                geometry: Geometry::Planned(Box::new(plan)),
            }),
        );
        out.extend(
            uniform(scene, &free, &costs, bytes).map(|(sizes, level)| Candidate {
                series: SeriesKind::BudgetUniform,
                budget_mb: mb,
                sizes,
                predicted_error: None,
                prepass_ms: 0.0,
                geometry: Geometry::Uniform(level),
            }),
        );
    }
    Ok(out)
}

/// A plan's texture sizes, in scene order.
pub(super) fn sizes_of(plan: &Plan) -> Vec<[u32; 2]> {
    plan.textures.iter().map(|t| [t.width, t.height]).collect()
}

/// `size` `k` powers of two coarser, as the budget steps it.
fn halved(size: [u32; 2], k: u32, floor: u32) -> [u32; 2] {
    (0..k).fold(size, |s, _| coarser_size(s, floor))
}

fn texture_bytes(free: &Plan, sizes: &[[u32; 2]]) -> u64 {
    (free.textures.iter().zip(sizes))
        .map(|(t, &s)| t.usage.bytes_at(s))
        .sum()
}

/// The unconstrained plan with the least global bias `k` that fits: textures halved `k` times,
/// regions `k` levels coarser.
fn global_bias(scene: &Scene, free: &Plan, costs: &GeometryCosts, budget: u64) -> Option<Plan> {
    let (floor_size, floor_level) = (scene.plan.min_size, scene.plan.subdivision.min_level);
    for k in 0..=32 {
        let sizes: Vec<[u32; 2]> = (free.textures.iter())
            .map(|t| halved([t.width, t.height], k, floor_size))
            .collect();
        let levels = |o: usize| -> Vec<u32> {
            (free.objects[o].regions.iter())
                .map(|r| r.level.saturating_sub(k).max(floor_level.min(r.level)))
                .collect()
        };
        let total = texture_bytes(free, &sizes) + costs.total(scene, |o| Some(levels(o)));
        if total <= budget {
            let mut plan = free.clone();
            for (t, s) in plan.textures.iter_mut().zip(&sizes) {
                (t.width, t.height) = (s[0], s[1]);
            }
            for o in 0..plan.objects.len() {
                let coarser = levels(o);
                for (r, level) in plan.objects[o].regions.iter_mut().zip(coarser) {
                    r.level = level;
                }
            }
            return Some(plan);
        }
    }
    None
}

/// Reference textures under the least global mip bias that keeps them within the unconstrained
/// plan's texture share of `budget`, and the finest uniform level that fits the rest.
fn uniform(
    scene: &Scene,
    free: &Plan,
    costs: &GeometryCosts,
    budget: u64,
) -> Option<(Vec<[u32; 2]>, u32)> {
    let free_geometry = costs.total(scene, |_| None);
    let free_textures = free.totals.texture_bytes;
    let share = free_textures as f64 / (free_textures + free_geometry).max(1) as f64;
    let texture_budget = (budget as f64 * share) as u64;
    let sizes = (0..=32).find_map(|k| {
        let sizes: Vec<[u32; 2]> = (free.textures.iter())
            .map(|t| halved(t.reference, k, scene.plan.min_size))
            .collect();
        (texture_bytes(free, &sizes) <= texture_budget).then_some(sizes)
    })?;
    let rest = budget.checked_sub(texture_bytes(free, &sizes))?;
    let level = (0..=scene.plan.subdivision.max_level)
        .rev()
        .find(|&level| {
            let scheme = scene.plan.subdivision.scheme;
            let uniform: u64 = (scene.objects.iter())
                .filter_map(|o| match &o.geometry {
                    ObjectGeometry::Terrain(t) => {
                        Some(o.leaf_count() as u64 * estimate_geometry_bytes(t, &[level], scheme))
                    }
                    ObjectGeometry::Mesh(_) => None,
                })
                .sum();
            uniform <= rest
        })?;
    Some((sizes, level))
}
