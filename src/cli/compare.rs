//! `lodplan compare` and `lodplan demo`: the cost-against-error sweep, written as JSON, a
//! Markdown table, charts and images.

use super::{megabytes, write_json};
use crate::atomic_file::StagedDir;
use crate::eval::chart::{Chart, Scale, Series};
use crate::eval::compare::{
    compare, CompareSettings, Comparison, Peer, Point, SeriesKind, MAX_REFERENCE_TRIANGLES,
};
use crate::eval::Referee;
use crate::lod::Planner;
use crate::prepass::BackendChoice;
use crate::scene::{load_scene, Resolution, Scene};
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `lodplan compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareOptions {
    /// Output directory (compare.json, compare.md, charts, images).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Highest uniform level, the reference's in Cycles (default: one above the largest planned level).
    #[arg(long)]
    pub levels: Option<u32>,
    /// The plan's targets, each run with both level metrics.
    #[arg(long, value_delimiter = ',', default_values_t = [4.0, 2.0, 1.0, 0.5])]
    pub pixel_errors: Vec<f32>,
    /// Render (and plan for) this size, WIDTHxHEIGHT, instead of the scene's.
    #[arg(long, value_parser = parse_resolution)]
    pub render: Option<Resolution>,
    /// Side of the reference (and unplanned) procedural textures; overrides
    /// `plan.procedural_reference_size`.
    #[arg(long)]
    pub reference_size: Option<u32>,
    /// How the plans' terrain meshes are made; overrides `plan.subdivision.mesher` (`regions`
    /// measures region levels against the same uniform curve).
    #[arg(long, value_enum)]
    pub mesher: Option<crate::scene::TerrainMesher>,
    /// The fraction of the pixel error the plans hold a terrain's outline to; overrides
    /// `plan.subdivision.silhouette_error`.
    #[arg(long)]
    pub silhouette_error: Option<f32>,
    /// Surface samples per mesh for the Hausdorff distance.
    #[arg(long, default_value_t = 200_000)]
    pub hausdorff_samples: usize,
    /// The most triangles a uniform level may have; the default reference level comes down to
    /// fit (the report says so), an explicit --levels above it is refused.
    #[arg(long, default_value_t = MAX_REFERENCE_TRIANGLES)]
    pub max_reference_triangles: u64,
    /// The prepass backend.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Plan, render and measure for this view only (a camera's name).
    #[arg(long)]
    pub camera: Option<String>,
    /// Budgets (MB) for the `budget` series: per budget the `--budget-mb` plan and two
    /// baselines at the same memory (a global bias on the unconstrained plan; reference
    /// textures under a global mip bias with uniform subdivision).
    #[arg(long, value_delimiter = ',')]
    pub budgets: Vec<f64>,
    /// The plan written as plan.json fits this budget, which the `budget` series also measures.
    #[arg(long)]
    pub budget_mb: Option<f64>,
    /// The renderer family the plans are for; overrides the scene's `plan.target`.
    #[arg(long, value_enum)]
    pub target: Option<crate::scene::RenderTarget>,
    /// Peer series besides uniform subdivision: `tin`, every terrain one greedy TIN
    /// (Garland-Heckbert insertion) at several vertical tolerances, reference-size textures;
    /// `cycles-adaptive` (with `--referee cycles`), Cycles' own adaptive subdivision of the
    /// terrain, displaced by its height map at render time, at `--dicing-rates`.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub peers: Vec<Peer>,
    /// The `tin` peer's vertical tolerances, world units (default: from the coarsest tolerance
    /// any plan's region asks to half the finest, powers of two apart, at most 16).
    #[arg(long, value_delimiter = ',')]
    pub tin_tolerances: Vec<f64>,
    /// The `cycles-adaptive` peer's dicing rates (pixels per diced edge).
    #[arg(long, value_delimiter = ',', default_values_t = [4.0, 2.0, 1.0, 0.5])]
    pub dicing_rates: Vec<f64>,
    /// The renderer that judges every point, and its rays.
    #[command(flatten)]
    pub referee: super::referee::RefereeOptions,
    /// What the reports call the scene instead of its path (the demo's files live in a
    /// temporary folder).
    #[arg(skip)]
    pub scene_name: Option<String>,
}

/// Parses `WIDTHxHEIGHT` (both positive).
pub fn parse_resolution(s: &str) -> Result<Resolution, String> {
    let parsed = s
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)));
    match parsed {
        Some((width, height)) if width > 0 && height > 0 => Ok(Resolution { width, height }),
        _ => Err(format!("expected WIDTHxHEIGHT, like 640x360, got {s:?}")),
    }
}

/// Loads the scene with the size overrides applied.
fn load(scene_path: &Path, options: &CompareOptions) -> Result<Scene> {
    let mut scene = load_scene(scene_path)?;
    if let Some(name) = &options.camera {
        scene.keep_view(name)?;
    }
    if let Some(render) = options.render {
        scene.render = render;
    }
    if let Some(size) = options.reference_size {
        if size == 0 {
            bail!("--reference-size must be positive");
        }
        scene.plan.procedural_reference_size = size;
    }
    if let Some(mesher) = options.mesher {
        scene.plan.subdivision.mesher = mesher;
    }
    if let Some(target) = options.target {
        scene.plan.target = target;
    }
    if let Some(f) = options.silhouette_error {
        scene.plan.subdivision.silhouette_error = super::plan::silhouette_error(f)?;
    }
    if let Some(name) = &options.scene_name {
        scene.path = PathBuf::from(name);
    }
    Ok(scene)
}

/// Runs `lodplan compare` on the scene at `scene_path`: the output folder complete (staged and
/// renamed into place) and the report printed; the library form of the command. Its options
/// are the command's, most simply parsed from its command line:
///
/// ```
/// use clap::Parser;
/// use lodplan::cli::{compare_scene, Cli, Command};
///
/// let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/terrain_fixtures/demo/scene.json");
/// let out = tempfile::tempdir()?.keep().join("cmp");
/// let args = ["lodplan", "compare", demo, "--out", out.to_str().unwrap(), "--backend", "cpu",
///     "--render", "80x45", "--reference-size", "32", "--levels", "1", "--pixel-errors", "16",
///     "--hausdorff-samples", "500"];
/// let Command::Compare { scene, options } = Cli::try_parse_from(args)?.command else {
///     unreachable!()
/// };
/// let comparison = compare_scene(&scene, &options)?;
/// assert_eq!(comparison.reference.level, 1);
/// assert!(out.join("compare.json").is_file());
/// # std::fs::remove_dir_all(out.parent().unwrap())?;
/// # anyhow::Ok(())
/// ```
pub fn compare_scene(scene_path: &Path, options: &CompareOptions) -> Result<Comparison> {
    if let Some(t) = (options.tin_tolerances.iter()).find(|t| !(t.is_finite() && **t > 0.0)) {
        bail!("--tin-tolerances must be positive, got {t}");
    }
    if let Some(r) = (options.dicing_rates.iter()).find(|r| !(r.is_finite() && **r > 0.0)) {
        bail!("--dicing-rates must be positive, got {r}");
    }
    let out = StagedDir::new(&options.out, options.force)?;
    let scene = load(scene_path, options)?;
    let planner = Planner::open(options.backend)?;
    if let Some(reason) = planner.fallback_reason() {
        eprintln!("prepass on the CPU: {reason}");
    }
    let planner = planner.budget_bytes(super::plan::budget_bytes(options.budget_mb)?);
    // The plan at the scene's own settings, as `lodplan plan` would write it.
    let plan = planner.plan(&scene)?;
    write_json(&out.path().join("plan.json"), &plan)?;
    let images = out.path().join("images");
    std::fs::create_dir_all(&images)
        .with_context(|| format!("cannot create {}", images.display()))?;
    let settings = CompareSettings {
        levels: options.levels,
        pixel_errors: options.pixel_errors.clone(),
        hausdorff_samples: options.hausdorff_samples,
        max_reference_triangles: options.max_reference_triangles,
        budgets_mb: budgets(options),
        referee: options.referee.referee(&scene),
        supersample: options.referee.supersample,
        cycles_samples: options.referee.samples,
        cycles_seeds: options.referee.seeds,
        cycles_true_normals: options.referee.true_normals,
        peers: options.peers.clone(),
        tin_tolerances: options.tin_tolerances.clone(),
        dicing_rates: options.dicing_rates.clone(),
    };
    let work = out.path().join("work");
    let progress = indicatif::ProgressBar::new(0).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} points  {msg}")
            .expect("a valid template"),
    );
    let mut save = |stem: &str, image: &image::RgbImage| -> Result<()> {
        let path = images.join(format!("{stem}.png"));
        image
            .save(&path)
            .with_context(|| format!("cannot write {}", path.display()))
    };
    let comparison = compare(
        &scene,
        planner.backend(),
        &settings,
        &work,
        &mut save,
        &progress,
    )?;
    progress.finish_and_clear();
    std::fs::remove_dir_all(&work).with_context(|| format!("cannot remove {}", work.display()))?;
    write_json(&out.path().join("compare.json"), &comparison)?;
    let report = markdown(&comparison);
    std::fs::write(out.path().join("compare.md"), &report).context("cannot write compare.md")?;
    write_charts(&comparison, out.path())?;
    let page = super::report_html::report_html(&comparison, out.path())?;
    std::fs::write(out.path().join("report.html"), page).context("cannot write report.html")?;
    out.publish()?;
    print!("{report}");
    println!("report: {}", options.out.join("compare.md").display());
    Ok(comparison)
}

