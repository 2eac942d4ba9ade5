//! `lodplan bake` and `lodplan merge`: plan (or read a plan), then write the planned terrain
//! meshes (and their uniform reference) and textures; one shard of a sharded plan; the merge.

use super::layout::LayoutOptions;
use super::plan::PlanOptions;
use super::{megabytes, write_json};
use crate::atomic_file::StagedDir;
use crate::bake::{bake, bake_shard, merge_shards, shard_dir_name, BakeSettings, Manifest};
use crate::lod::Plan;
use crate::scene::{load_scene, Geometry, Scene, TerrainMesher};
use crate::terrain::{rtin_steps_per_texel, MAX_RTIN_GRID};
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// Options of `lodplan bake`.
#[derive(Debug, Clone, clap::Args)]
pub struct BakeOptions {
    /// Output directory (meshes, manifest.json, plan.json); with `--shard`, the bake directory
    /// the shards share (this one goes into its `shard-K-of-N/`).
    #[arg(long)]
    pub out: PathBuf,
    /// Bake this plan file (from `lodplan plan -o`) instead of planning the scene.
    #[arg(long = "plan", value_name = "PLAN")]
    pub plan_file: Option<PathBuf>,
    /// Bake only shard K of N of the plan file's shard table (`lodplan plan --shards N`), then
    /// `lodplan merge` the bake directory.
    #[arg(long, value_parser = parse_shard, requires = "plan_file")]
    pub shard: Option<[u32; 2]>,
    /// Tiling and the uniform reference (default with a sharded `--plan`: its shards').
    #[command(flatten)]
    pub layout: LayoutOptions,
    /// Replace an existing output directory.
    #[arg(long)]
    pub force: bool,
    /// Print one row per texture.
    #[arg(long)]
    pub verbose: bool,
    /// Refuse a terrain tile whose estimated geometry, or an image texture whose decode and
    /// resize, would exceed this many GB (10^9 bytes; each texture on its own).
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

/// `K/N` with 1 <= K <= N.
fn parse_shard(text: &str) -> Result<[u32; 2], String> {
    let parsed = text
        .split_once('/')
        .and_then(|(k, n)| Some([k.trim().parse().ok()?, n.trim().parse().ok()?]));
    match parsed {
        Some([k, n]) if (1..=n).contains(&k) => Ok([k, n]),
        _ => Err(format!(
            "expected K/N with 1 <= K <= N (e.g. 3/8), got {text:?}"
        )),
    }
}

/// The scene as `lodplan bake` plans it (its overrides applied) and its plan: `--plan`'s file,
/// or the scene planned. The first step of [`bake_planned`], the library form of `lodplan bake`.
pub fn plan_for_bake(scene_path: &Path, options: &BakeOptions) -> Result<(Scene, Plan)> {
    let mut scene = load_scene(scene_path)?;
    let plan = match &options.plan_file {
        Some(path) => {
            if let Some(flag) = options.plan.overrides().first() {
                bail!("--plan bakes that plan as it is; {flag} does not apply to it");
            }
            Plan::load(path, &scene)?
        }
        None => {
            options.plan.apply(&mut scene)?;
            options.plan.planner()?.plan(&scene)?
        }
    };
    warn_coarse_rtin_grids(&scene, &plan);
    Ok((scene, plan))
}

/// The bake settings `options` ask for: a sharded plan bakes, whole or as shards, in the layout
/// its shards were cut for.
fn settings(options: &BakeOptions, plan: &Plan) -> BakeSettings {
    let layout = match &plan.shards {
        Some(table) if !options.layout.given() => table.layout,
        _ => options.layout.layout(),
    };
    BakeSettings {
        layout,
        max_memory_gb: options.max_memory_gb,
        reproducible: options.plan.reproducible,
        texture_format: options.texture_format,
    }
}

/// Bakes `plan` whole into `options.out`: filled under a staging name and renamed into place
/// with `plan.json` and `manifest.json`, so that a failure leaves nothing. `on_texel_row` is
/// called per synthesized texel row (of [`Plan::procedural_texel_rows`]); `cancelled` is asked
/// before the output is published, and a `true` discards it with an error.
pub fn bake_planned(
    scene: &Scene,
    plan: &Plan,
    options: &BakeOptions,
    on_texel_row: &(dyn Fn() + Sync),
    cancelled: &dyn Fn() -> bool,
) -> Result<Manifest> {
    let out = StagedDir::new(&options.out, options.force)?;
    let manifest = bake(
        scene,
        plan,
        out.path(),
        &settings(options, plan),
        on_texel_row,
    )?;
    write_json(&out.path().join("plan.json"), plan)?;
    write_json(&out.path().join("manifest.json"), &manifest)?;
    if cancelled() {
        bail!("interrupted: nothing written to {}", options.out.display());
    }
    out.publish()?;
    Ok(manifest)
}

pub(super) fn run_bake(scene_path: &Path, options: &BakeOptions) -> Result<()> {
    let (scene, plan) = plan_for_bake(scene_path, options)?;
    let bar = indicatif::ProgressBar::new(plan.procedural_texel_rows(options.shard))
        .with_message("synthesizing textures");
    if let Some(shard) = options.shard {
        if options.layout.given() {
            bail!("--shard bakes with the layout its plan's shard table names; drop --tile-leaves, --uniform and --no-uniform");
        }
        let settings = settings(options, &plan);
        let fragment = bake_shard(&scene, &plan, shard, &options.out, &settings, &|| {
            bar.inc(1)
        })?;
        bar.finish_and_clear();
        if fragment.peak_rss_bytes > 0 {
            println!(
                "peak memory (resident): {:.1} MB",
                megabytes(fragment.peak_rss_bytes)
            );
        }
        println!(
            "shard {}/{}: {} items baked into {}",
            shard[0],
            shard[1],
            fragment.items.len(),
            options
                .out
                .join(shard_dir_name(shard[0], shard[1]))
                .display()
        );
        return Ok(());
    }
    let manifest = bake_planned(&scene, &plan, options, &|| bar.inc(1), &|| false)?;
    bar.finish_and_clear();
    print_bake(&manifest, options.verbose);
    println!("baked into {}", options.out.display());
    Ok(())
}

pub(super) fn run_merge(dir: &Path) -> Result<()> {
    let (manifest, _) = merge_shards(dir)?;
    print_bake(&manifest, false);
    println!("merged into {}", dir.display());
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
    let gltf_bytes = manifest.gltf_texture_bytes();
    println!(
        "texture memory: reference {:.3} MB, planned {:.3} MB ({:.2}x){}",
        megabytes(totals.reference_texture_bytes),
        megabytes(totals.texture_bytes),
        totals.reference_texture_bytes as f64 / totals.texture_bytes.max(1) as f64,
        if gltf_bytes == totals.texture_bytes {
            String::new()
        } else {
            format!(
                "; the glTF's {:.3} MB (its terrains' maps in their meshes' frames)",
                megabytes(gltf_bytes)
            )
        }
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
        let tiles = match o.tiles.len() {
            1 => String::new(),
            n => format!(" in {n} tiles"),
        };
        println!(
            "terrain {:?}: {} regions at levels {min}..{max}{tiles}: {} triangles, {:.3} MB{uniform}",
            o.name,
            o.regions.len(),
            o.triangles,
            megabytes(o.bytes),
        );
    }
}

/// Says which terrains the RTIN cannot follow to two grid steps per height-map texel (their maps
/// are wider than [`MAX_RTIN_GRID`] / 2 texels): the mesh then misses detail between grid points
/// that region levels would keep (measured on the demo: two steps per texel already lose a third
/// of the RTIN's gain over uniform subdivision).
fn warn_coarse_rtin_grids(scene: &Scene, plan: &Plan) {
    if plan.prepass.subdivision.mesher != TerrainMesher::Rtin {
        return;
    }
    for object in &scene.objects {
        let Geometry::Terrain(terrain) = &object.geometry else {
            continue;
        };
        let steps = rtin_steps_per_texel(terrain);
        if steps < 2.0 {
            eprintln!(
                "terrain {:?}: its {}x{} height map gets {steps:.2} RTIN grid steps per texel (the grid stops at {MAX_RTIN_GRID}), so the mesh misses detail between grid points; --mesher tin (the default) meshes it at one step per texel at least, in blocks",
                object.name, terrain.heightmap.width, terrain.heightmap.height
            );
        }
    }
}
