//! `lodplan plan` and `lodplan demo`: prepass, plan, table, JSON.

use super::megabytes;
use crate::lod::{split_into_shards, ObjectCap, Plan, Planner, RegionPlan, Visibility};
use crate::prepass::{BackendChoice, Source};
use crate::scene::{
    load_scene, Formula, LevelMetric, ReflectionPolicy, RenderTarget, Scene, TerrainMesher,
};
use anyhow::Result;
use clap::ValueEnum;
use std::path::Path;

/// Options of `lodplan plan`, shared by the commands that plan.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PlanOptions {
    /// Rasterizer: a hardware GPU when one opens, else the CPU (auto); the GPU, lavapipe too, or fail (gpu); the CPU (cpu).
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// The renderer family the plan is for (how many texels a pixel needs); overrides the
    /// scene's `plan.target`.
    #[arg(long, value_enum)]
    pub target: Option<RenderTarget>,
    /// Resolution formula; overrides the scene's `plan.formula`.
    #[arg(long, value_enum)]
    pub formula: Option<Formula>,
    /// Subdivision level metric; overrides the scene's `plan.subdivision.metric`.
    #[arg(long, value_enum)]
    pub metric: Option<LevelMetric>,
    /// How terrain meshes are made (a greedy TIN or an RTIN held to each region's tolerance, or
    /// each region at its level); overrides the scene's `plan.subdivision.mesher`.
    #[arg(long, value_enum)]
    pub mesher: Option<TerrainMesher>,
    /// Rendered pixels an edge or a deviation may span; overrides `plan.subdivision.pixel_error`.
    #[arg(long)]
    pub pixel_error: Option<f32>,
    /// The fraction of the pixel error a terrain's outline (against the sky or farther ground)
    /// is held to, in (0, 1]; overrides `plan.subdivision.silhouette_error`.
    #[arg(long)]
    pub silhouette_error: Option<f32>,
    /// How objects seen only in mirrors are planned; overrides `plan.reflections.policy`.
    #[arg(long, value_enum)]
    pub reflections: Option<ReflectionPolicy>,
    /// Write zeros for timings, so that the same scene gives a byte-identical plan file.
    #[arg(long)]
    pub reproducible: bool,
    /// Also report each view's own requirement (the plan is their maximum).
    #[arg(long)]
    pub per_view: bool,
    /// Plan for this view only (a camera's name, as reports give it: a glTF camera's name).
    #[arg(long)]
    pub camera: Option<String>,
    /// Fit textures and terrain geometry into this many MB (10^6 bytes), giving up the detail
    /// whose loss is predicted to cost the least image error per byte.
    #[arg(long)]
    pub budget_mb: Option<f64>,
}

impl PlanOptions {
    /// The planning overrides given, as flags: what a plan read from a file cannot take.
    pub fn overrides(&self) -> Vec<&'static str> {
        [
            (self.target.is_some(), "--target"),
            (self.formula.is_some(), "--formula"),
            (self.metric.is_some(), "--metric"),
            (self.mesher.is_some(), "--mesher"),
            (self.pixel_error.is_some(), "--pixel-error"),
            (self.silhouette_error.is_some(), "--silhouette-error"),
            (self.reflections.is_some(), "--reflections"),
            (self.per_view, "--per-view"),
            (self.camera.is_some(), "--camera"),
            (self.budget_mb.is_some(), "--budget-mb"),
        ]
        .into_iter()
        .filter_map(|(given, flag)| given.then_some(flag))
        .collect()
    }

    /// The planner these options ask for: the backend, reproducible timings, per-view levels.
    pub fn planner(&self) -> Result<Planner> {
        Ok(Planner::open(self.backend)?
            .reproducible(self.reproducible)
            .per_view(self.per_view)
            .budget_bytes(budget_bytes(self.budget_mb)?))
    }

    /// Applies the command-line overrides to a loaded scene.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(target) = self.target {
            scene.plan.target = target;
        }
        if let Some(formula) = self.formula {
            scene.plan.formula = formula;
        }
        if let Some(metric) = self.metric {
            scene.plan.subdivision.metric = metric;
        }
        if let Some(mesher) = self.mesher {
            scene.plan.subdivision.mesher = mesher;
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
        if let Some(f) = self.silhouette_error {
            scene.plan.subdivision.silhouette_error = silhouette_error(f)?;
        }
        if let Some(name) = &self.camera {
            scene.keep_view(name)?;
        }
        Ok(())
    }
}

/// `--silhouette-error`, refused outside (0, 1].
pub(super) fn silhouette_error(f: f32) -> Result<f32> {
    if !(f > 0.0 && f <= 1.0) {
        anyhow::bail!("--silhouette-error must be in (0, 1], got {f}");
    }
    Ok(f)
}

/// `--budget-mb` in bytes, refused unless positive and finite.
pub(super) fn budget_bytes(mb: Option<f64>) -> Result<Option<u64>> {
    mb.map(|mb| {
        if !(mb.is_finite() && mb > 0.0) {
            anyhow::bail!("--budget-mb must be a positive number of MB, got {mb}");
        }
        Ok((mb * 1e6).round() as u64)
    })
    .transpose()
}

/// Loads the scene at `path` and plans it: the library form of `lodplan plan`.
pub fn plan_scene(path: &Path, options: &PlanOptions) -> Result<Plan> {
    let mut scene = load_scene(path)?;
    options.apply(&mut scene)?;
    options.planner()?.plan(&scene)
}

/// How `lodplan plan` cuts the bake into shards.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ShardOptions {
    /// Cut the bake into this many shards balanced by predicted bytes, written into the plan
    /// with its hash, for `lodplan bake --plan P --shard K/N` and `lodplan merge`.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub shards: Option<u32>,
    /// How the shards' bake is tiled, and its uniform reference.
    #[command(flatten)]
    pub layout: super::layout::LayoutOptions,
}