/// `--budgets` with `--budget-mb` among them, ascending, each once.
fn budgets(options: &CompareOptions) -> Vec<f64> {
    let mut all: Vec<f64> = options
        .budgets
        .iter()
        .chain(&options.budget_mb)
        .copied()
        .collect();
    all.sort_by(f64::total_cmp);
    all.dedup();
    all
}

/// Default sizes of `lodplan demo`: small enough for a few minutes on two cores.
const DEMO_RENDER: Resolution = Resolution {
    width: 640,
    height: 360,
};
const DEMO_REFERENCE_SIZE: u32 = 1024;
/// Coarser than `compare`'s default: the demo DEM (120x91 texels) is far coarser than the
/// screen, so its plans are sub-texel near the camera; 16 and 8 px show the cheap end of the
/// curve, and stopping at 1 px keeps the reference (one level above the finest plan) within a
/// few million triangles.
const DEMO_PIXEL_ERRORS: [f32; 5] = [16.0, 8.0, 4.0, 2.0, 1.0];

pub(super) fn run_demo(out: PathBuf, full: bool, backend: BackendChoice) -> Result<()> {
    let options = CompareOptions {
        out,
        force: true,
        levels: None,
        pixel_errors: DEMO_PIXEL_ERRORS.to_vec(),
        render: (!full).then_some(DEMO_RENDER),
        reference_size: (!full).then_some(DEMO_REFERENCE_SIZE),
        mesher: None,
        silhouette_error: None,
        hausdorff_samples: 200_000,
        scene_name: Some("terrain_fixtures/demo/scene.json (bundled)".to_string()),
        max_reference_triangles: MAX_REFERENCE_TRIANGLES,
        backend,
        camera: None,
        budgets: Vec::new(),
        budget_mb: None,
        target: None,
        peers: vec![Peer::Tin],
        tin_tolerances: Vec::new(),
        dicing_rates: Vec::new(),
        referee: super::referee::RefereeOptions {
            referee: None,
            supersample: None,
            samples: crate::eval::cycles::CYCLES_SAMPLES,
            seeds: 1,
            true_normals: false,
        },
    };
    let demo = super::demo::DemoScene::write()?;
    let c = compare_scene(&demo.scene_path(), &options)?;
    // Uniform points carry every texture at its reference size.
    let uniform = (c.points.iter()).find(|p| p.series == SeriesKind::Uniform);
    let planned = c
        .points
        .iter()
        .find(|p| p.series == SeriesKind::PlannedError && p.pixel_error == Some(1.0));
    if let (Some(u), Some(p)) = (uniform, planned) {
        println!(
            "summary: textures {:.2} MB -> {:.2} MB ({:.1}x); the plan at 1 px: {} terrain triangles, MSE {:.3}, FLIP {:.4} against the reference ({})",
            megabytes(u.texture_bytes),
            megabytes(p.texture_bytes),
            u.texture_bytes as f64 / p.texture_bytes.max(1) as f64,
            p.triangles,
            p.mse,
            p.flip,
            c.reference.terrain()
        );
        if let Some(e) = c.equal_error.iter().find(|e| e.planned == p.label) {
            let ratio = |r: Option<f64>| r.map_or_else(|| "-".to_string(), |r| format!("{r:.2}x"));
            println!(
                "geometry at equal error, textures held equal (plan at 1 px against uniform): {} interpolated, {} at the next level ({}); against the greedy TIN: {}",
                ratio(e.interpolated_geometry_ratio),
                ratio(e.next_level_geometry_ratio),
                e.next_level.as_deref().unwrap_or("none below the reference"),
                ratio(e.tin_geometry_ratio)
            );
        }
    }
    if !full {
        println!(
            "(small sizes; `lodplan demo --full` runs the scene's 1920x1080 with 4096 references)"
        );
    }
    Ok(())
}

