//! Running the whole planner on a loaded scene: prepass on a backend, then the plan. This is the
//! library entry point every command, the evaluation and the tests share: [`Planner`] for
//! callers, [`plan_loaded`] beneath it for those that hold a backend already.

use super::{build_plan, Plan, PrepassInfo, Stages};
use crate::prepass::{Backend, BackendChoice, PrepassOutput};
use crate::scene::Scene;
use anyhow::{Context, Result};

/// An opened prepass backend and how its plans are run and reported.
///
/// ```
/// use lodplan::lod::Planner;
/// use lodplan::prepass::BackendChoice;
/// use lodplan::scene::load_scene_str;
///
/// // A 4 x 4 checker on a quad that fills a quarter of a 64 x 64 image.
/// let scene = load_scene_str(r#"{
///     "render": { "width": 64, "height": 64 },
///     "cameras": [{ "eye": [0, 0, 2], "target": [0, 0, 0], "fov_y_deg": 60 }],
///     "textures": [{ "name": "paint", "usage": "diffuse",
///                    "procedural": { "generator": "checker", "params": { "squares": 4 } } }],
///     "materials": [{ "name": "m", "textures": { "diffuse": "paint" } }],
///     "objects": [{ "name": "quad", "material": "m", "mesh": { "path": "quad.obj" } }]
/// }"#, std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/terrain_fixtures/demo")))?;
/// let plan = Planner::open(BackendChoice::Cpu)?.reproducible(true).plan(&scene)?;
/// let paint = &plan.textures[0];
/// assert!(paint.width > 8 && paint.width <= 64, "about one texel per pixel: {}", paint.width);
/// # anyhow::Ok(())
/// ```
pub struct Planner {
    backend: Backend,
    run: PlanRun,
}

impl Planner {
    /// Opens `choice`'s backend (`Auto` falls back to the CPU, and every plan says why).
    pub fn open(choice: BackendChoice) -> Result<Self> {
        let opened = Backend::open(choice)?;
        Ok(Self {
            backend: opened.backend,
            run: PlanRun {
                fallback_reason: opened.fallback_reason,
                device_ms: opened.device_ms,
                ..PlanRun::default()
            },
        })
    }

    /// Zero every timing, so that the same scene gives the same plan bit for bit.
    pub fn reproducible(mut self, on: bool) -> Self {
        self.run.reproducible = on;
        self
    }

    /// Keep each view's own levels in the plan besides their maximum.
    pub fn per_view(mut self, on: bool) -> Self {
        self.run.per_view = on;
        self
    }

    /// Fit every plan into `bytes` of textures and terrain geometry (`None`: no budget).
    pub fn budget_bytes(mut self, bytes: Option<u64>) -> Self {
        self.run.budget_bytes = bytes;
        self
    }

    /// The opened backend.
    pub fn backend(&self) -> &Backend {
        &self.backend
    }

    /// Why the backend is the CPU although a GPU was asked for (`Auto` only).
    pub fn fallback_reason(&self) -> Option<&str> {
        self.run.fallback_reason.as_deref()
    }

    /// How plans are run, for [`plan_loaded`] and the evaluation.
    pub fn run(&self) -> &PlanRun {
        &self.run
    }

    /// The prepass and the plan of `scene`.
    pub fn plan(&self, scene: &Scene) -> Result<Plan> {
        plan_loaded(scene, &self.backend, &self.run)
    }
}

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
    /// Fit textures and terrain geometry into this many bytes (`--budget-mb`).
    pub budget_bytes: Option<u64>,
}

impl PlanRun {
    /// A run that zeroes every timing.
    pub fn reproducible() -> Self {
        Self {
            reproducible: true,
            ..Self::default()
        }
    }
}

/// Plans an already loaded scene on an opened backend.
pub fn plan_loaded(scene: &Scene, backend: &Backend, run: &PlanRun) -> Result<Plan> {
    plan_from_prepass(scene, backend, &prepass_of(scene, backend)?, run)
}

/// The prepass of `scene` on `backend`, for [`plan_from_prepass`].
pub fn prepass_of(scene: &Scene, backend: &Backend) -> Result<PrepassOutput> {
    (backend.run(scene)).with_context(|| format!("prepass of {}", scene.path.display()))
}

/// The plan of `scene` from `output`, the prepass of `scene` or of a scene that differs from it
/// only in what the prepass does not read: the subdivision's metric (`compare` plans both
/// metrics at a target from one prepass; a test holds the two plans equal). Every plan made
/// from `output` reports its time.
pub fn plan_from_prepass(
    scene: &Scene,
    backend: &Backend,
    output: &PrepassOutput,
    run: &PlanRun,
) -> Result<Plan> {
    let mut timings = output.timings;
    timings.device_ms += run.device_ms;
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
        target: scene.plan.target,
        texels_per_pixel: scene.plan.texels_per_pixel(),
        tracing: output.tracing,
        millis: 0.0,
        stages: Stages::new(timings, 0.0),
    };
    let mut plan = build_plan(scene, output, info, run.per_view);
    if let Some(budget) = run.budget_bytes {
        plan = super::fit_budget(scene, &output.views, plan, budget)
            .with_context(|| format!("budget for {}", scene.path.display()))?;
    }
    if run.reproducible {
        plan.prepass.millis = 0.0;
        plan.prepass.stages = Stages::default();
        plan.prepass.tracing.bvh_ms = 0.0;
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::LevelMetric;

    /// The prepass reads no metric: both metrics' plans from one prepass are the plans each
    /// makes from its own, and they differ (so the comparison could fail).
    #[test]
    fn both_metrics_plan_from_one_prepass_as_from_their_own() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("terrain_fixtures/demo/scene.json");
        let mut scene = crate::scene::load_scene(&path).unwrap();
        let backend = Backend::open(BackendChoice::Cpu).unwrap().backend;
        scene.plan.subdivision.metric = LevelMetric::Edge;
        let shared = prepass_of(&scene, &backend).unwrap();
        let json = |plan: &Plan| serde_json::to_string(plan).unwrap();
        let mut plans = Vec::new();
        for metric in [LevelMetric::Edge, LevelMetric::Error] {
            scene.plan.subdivision.metric = metric;
            let run = PlanRun::reproducible();
            let own = plan_loaded(&scene, &backend, &run).unwrap();
            let from_shared = plan_from_prepass(&scene, &backend, &shared, &run).unwrap();
            assert_eq!(json(&from_shared), json(&own), "{metric:?}");
            plans.push(json(&own));
        }
        assert_ne!(plans[0], plans[1]);
    }
}
