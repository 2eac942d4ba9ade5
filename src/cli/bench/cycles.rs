//! Blender Cycles' render time per sample count beside the error it buys: the bundled demo's
//! plan (supersampled target, 320 x 180, 256-texel procedural references) baked once and
//! rendered at 16, 64 and 256 samples, each with two seeds. The error a sample count buys is
//! its noise floor, the MSE between the two seeds (what `compare --referee cycles` reports as
//! `reference.noise_floor_mse`): a referee's differences below it are not measurements. Needs
//! Blender; not part of `bench all`.

use super::{median, progress};
use crate::eval::cycles::Cycles;
use crate::eval::mse;
use crate::lod::Planner;
use crate::prepass::BackendChoice;
use crate::scene::{load_scene, RenderTarget, Resolution};
use anyhow::Result;
use serde::Serialize;
use std::time::Instant;

/// The sample counts measured: each four times the last, so the noise floor should fall 4x.
const SAMPLES: [u32; 3] = [16, 64, 256];

#[derive(Debug, Serialize)]
pub(super) struct CyclesRow {
    samples: u32,
    /// Median wall time of one render (Blender's start and the glTF import included).
    median_ms: f64,
    /// MSE between the renders at seeds 0 and 1 (8-bit levels squared).
    noise_floor_mse: f64,
    /// This render time over the fewest samples'.
    of_fewest_time: f64,
    /// The fewest samples' noise floor over this one (how many times less noise it bought).
    noise_reduction: f64,
}

pub(super) fn run(runs: usize) -> Result<Vec<CyclesRow>> {
    let demo = crate::cli::demo::DemoScene::write()?;
    let mut scene = load_scene(&demo.scene_path())?;
    scene.render = Resolution {
        width: 320,
        height: 180,
    };
    scene.plan.procedural_reference_size = 256;
    scene.plan.target = RenderTarget::Supersampled;
    let plan = Planner::open(BackendChoice::Cpu)?
        .reproducible(true)
        .plan(&scene)?;
    let work = std::env::temp_dir().join(format!("lodplan-bench-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let bar = progress(SAMPLES.len() * 2 * runs + 1)?;
    bar.set_message("bake");
    // Bakes the plan into `work` (and renders it once, which warms Blender's caches).
    Cycles::find(SAMPLES[0], &work)?.render_plan(&scene, &plan, &work, 0, None)?;
    bar.inc(1);
    let gltf = work.join(crate::bake::GLTF_FILE);
    println!(
        "{:>8} {:>10} {:>16} {:>13} {:>16}",
        "samples", "median ms", "noise floor MSE", "of 16's time", "noise reduction"
    );
    let mut rows: Vec<CyclesRow> = Vec::new();
    for samples in SAMPLES {
        let cycles = Cycles::find(samples, &work)?;
        let (mut times, mut images) = (Vec::new(), [None, None]);
        for _ in 0..runs {
            for (seed, image) in images.iter_mut().enumerate() {
                bar.set_message(format!("{samples} samples, seed {seed}"));
                let start = Instant::now();
                *image = Some(cycles.render_gltf(&scene, &gltf, seed as u32, None)?.0);
                times.push(start.elapsed().as_secs_f64() * 1e3);
                bar.inc(1);
            }
        }
        let [Some(a), Some(b)] = &images else {
            unreachable!("at least one run renders both seeds")
        };
        let (median_ms, noise_floor_mse) = (median(times), mse(a, b));
        let fewest = rows.first();
        let row = CyclesRow {
            samples,
            median_ms,
            noise_floor_mse,
            of_fewest_time: fewest.map_or(1.0, |f| median_ms / f.median_ms),
            noise_reduction: fewest.map_or(1.0, |f| f.noise_floor_mse / noise_floor_mse),
        };
        println!(
            "{:>8} {:>10.0} {:>16.3} {:>12.2}x {:>15.2}x",
            row.samples,
            row.median_ms,
            row.noise_floor_mse,
            row.of_fewest_time,
            row.noise_reduction
        );
        rows.push(row);
    }
    bar.finish_and_clear();
    let _ = std::fs::remove_dir_all(&work);
    Ok(rows)
}