/// The report: what the reference is, the table of points, memory at equal error.
pub fn markdown(c: &Comparison) -> String {
    let mut s = String::new();
    let r = &c.reference;
    let textures: Vec<String> = r
        .textures
        .iter()
        .map(|t| format!("{} {}x{}", t.name, t.size[0], t.size[1]))
        .collect();
    let _ = writeln!(s, "# lodplan compare: {}\n", c.scene);
    let _ = writeln!(
        s,
        "Reference: {} with every texture at its reference size ({}), rendered at {}x{} by the {} referee ({} from camera {}.\n",
        r.terrain(),
        textures.join(", "),
        r.render[0],
        r.render[1],
        r.referee.name(),
        match (r.referee, r.supersample, r.samples, r.noise_floor_mse, r.seeds) {
            (Referee::MipFiltered, 1, ..) => "one ray per pixel through the mips, as every point)".to_string(),
            (Referee::MipFiltered, n, ..) => format!("{n}x{n} rays per pixel through the mips, as every point)"),
            (Referee::Supersampled, n, ..) => format!("{n}x{n} rays per pixel, level-0 lookups, as every point)"),
            (Referee::Cycles, _, samples, floor, seeds) => format!(
                "{} samples per pixel at {}, as every point; noise floor: MSE {} between seeds 0 and 1)",
                samples.unwrap_or_default(),
                seeds.map_or_else(|| "seed 0".to_string(), |n| format!("seeds 0 to {}", n - 1)),
                floor.map_or_else(|| "-".to_string(), |f| format!("{f:.3}"))
            ),
        },
        r.camera
    );
    if r.noise_floor_mse.is_some() {
        let _ = writeln!(
            s,
            "`noise corr.`: whether a point's error sits where Cycles' noise does (the \
             correlation, over 8 x 8 pixel blocks, of its squared error with the reference's \
             between seeds). Coarse meshes measured near 0.3; plans and TINs at the fine end \
             0.55-0.7: where it is high, check the equal-error ratios at more --samples or with --seeds 2.\n"
        );
    }
    if let Some(seeds) = r.seeds {
        let _ = writeln!(
            s,
            "MSE, at {seeds} seeds: the converged images' error, estimated as the mean over every \
             two seeds of the product of the point's errors against the reference at each (the \
             noise by which a point's samples and the reference's part ways differs from seed to \
             seed and cancels); `paired MSE`: the point and the reference at seed 0 alone, that \
             noise included.\n"
        );
    }
    if let Some(repeat) = &r.paired_repeat {
        let _ = writeln!(
            s,
            "Paired repeat: {} scores MSE {:.3} with it and the reference at seed 0 and {:.3} with both at seed 1 (how far a paired measurement moves with the seed).\n",
            repeat.point, repeat.mse[0], repeat.mse[1]
        );
    }
    if c.peak_rss_bytes > 0 {
        let _ = writeln!(
            s,
            "Peak resident memory of the sweep: {:.0} MB.\n",
            megabytes(c.peak_rss_bytes)
        );
    }
    match (r.wanted_level, r.cells_per_texel) {
        (Some(wanted), None) => {
            let _ = writeln!(
                s,
                "The plan asks for uniform level {wanted} as its reference, over the triangle \
                 limit (--max-reference-triangles): planned regions finer than level {} are \
                 measured against a reference coarser than they are.\n",
                r.level
            );
        }
        // The texel grid is the reference: only the uniform series stops short.
        (Some(wanted), Some(_)) => {
            let _ = writeln!(
                s,
                "Uniform subdivision stops at level {}, the last under the triangle limit \
                 (--max-reference-triangles); the plan's finest regions have the edges of level \
                 {wanted}.\n",
                r.level
            );
        }
        (None, _) => {}
    }
    let _ = writeln!(
        s,
        "| series | setting | triangles | geometry MB | texture MB | prepass ms | bake ms | render ms | MSE | PSNR dB | FLIP | Hausdorff | max height err | max screen px | Blender peak MB | noise corr. | paired MSE |"
    );
    let _ = writeln!(
        s,
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for p in &c.points {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} | {:.3} | {:.1} | {:.1} | {:.1} | {:.3} | {} | {:.4} | {:.4} | {:.4} | {:.2} | {} | {} | {} |",
            p.series.name(),
            p.setting(),
            p.triangles,
            megabytes(p.geometry_bytes),
            megabytes(p.texture_bytes),
            p.prepass_ms,
            p.bake_ms,
            p.render_ms,
            p.mse,
            p.psnr.map_or("inf".to_string(), |v| format!("{v:.2}")),
            p.flip,
            p.hausdorff,
            p.terrain.max_vertical,
            p.terrain.max_screen_px,
            p.peak_memory_mb
                .map_or_else(|| "-".to_string(), |m| format!("{m:.0}")),
            p.noise_correlation
                .map_or_else(|| "-".to_string(), |c| format!("{c:.2}")),
            p.paired_mse
                .map_or_else(|| "-".to_string(), |m| format!("{m:.3}"))
        );
    }
    let _ = writeln!(
        s,
        "\nAt equal error. Memory: the cheapest uniform level (below the reference) whose MSE is no \
         larger than the plan's, each with its own textures. Geometry, textures held equal (plan and \
         uniform both rendered with the reference textures, `geometry MSE`): uniform's geometry at the \
         plan's error, interpolated log-log between the two levels that bracket it, and at the next \
         level no worse; the greedy TIN's (series `tin`) at the plan's error, interpolated as \
         uniform's; Cycles' adaptive subdivision's Blender peak memory at the plan's MSE over the \
         plan's own (series `cycles-adaptive`). `-`: no uniform level below the reference is as \
         good, no two peer points bracket the plan's error (or no terrain, or no such series).\n"
    );
    let _ = writeln!(
        s,
        "| planned | geometry MSE | uniform at equal MSE | memory ratio | geometry ratio, interpolated | uniform at equal geometry MSE | geometry ratio, next level | TIN geometry ratio | Cycles adaptive peak memory ratio |"
    );
    let _ = writeln!(s, "|---|---:|---|---:|---:|---|---:|---:|---:|");
    let ratio = |r: Option<f64>| r.map_or_else(|| "-".to_string(), |r| format!("{r:.2}x"));
    let name = |n: &Option<String>| n.clone().unwrap_or_else(|| "-".to_string());
    for e in &c.equal_error {
        let geometry_mse = c
            .points
            .iter()
            .find(|p| p.label == e.planned)
            .map_or(f64::NAN, |p| p.geometry_mse);
        let _ = writeln!(
            s,
            "| {} | {:.3} | {} | {} | {} | {} | {} | {} | {} |",
            e.planned,
            geometry_mse,
            name(&e.uniform),
            ratio(e.memory_ratio),
            ratio(e.interpolated_geometry_ratio),
            name(&e.next_level),
            ratio(e.next_level_geometry_ratio),
            ratio(e.tin_geometry_ratio),
            ratio(e.cycles_adaptive_memory_ratio),
        );
    }
    budget_table(c, &mut s);
    s
}

