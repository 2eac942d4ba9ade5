//! `lodplan stability`: the stability sweeps (`eval::stability`) as JSON, charts and a summary.

use super::plan::PlanOptions;
use super::write_json;
use crate::atomic_file::StagedDir;
use crate::eval::stability::{plan_count, stability, write_charts, StabilitySettings};
use crate::scene::load_scene;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// Options of `lodplan stability`.
#[derive(Debug, Clone, clap::Args)]
pub struct StabilityOptions {
    /// Output directory (stability.json, charts).
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Raster long sides to sweep; the largest is the reference.
    #[arg(long, value_delimiter = ',', default_values_t = [64, 128, 256, 512, 1024, 2048])]
    pub raster_sizes: Vec<u32>,
    /// Frames of the animation sweep when the scene has no camera path.
    #[arg(long, default_value_t = 24)]
    pub frames: u32,
    /// The planning options it shares with `plan`.
    #[command(flatten)]
    pub plan: PlanOptions,
}

pub(super) fn run_stability(scene_path: &Path, options: &StabilityOptions) -> Result<()> {
    if options.raster_sizes.iter().any(|&s| s == 0 || s > 1 << 14) {
        anyhow::bail!("--raster-sizes must be between 1 and 16384");
    }
    let out = StagedDir::new(&options.out, options.force)?;
    let mut scene = load_scene(scene_path)?;
    options.plan.apply(&mut scene)?;
    let planner = options.plan.planner()?;
    if let Some(reason) = planner.fallback_reason() {
        eprintln!("prepass on the CPU: {reason}");
    }
    let settings = StabilitySettings {
        raster_sizes: options.raster_sizes.clone(),
        frames: options.frames,
        ..StabilitySettings::default()
    };
    let progress = indicatif::ProgressBar::new(plan_count(&scene, &settings)).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} plans  {msg}")
            .expect("a valid template"),
    );
    let step = |what: &str| {
        progress.set_message(what.to_string());
        progress.inc(1);
    };
    let report = stability(&scene, planner.backend(), &settings, &step)?;
    progress.finish_and_clear();
    write_json(&out.path().join("stability.json"), &report)?;
    write_charts(&report, out.path())?;
    out.publish()?;
    let p = &report.perturbation;
    println!(
        "perturbation ({} cases, moves of {:.4}, turns of {} deg): worst {} level(s), {:.3} powers of two",
        p.cases.len(),
        p.step,
        p.turn_deg,
        p.worst.levels,
        p.worst.octaves
    );
    let g = &report.grazing;
    println!(
        "grazing (0..{} deg): finite {}, monotone {} (largest width drop {:.1} %), within max_size {}",
        g.points.last().map_or(0.0, |p| p.angle_deg),
        g.all_finite,
        g.monotone,
        100.0 * g.largest_width_drop,
        g.within_max_size
    );
    for r in &report.raster.points {
        println!(
            "raster {:>4}x{:<4}: {:>8.1} ms, {} level(s), {:.3} powers of two from the largest",
            r.raster[0], r.raster[1], r.prepass_ms, r.distance.levels, r.distance.octaves
        );
    }
    match report.raster.smallest_stable {
        Some(s) => println!("smallest stable raster long side: {s}"),
        None => println!("no raster size is within one level and one power of two of the largest"),
    }
    let a = &report.animation;
    println!(
        "animation ({}, {} frames): {} region-level and {} texture-size changes between frames ({} across a power of two)",
        a.path,
        a.frames.len(),
        a.level_changes,
        a.texture_changes,
        a.texture_octave_changes
    );
    println!("report: {}", options.out.join("stability.json").display());
    Ok(())
}
