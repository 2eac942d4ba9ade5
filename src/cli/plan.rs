//! `lodplan plan` and `lodplan demo`: prepass, plan, table, JSON.

use super::megabytes;
use crate::lod::{build_plan, Plan, PrepassInfo, RegionPlan, Stages, Visibility};
use crate::prepass::{Backend, BackendChoice};
use crate::scene::{load_scene, Formula, LevelMetric, ReflectionPolicy, Scene};
use anyhow::{Context, Result};
use std::path::Path;

#[derive(Debug, Clone, Default, clap::Args)]
pub struct PlanOptions {
    /// Rasterizer: the GPU when one opens (auto), the GPU or fail (gpu), the CPU (cpu).
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Resolution formula; overrides the scene's `plan.formula`.
    #[arg(long, value_enum)]
    pub formula: Option<Formula>,
    /// Subdivision level metric; overrides the scene's `plan.subdivision.metric`.
    #[arg(long, value_enum)]
    pub metric: Option<LevelMetric>,
    /// Rendered pixels an edge or a deviation may span; overrides `plan.subdivision.pixel_error`.
    #[arg(long)]
    pub pixel_error: Option<f32>,
    /// How objects seen only in mirrors are planned; overrides `plan.reflections.policy`.
    #[arg(long, value_enum)]
    pub reflections: Option<ReflectionPolicy>,
    /// Write zeros for timings, so that the same scene gives a byte-identical plan file.
    #[arg(long)]
    pub reproducible: bool,
    /// Also report each view's own requirement (the plan is their maximum).
    #[arg(long)]
    pub per_view: bool,
}

impl PlanOptions {
    /// Applies the command-line overrides to a loaded scene.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(formula) = self.formula {
            scene.plan.formula = formula;
        }
        if let Some(metric) = self.metric {
            scene.plan.subdivision.metric = metric;
        }
        if let Some(policy) = self.reflections {
            scene.plan.reflections.policy = policy;
        }
        if let Some(pe) = self.pixel_error {
            if !(pe.is_finite() && pe > 0.0) {
                anyhow::bail!("--pixel-error must be positive, got {pe}");
            }
            scene.plan.subdivision.pixel_error = pe;
        }
        Ok(())
    }
}

/// Loads the scene at `path` and plans it: the library form of `lodplan plan`.
pub fn plan_scene(path: &Path, options: &PlanOptions) -> Result<Plan> {
    let mut scene = load_scene(path)?;
    options.apply(&mut scene)?;
    let (backend, fallback_reason, device_ms) = Backend::open(options.backend)?;
    let run = PlanRun {
        fallback_reason,
        device_ms,
        reproducible: options.reproducible,
        per_view: options.per_view,
    };
    plan_loaded(&scene, &backend, &run)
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
        traced_rays: output.traced_rays,
        millis: 0.0,
        stages: Stages::new(output.timings, 0.0),
    };
    let mut plan = build_plan(scene, &output, info, run.per_view);
    if run.reproducible {
        plan.prepass.millis = 0.0;
        plan.prepass.stages = Stages::default();
    }
    Ok(plan)
}

pub(super) fn run_plan(scene: &Path, output: Option<&Path>, options: &PlanOptions) -> Result<()> {
    let plan = plan_scene(scene, options)?;
    print_plan(&plan);
    if let Some(path) = output {
        super::write_json(path, &plan)?;
        println!("plan written to {}", path.display());
    }
    Ok(())
}

fn print_plan(plan: &Plan) {
    let p = &plan.prepass;
    println!(
        "prepass: {} on {}, raster {}x{} for render {}x{}, {} camera(s), {:.1} ms",
        p.backend,
        p.adapter,
        p.raster[0],
        p.raster[1],
        p.render[0],
        p.render[1],
        p.cameras,
        p.millis
    );
    if let Some(reason) = &p.fallback_reason {
        println!("  (no GPU: {reason})");
    }
    let name_width = plan
        .textures
        .iter()
        .map(|t| t.name.len())
        .max()
        .unwrap_or(7)
        .max(7);
    println!(
        "{:<name_width$}  {:<10}  {:>11}  {:>11}  {:>9}  {:>9}  status",
        "texture", "usage", "source", "planned", "MB before", "MB after"
    );
    for t in &plan.textures {
        let status = match (t.status, t.limited_by) {
            (Visibility::Unseen, _) => "unseen".to_string(),
            (Visibility::Seen, None) => "seen".to_string(),
            (Visibility::Seen, Some(limit)) => format!("seen, limited by {limit:?}"),
        };
        println!(
            "{:<name_width$}  {:<10}  {:>11}  {:>11}  {:>9.3}  {:>9.3}  {status}",
            t.name,
            format!("{:?}", t.usage).to_lowercase(),
            format!("{}x{}", t.reference[0], t.reference[1]),
            format!("{}x{}", t.width, t.height),
            megabytes(t.reference_bytes),
            megabytes(t.bytes),
        );
    }
    let totals = &plan.totals;
    let ratio = totals.reference_texture_bytes as f64 / totals.texture_bytes.max(1) as f64;
    println!(
        "total texture memory: {:.3} MB -> {:.3} MB ({ratio:.2}x less)",
        megabytes(totals.reference_texture_bytes),
        megabytes(totals.texture_bytes)
    );
    for o in &plan.objects {
        if o.status == Visibility::Unseen {
            println!("object {:?} is not visible from any camera", o.name);
        }
        if o.regions.is_empty() {
            continue;
        }
        let levels = |f: fn(&RegionPlan) -> u32| {
            let l: Vec<u32> = o.regions.iter().map(f).collect();
            (*l.iter().min().unwrap_or(&0), *l.iter().max().unwrap_or(&0))
        };
        let unseen = o
            .regions
            .iter()
            .filter(|r| r.status == Visibility::Unseen)
            .count();
        let capped = o.regions.iter().filter(|r| r.limited_by.is_some()).count();
        let (lo, hi) = levels(|r| r.level);
        let (elo, ehi) = levels(|r| r.edge_level);
        let (rlo, rhi) = levels(|r| r.error_level);
        println!(
            "terrain {:?}: {} regions, levels {lo}..{hi} ({:?} metric; edge {elo}..{ehi}, error {rlo}..{rhi}), {unseen} unseen, {capped} capped",
            o.name,
            o.regions.len(),
            plan.prepass.subdivision.metric
        );
    }
}