/// Per budget, the budget plan beside its baselines at the same memory, and how well the
/// prediction ranks the plans.
fn budget_table(c: &Comparison, s: &mut String) {
    let mut budgets: Vec<f64> = c.points.iter().filter_map(|p| p.budget_mb).collect();
    budgets.sort_by(f64::total_cmp);
    budgets.dedup();
    if budgets.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "\nBudgets: per budget the `--budget-mb` plan, the unconstrained plan under one global bias \
         (`budget-mip-bias`), and reference textures under a global mip bias with uniform subdivision \
         (`budget-uniform`), each at most the budget (memory as built: terrain geometry plus textures \
         without mip chains).\n"
    );
    let _ = writeln!(
        s,
        "| budget MB | budget: MB, MSE, FLIP, predicted | mip bias: MB, MSE, FLIP | uniform: MB, MSE, FLIP |"
    );
    let _ = writeln!(s, "|---:|---|---|---|");
    for b in budgets {
        let cell = |kind: SeriesKind| {
            c.points
                .iter()
                .find(|p| p.series == kind && p.budget_mb == Some(b))
                .map_or("-".to_string(), |p| {
                    let predicted = p
                        .predicted_error
                        .map_or(String::new(), |e| format!(", {e:.4}"));
                    format!(
                        "{:.3}, {:.3}, {:.4}{predicted}",
                        megabytes(p.memory_bytes()),
                        p.mse,
                        p.flip
                    )
                })
        };
        let _ = writeln!(
            s,
            "| {b} | {} | {} | {} |",
            cell(SeriesKind::Budget),
            cell(SeriesKind::BudgetMipBias),
            cell(SeriesKind::BudgetUniform)
        );
    }
    if let Some(rho) = c.budget_rank_correlation {
        let _ = writeln!(
            s,
            "\nSpearman's rho of predicted error against measured MSE over the budget plans: {rho:.3}"
        );
    }
}