pub(super) fn run_plan(
    scene_path: &Path,
    output: Option<&Path>,
    options: &PlanOptions,
    sharding: &ShardOptions,
) -> Result<()> {
    let mut scene = load_scene(scene_path)?;
    options.apply(&mut scene)?;
    let mut plan = options.planner()?.plan(&scene)?;
    if let Some(count) = sharding.shards {
        let table = split_into_shards(&scene, &plan, sharding.layout.layout(), count);
        plan.shards = Some(table);
    }
    print_plan(&plan);
    if let Some(table) = &plan.shards {
        for (k, shard) in table.shards.iter().enumerate() {
            println!(
                "shard {}/{}: {} items, {:.3} MB predicted",
                k + 1,
                table.shards.len(),
                shard.items.len(),
                megabytes(shard.predicted_bytes)
            );
        }
    }
    if let Some(path) = output {
        super::write_json(path, &plan)?;
        println!("plan written to {}", path.display());
    }
    Ok(())
}

/// How a source reads in the table: "direct", "in a mirror", ...
fn source_name(source: Source) -> &'static str {
    match source {
        Source::Direct => "direct",
        Source::Transparent => "through glass",
        Source::Reflection => "in a mirror",
        Source::Shadow => "that casts a shadow",
        Source::Silhouette => "on its outline",
        Source::Hidden => "hidden behind nearer ground",
        Source::Unseen => "unseen",
    }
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
    println!(
        "reflections: {}, {} rays traced ({:.1} ms with glass sorting, of which {:.1} ms BVH build); guard band {} per side",
        p.reflections
            .policy
            .to_possible_value()
            .map_or(String::new(), |v| v.get_name().to_string()),
        p.tracing.rays,
        p.stages.trace_ms,
        p.tracing.bvh_ms,
        p.guard_band
    );
    let name_width = plan
        .textures
        .iter()
        .map(|t| t.name.len())
        .max()
        .unwrap_or(7)
        .max(7);
    println!(
        "{:<name_width$}  {:<10}  {:>11}  {:>11}  {:>9}  {:>9}  {:<11}  status",
        "texture", "usage", "source", "planned", "MB before", "MB after", "seen"
    );
    for t in &plan.textures {
        let status = match (t.status, t.limited_by) {
            (Visibility::Unseen, _) => "unseen".to_string(),
            (Visibility::Seen, None) => "seen".to_string(),
            (Visibility::Seen, Some(limit)) => format!("seen, limited by {limit:?}"),
        };
        println!(
            "{:<name_width$}  {:<10}  {:>11}  {:>11}  {:>9.3}  {:>9.3}  {:<11}  {status}",
            t.name,
            format!("{:?}", t.usage).to_lowercase(),
            format!("{}x{}", t.reference[0], t.reference[1]),
            format!("{}x{}", t.width, t.height),
            megabytes(t.reference_bytes),
            megabytes(t.bytes),
            source_name(t.source),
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
        match o.source {
            Source::Unseen => println!("object {:?} is not visible from any camera", o.name),
            Source::Direct => {}
            Source::Shadow | Source::Silhouette | Source::Hidden => println!(
                "object {:?}: its finest detail is for ground {}",
                o.name,
                source_name(o.source)
            ),
            other => println!("object {:?} is seen {}", o.name, source_name(other)),
        }
        if let Some(cap) = o.at_cap {
            let what = match cap {
                ObjectCap::MaxSize => "a texture at max_size",
                ObjectCap::MaxLevel => "a region at max_level",
            };
            println!("object {:?} reaches the cap ({what}): the camera comes closer than its detail can follow", o.name);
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
        let sides = levels(|r| r.leaves.size().into_iter().max().unwrap_or(1));
        let leaves = o.leaves.unwrap_or([1, 1]);
        println!(
            "terrain {:?}: {} regions ({}..{} of {}x{} leaves wide), levels {lo}..{hi} ({:?} metric; edge {elo}..{ehi}, error {rlo}..{rhi}), {unseen} unseen, {capped} capped; meshed by {:?}",
            o.name,
            o.regions.len(),
            sides.0,
            sides.1,
            leaves[0],
            leaves[1],
            plan.prepass.subdivision.metric,
            plan.prepass.subdivision.mesher
        );
    }
    if let Some(b) = &plan.budget {
        let regions = b.given_up.iter().filter(|g| g.item.contains('#')).count();
        println!(
            "budget {:.3} MB: needs {:.3} MB, planned {:.3} MB (smallest possible {:.3} MB; textures without mip chains, terrain as baked); {} textures and {regions} regions made coarser, predicted {:.4} levels short per pixel",
            megabytes(b.budget_bytes),
            megabytes(b.need_bytes),
            megabytes(b.planned_bytes),
            megabytes(b.minimum_bytes),
            b.given_up.len() - regions,
            b.predicted_error
        );
    }
    for view in plan.views.iter().flatten() {
        let sizes: Vec<String> = view
            .textures
            .iter()
            .map(|[w, h]| format!("{w}x{h}"))
            .collect();
        let levels: Vec<String> = (view.objects.iter())
            .filter(|o| !o.levels.is_empty())
            .map(|o| {
                let (lo, hi) = (o.levels.iter().min(), o.levels.iter().max());
                format!("{}..{}", lo.unwrap_or(&0), hi.unwrap_or(&0))
            })
            .collect();
        let levels = if levels.is_empty() {
            String::new()
        } else {
            format!("; terrain levels {}", levels.join(", "))
        };
        println!(
            "view {:?}: textures {}{levels}",
            view.camera,
            sizes.join(", ")
        );
    }
}
