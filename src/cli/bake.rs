//! `lodplan bake`: plan, then write the planned terrain meshes (and their uniform reference).

use super::plan::PlanOptions;
use super::{megabytes, write_json};
use crate::atomic_file::StagedDir;
use crate::bake::{bake, BakeSettings, Manifest, UniformReference};
use crate::scene::load_scene;
use anyhow::Result;
use std::path::Path;

/// Options of `lodplan bake`.
#[derive(Debug, Clone, clap::Args)]
pub struct BakeOptions {
    /// Output directory (meshes, manifest.json, plan.json).
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Level of the uniform reference bake (default: the largest planned level).
    #[arg(long)]
    pub uniform: Option<u32>,
    /// Write no uniform reference (it can be many times the plan's size).
    #[arg(long, conflicts_with = "uniform")]
    pub no_uniform: bool,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Print one row per texture.
    #[arg(long)]
    pub verbose: bool,
    /// Refuse bakes whose estimated geometry exceeds this many GB (10^9 bytes).
    #[arg(long, default_value_t = 8.0)]
    pub max_memory_gb: f64,
    /// Texture files: png, jpeg (colour, normal and packed maps; scalar data stays 16-bit PNG)
    /// or exr (scalar data maps as float; the rest PNG). Default: a resized image keeps its own
    /// format's family (JPEG stays JPEG), everything else is PNG.
    #[arg(long, value_enum)]
    pub texture_format: Option<crate::texture::TextureFormat>,
    /// The planning options it shares with `plan`.
    #[command(flatten)]
    pub plan: PlanOptions,
}

pub(super) fn run_bake(scene_path: &Path, options: &BakeOptions) -> Result<()> {
    let out = StagedDir::new(&options.out, options.force)?;
    let mut scene = load_scene(scene_path)?;
    options.plan.apply(&mut scene)?;
    let plan = options.plan.planner()?.plan(&scene)?;
    let bar = indicatif::ProgressBar::new(plan.procedural_texel_rows())
        .with_message("synthesizing textures");
    let settings = BakeSettings {
        uniform: match (options.no_uniform, options.uniform) {
            (true, _) => UniformReference::Skip,
            (false, Some(level)) => UniformReference::Level(level),
            (false, None) => UniformReference::Finest,
        },
        max_memory_gb: options.max_memory_gb,
        reproducible: options.plan.reproducible,
        texture_format: options.texture_format,
    };
    let manifest = bake(&scene, &plan, out.path(), &settings, &|| bar.inc(1))?;
    bar.finish_and_clear();
    write_json(&out.path().join("plan.json"), &plan)?;
    write_json(&out.path().join("manifest.json"), &manifest)?;
    print_bake(&manifest, options.verbose);
    out.publish()?;
    println!("baked into {}", options.out.display());
    Ok(())
}

fn print_bake(manifest: &Manifest, verbose: bool) {
    if verbose {
        println!(
            "{:<20} {:>11} {:>10} {:>10} {:>10} {:>12}",
            "texture", "size", "MB ref", "MB plan", "ms", "Mtexel/s"
        );
        for t in &manifest.textures {
            let texels = t.width as f64 * t.height as f64;
            println!(
                "{:<20} {:>11} {:>10.3} {:>10.3} {:>10.1} {:>12.2}",
                t.name,
                format!("{}x{}", t.width, t.height),
                megabytes(t.reference_bytes),
                megabytes(t.bytes),
                t.millis,
                texels / 1e6 / (t.millis / 1e3).max(1e-9)
            );
        }
    }
    let totals = &manifest.totals;
    if manifest.peak_rss_bytes > 0 {
        println!(
            "peak memory (resident): {:.1} MB",
            megabytes(manifest.peak_rss_bytes)
        );
    }
    println!(
        "texture memory: reference {:.3} MB, planned {:.3} MB ({:.2}x)",
        megabytes(totals.reference_texture_bytes),
        megabytes(totals.texture_bytes),
        totals.reference_texture_bytes as f64 / totals.texture_bytes.max(1) as f64
    );
    for o in &manifest.objects {
        let levels: Vec<u32> = o.regions.iter().map(|r| r.level).collect();
        let (min, max) = (
            levels.iter().min().unwrap_or(&0),
            levels.iter().max().unwrap_or(&0),
        );
        let uniform = o.uniform.as_ref().map_or(String::new(), |u| {
            format!(
                "; uniform level {}: {} triangles, {:.3} MB ({:.2}x)",
                u.level,
                u.triangles,
                megabytes(u.bytes),
                u.bytes as f64 / o.bytes.max(1) as f64
            )
        });
        println!(
            "terrain {:?}: {} regions at levels {min}..{max}: {} triangles, {:.3} MB{uniform}",
            o.name,
            o.regions.len(),
            o.triangles,
            megabytes(o.bytes),
        );
    }
}