fn write_charts(c: &Comparison, dir: &Path) -> Result<()> {
    // Per series that has a point `shown`, its points as (error, cost).
    let series_by = |shown: fn(&Point) -> bool,
                     error: fn(&Point) -> f64,
                     cost: fn(&Point) -> f64|
     -> Vec<Series<'static>> {
        SeriesKind::ALL
            .into_iter()
            .filter(|&kind| c.points.iter().any(|p| p.series == kind && shown(p)))
            .map(|kind| Series {
                name: kind.name(),
                points: c
                    .points
                    .iter()
                    .filter(|p| p.series == kind)
                    .map(|p| (error(p), cost(p)))
                    .collect(),
            })
            .collect()
    };
    let series_of = |cost: fn(&Point) -> f64| series_by(|_| true, |p| p.mse, cost);
    Chart {
        title: "Memory against image error",
        x_label: "image error (MSE on 0-255, log; the reference, MSE 0, is off the axis)",
        y_label: "geometry + texture memory (MB, log)",
        series: series_of(|p| megabytes(p.memory_bytes())),
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        pareto: true,
    }
    .write(dir, "memory_vs_error")?;
    let geometry_series = series_by(
        |p| p.geometry_bytes > 0,
        |p| p.geometry_mse,
        |p| megabytes(p.geometry_bytes),
    );
    if !geometry_series.is_empty() {
        Chart {
            title: "Geometry against image error, textures held equal",
            x_label: "geometry MSE (reference textures; log; the reference is off the axis)",
            y_label: "terrain geometry (MB, log)",
            series: geometry_series,
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            pareto: true,
        }
        .write(dir, "geometry_vs_error")?;
    }
    let budget_series = series_by(
        |p| p.budget_mb.is_some(),
        |p| p.budget_mb.unwrap_or(0.0),
        |p| p.mse,
    );
    if !budget_series.is_empty() {
        Chart {
            title: "Image error against memory budget",
            x_label: "budget (MB, log)",
            y_label: "image error (MSE on 0-255, log)",
            series: budget_series,
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            pareto: false,
        }
        .write(dir, "error_vs_budget")?;
    }
    let blender_series = series_by(
        |p| p.peak_memory_mb.is_some(),
        |p| p.mse,
        |p| p.peak_memory_mb.unwrap_or(0.0),
    );
    if !blender_series.is_empty() {
        Chart {
            title: "Blender's peak memory against image error",
            x_label: "image error (MSE on 0-255, log; the reference, MSE 0, is off the axis)",
            y_label: "Blender peak memory while rendering (MB, log)",
            series: blender_series,
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            pareto: true,
        }
        .write(dir, "blender_memory_vs_error")?;
    }
    Chart {
        title: "Time against image error",
        x_label: "image error (MSE on 0-255, log; the reference, MSE 0, is off the axis)",
        y_label: "prepass + bake + render time (ms, log)",
        series: series_of(Point::total_ms),
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        pareto: true,
    }
    .write(dir, "time_vs_error")
}
