//! A terrain bake whole and in tiles: wall time and peak resident memory, on the demo scene at
//! its 1920 x 1080 with a uniform reference one level under its finest (about 4.5 M triangles,
//! the largest mesh of the bake). A tiled bake holds one tile at a time, so its peak should
//! follow the tile; the untiled bake is the peer. Each bake runs as its own `lodplan bake
//! --plan` process, whose manifest reports its peak: in one process the allocator keeps what an
//! earlier bake freed, and the next bake's peak would hide under it.

use super::median;
use crate::bake::Manifest;
use crate::lod::Planner;
use crate::prepass::BackendChoice;
use crate::scene::load_scene;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub(super) struct TilesRow {
    /// Tile side in leaves (`None`: one tile per terrain).
    tile_leaves: Option<u32>,
    /// Tiles of the planned and uniform meshes.
    tiles: usize,
    /// Triangles written (planned and uniform).
    triangles: usize,
    median_ms: f64,
    /// Median peak resident memory of the bake process, MB.
    peak_mb: f64,
    /// This peak over the untiled bake's.
    of_untiled_peak: f64,
}

pub(super) fn run(runs: usize) -> Result<Vec<TilesRow>> {
    let demo = crate::cli::demo::DemoScene::write()?;
    let scene = load_scene(&demo.scene_path())?;
    let plan = Planner::open(BackendChoice::Cpu)?
        .reproducible(true)
        .plan(&scene)?;
    let finest = plan.objects[0].finest_uniform_level(scene.plan.subdivision.scheme);
    let work = std::env::temp_dir().join(format!("lodplan-bench-tiles-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let plan_path = work.join("plan.json");
    super::super::write_json(&plan_path, &plan)?;
    let exe = std::env::current_exe().context("cannot find the lodplan binary")?;
    let uniform = finest.saturating_sub(1).to_string();
    let mut rows: Vec<TilesRow> = Vec::new();
    println!(
        "{:>11} {:>6} {:>11} {:>10} {:>9} {:>11}",
        "tile leaves", "tiles", "triangles", "median ms", "peak MB", "of untiled"
    );
    for tile_leaves in [None, Some(16), Some(8), Some(4)] {
        let (mut times, mut peaks, mut last) = (Vec::new(), Vec::new(), None);
        for _ in 0..runs {
            let out = work.join("bake");
            let mut command = std::process::Command::new(&exe);
            command
                .arg("bake")
                .arg(demo.scene_path())
                .arg("--plan")
                .arg(&plan_path);
            command
                .arg("--out")
                .arg(&out)
                .args(["--force", "--uniform", &uniform]);
            if let Some(t) = tile_leaves {
                command.args(["--tile-leaves", &t.to_string()]);
            }
            let start = Instant::now();
            let done = command.output()?;
            times.push(start.elapsed().as_secs_f64() * 1e3);
            if !done.status.success() {
                bail!("the bake failed: {}", String::from_utf8_lossy(&done.stderr));
            }
            let manifest = Manifest::load(&out)?;
            peaks.push(manifest.peak_rss_bytes as f64 / 1e6);
            std::fs::remove_dir_all(&out)?;
            last = Some(manifest);
        }
        let manifest: Manifest = last.expect("runs >= 1");
        let object = &manifest.objects[0];
        let uniform = object.uniform.as_ref().expect("a uniform reference");
        let peak_mb = median(peaks);
        let row = TilesRow {
            tile_leaves,
            tiles: object.tiles.len() + uniform.tiles.len(),
            triangles: object.triangles + uniform.triangles,
            median_ms: median(times),
            peak_mb,
            of_untiled_peak: peak_mb / rows.first().map_or(peak_mb, |r| r.peak_mb),
        };
        println!(
            "{:>11} {:>6} {:>11} {:>10.0} {:>9.1} {:>11.2}",
            tile_leaves.map_or("whole".into(), |t| t.to_string()),
            row.tiles,
            row.triangles,
            row.median_ms,
            row.peak_mb,
            row.of_untiled_peak,
        );
        rows.push(row);
    }
    std::fs::remove_dir_all(&work)?;
    Ok(rows)
}
