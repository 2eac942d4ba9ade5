//! Terrain bake throughput on one core, on the demo's real DEM: the flat-domain mesh generated
//! as a lattice against the same mesh made by sqrt(3)'s topological steps and against
//! OpenSubdiv's Loop at the level with the nearest triangle count (all three welded and stitched
//! the same way), then the displacement that makes it the baked terrain. Two partitions: the
//! whole terrain as one region (the flat-domain region of the issue) and the leaf grid (what a
//! uniform reference bakes: many regions, so stitching has borders to weld).

use super::bandwidth::{percent, Bandwidth};
use super::{median, progress};
use crate::scene::Geometry;
use crate::subdiv::Scheme;
use crate::terrain::{build_flat, displace, LeafRect, Partition, Refinement, Terrain};
use anyhow::{Context, Result};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub(super) struct TerrainRow {
    partition: &'static str,
    regions: usize,
    level: u32,
    output_triangles: usize,
    lattice_ms: f64,
    /// Output triangles of the lattice per second.
    triangles_per_second: f64,
    /// The lattice's output bytes (f32 (u, v) per vertex, u32 triangle and region) per second
    /// over the one-thread copy speed.
    of_copy_bandwidth: Option<f64>,
    /// sqrt(3)'s topological steps for the same mesh.
    steps_ms: f64,
    /// Steps time over lattice time.
    lattice_speedup: f64,
    /// OpenSubdiv Loop at the level whose output is nearest (absent when not built).
    loop_level: Option<u32>,
    loop_triangles: Option<usize>,
    /// Lattice triangles per second over Loop's.
    lattice_over_loop: Option<f64>,
    /// Positions and normals from the height map, for the lattice's mesh.
    displace_ms: f64,
}

/// Levels measured: from a few hundred thousand to a few million triangles on the demo.
const LEVELS: [u32; 3] = [4, 5, 6];

pub(super) fn run(runs: usize, copy: Option<Bandwidth>) -> Result<Vec<TerrainRow>> {
    let demo = crate::cli::demo::DemoScene::write()?;
    let scene = crate::scene::load_scene(&demo.scene_path())?;
    let terrain = (scene.objects.iter())
        .find_map(|o| match &o.geometry {
            Geometry::Terrain(t) => Some(t.clone()),
            _ => None,
        })
        .context("the demo scene has no terrain")?;
    let [nx, nz] = terrain.leaves;
    let whole = Partition {
        leaves: terrain.leaves,
        regions: vec![LeafRect {
            x0: 0,
            z0: 0,
            x1: nx,
            z1: nz,
        }],
    };
    let mut one_region = terrain.clone();
    // One region of as many base cells as the leaf grid has, so both partitions bake the same
    // triangle count at the same level.
    one_region.cells_per_region = [0, 1].map(|a| terrain.cells_per_region[a] * terrain.leaves[a]);
    let cases = [
        ("one region", &one_region, whole),
        ("leaf grid", &terrain, terrain.leaf_grid()),
    ];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .context("cannot build a thread pool")?;
    let with_loop = Scheme::Loop.is_built();
    if !with_loop {
        eprintln!("bench terrain: loop skipped (not built in; see docs/src/benchmarks.md)");
    }
    let builds = 3 + usize::from(with_loop);
    let bar = progress(cases.len() * LEVELS.len() * builds * (runs + 1))?;
    let time = |f: &mut (dyn FnMut() -> Result<usize> + Send)| -> Result<(f64, usize)> {
        let mut times = Vec::new();
        let mut size = 0;
        for run in 0..=runs {
            let start = Instant::now();
            size = pool.install(&mut *f)?;
            if run > 0 {
                times.push(start.elapsed().as_secs_f64() * 1e3);
            }
            bar.inc(1);
        }
        Ok((median(times), size))
    };
    let mut rows = Vec::new();
    for (name, terrain, partition) in &cases {
        let regions = partition.regions.len();
        for level in LEVELS {
            bar.set_message(format!("{name}, level {level}"));
            let flat = |t: &Terrain, scheme, level, refinement| {
                build_flat(t, partition, &vec![level; regions], scheme, refinement)
            };
            let (lattice_ms, output) = time(&mut || {
                Ok(flat(terrain, Scheme::Sqrt3, level, Refinement::Lattice)?
                    .triangles
                    .len())
            })?;
            let (steps_ms, _) = time(&mut || {
                Ok(flat(terrain, Scheme::Sqrt3, level, Refinement::Steps)?
                    .triangles
                    .len())
            })?;
            // Displacement consumes its flat mesh: each run's is made outside the timing.
            let (mut displace_times, mut bytes) = (Vec::new(), 0);
            for run in 0..=runs {
                let mesh = flat(terrain, Scheme::Sqrt3, level, Refinement::Lattice)?;
                bytes = 8 * mesh.uvs.len() + 16 * mesh.triangles.len();
                let start = Instant::now();
                std::hint::black_box(pool.install(|| displace(terrain, mesh)));
                if run > 0 {
                    displace_times.push(start.elapsed().as_secs_f64() * 1e3);
                }
                bar.inc(1);
            }
            let displace_ms = median(displace_times);
            let lattice_rate = output as f64 / (lattice_ms / 1e3);
            let mut row = TerrainRow {
                partition: name,
                regions,
                level,
                output_triangles: output,
                lattice_ms,
                triangles_per_second: lattice_rate,
                of_copy_bandwidth: copy.map(|c| c.fraction(bytes as f64 / (lattice_ms / 1e3))),
                steps_ms,
                lattice_speedup: steps_ms / lattice_ms,
                loop_level: None,
                loop_triangles: None,
                lattice_over_loop: None,
                displace_ms,
            };
            if with_loop {
                // Loop quadruples, sqrt(3) triples: the Loop level with the nearest output.
                let loop_level = (f64::from(level) * 3f64.ln() / 4f64.ln()).round() as u32;
                let (loop_ms, loop_output) = time(&mut || {
                    Ok(flat(terrain, Scheme::Loop, loop_level, Refinement::Steps)?
                        .triangles
                        .len())
                })?;
                row.loop_level = Some(loop_level);
                row.loop_triangles = Some(loop_output);
                row.lattice_over_loop = Some(lattice_rate / (loop_output as f64 / (loop_ms / 1e3)));
            }
            rows.push(row);
        }
    }
    bar.finish_and_clear();
    print(&rows);
    Ok(rows)
}

fn print(rows: &[TerrainRow]) {
    println!(
        "{:<11} {:>7} {:>5} {:>10} {:>10} {:>12} {:>8} {:>9} {:>8} {:>11} {:>11}",
        "terrain",
        "regions",
        "level",
        "out tris",
        "lattice ms",
        "out tris/s",
        "of copy",
        "steps ms",
        "speedup",
        "over loop",
        "displace ms"
    );
    for r in rows {
        println!(
            "{:<11} {:>7} {:>5} {:>10} {:>10.1} {:>12.3e} {:>8} {:>9.1} {:>7.1}x {:>11} {:>11.1}",
            r.partition,
            r.regions,
            r.level,
            r.output_triangles,
            r.lattice_ms,
            r.triangles_per_second,
            percent(r.of_copy_bandwidth),
            r.steps_ms,
            r.lattice_speedup,
            r.lattice_over_loop.map_or("-".to_string(), |x| format!(
                "{x:.1}x (L{})",
                r.loop_level.unwrap_or(0)
            )),
            r.displace_ms
        );
    }
}
