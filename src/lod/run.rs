//! Running the whole planner on a loaded scene: prepass on a backend, then the plan. This is the
//! library entry point every command, the evaluation and the tests share.

use super::{build_plan, Plan, PrepassInfo, Stages};
use crate::prepass::Backend;
use crate::scene::Scene;
use anyhow::{Context, Result};

/// How a plan is run and reported, beyond the scene itself.
#[derive(Debug, Clone, Default)]
pub struct PlanRun {
    /// Why `--backend auto` fell back to the CPU, when it did.
    pub fallback_reason: Option<String>,
    /// Time it took to open the backend, counted into the prepass.
    pub device_ms: f64,
    /// Zero every timing (byte-identical plans).
    pub reproducible: bool,
    /// Keep each view's own plan.
    pub per_view: bool,
}

impl PlanRun {
    pub fn reproducible() -> Self {
        Self {
            reproducible: true,
            ..Self::default()
        }
    }
}

/// Plans an already loaded scene on an opened backend.
pub fn plan_loaded(scene: &Scene, backend: &Backend, run: &PlanRun) -> Result<Plan> {
    let mut output = backend
        .run(scene)
        .with_context(|| format!("prepass of {}", scene.path.display()))?;
    output.timings.device_ms += run.device_ms;
    let info = PrepassInfo {
        backend: backend.name().to_string(),
        adapter: backend.adapter(),
        fallback_reason: run.fallback_reason.clone(),
        raster: [scene.raster.width, scene.raster.height],
        render: [scene.render.width, scene.render.height],
        cameras: scene.cameras.len(),
        formula: scene.plan.formula,
        subdivision: scene.plan.subdivision,
        reflections: scene.plan.reflections,
        transparency: scene.plan.transparency,
        guard_band: scene.plan.guard_band,
        tracing: output.tracing,
        millis: 0.0,
        stages: Stages::new(output.timings, 0.0),
    };
    let mut plan = build_plan(scene, &output, info, run.per_view);
    if run.reproducible {
        plan.prepass.millis = 0.0;
        plan.prepass.stages = Stages::default();
        plan.prepass.tracing.bvh_ms = 0.0;
    }
    Ok(plan)
}
