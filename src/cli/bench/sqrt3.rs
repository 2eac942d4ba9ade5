//! Native sqrt(3) throughput: output triangles per second on one core and on all cores.
//!
//! Base meshes: a 200 x 200 grid (80,000 triangles, open, flat domain as for terrain) and the
//! bunny (closed, smoothed), 1..4 steps each.

use super::bandwidth::{percent, Bandwidth};
use super::{median, progress};
use crate::mesh::TriMesh;
use crate::subdiv::{regular_grid, sqrt3, Smoothing};
use anyhow::{Context, Result};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub(super) struct Sqrt3Row {
    mesh: String,
    steps: u32,
    threads: usize,
    input_triangles: usize,
    output_triangles: usize,
    median_ms: f64,
    triangles_per_second: f64,
    /// This row's speed over the one-thread row of the same case.
    speedup: f64,
    /// Output bytes (f64 positions, u32 triangles) per second over the one-thread copy speed.
    of_copy_bandwidth: Option<f64>,
}

pub(super) fn run(runs: usize, copy: Option<Bandwidth>) -> Result<Vec<Sqrt3Row>> {
    let bunny = TriMesh::load_obj(&crate::cli::demo::DemoScene::write()?.bunny_path())?;
    let bunny = (
        bunny
            .positions
            .iter()
            .map(|p| p.as_dvec3())
            .collect::<Vec<_>>(),
        bunny.triangles,
    );
    let cases = [
        (
            "grid 200x200",
            regular_grid(200, |_, _| 0.0),
            Smoothing::Flat,
        ),
        ("bunny", bunny, Smoothing::Smooth),
    ];
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let thread_counts: Vec<usize> = if all > 1 { vec![1, all] } else { vec![1] };
    let total = cases.len() * 4 * thread_counts.len() * (runs + 1);
    let bar = progress(total)?;
    let mut rows = Vec::new();
    for (name, (positions, triangles), smoothing) in &cases {
        for steps in 1..=4u32 {
            let mut one_thread_ms = f64::NAN;
            for &threads in &thread_counts {
                bar.set_message(format!("{name}, {steps} steps, {threads} thread(s)"));
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .context("cannot build a thread pool")?;
                let mut times = Vec::new();
                let (mut output, mut output_bytes) = (0, 0);
                for run in 0..=runs {
                    let start = Instant::now();
                    let (p, t) = pool.install(|| sqrt3(positions, triangles, steps, *smoothing))?;
                    let ms = start.elapsed().as_secs_f64() * 1e3;
                    output = t.len();
                    output_bytes = std::mem::size_of_val(&p[..]) + std::mem::size_of_val(&t[..]);
                    if run > 0 {
                        times.push(ms);
                    }
                    bar.inc(1);
                }
                let median_ms = median(times);
                if threads == 1 {
                    one_thread_ms = median_ms;
                }
                rows.push(Sqrt3Row {
                    mesh: name.to_string(),
                    steps,
                    threads,
                    input_triangles: triangles.len(),
                    output_triangles: output,
                    median_ms,
                    triangles_per_second: output as f64 / (median_ms / 1e3),
                    speedup: one_thread_ms / median_ms,
                    of_copy_bandwidth: copy
                        .map(|c| c.fraction(output_bytes as f64 / (median_ms / 1e3))),
                });
            }
        }
    }
    bar.finish_and_clear();
    println!(
        "{:<14} {:>5} {:>7} {:>10} {:>10} {:>10} {:>12} {:>8} {:>9}",
        "sqrt(3) mesh",
        "steps",
        "threads",
        "in tris",
        "out tris",
        "median ms",
        "out tris/s",
        "speedup",
        "of copy"
    );
    for r in &rows {
        println!(
            "{:<14} {:>5} {:>7} {:>10} {:>10} {:>10.1} {:>12.3e} {:>7.2}x {:>8}",
            r.mesh,
            r.steps,
            r.threads,
            r.input_triangles,
            r.output_triangles,
            r.median_ms,
            r.triangles_per_second,
            r.speedup,
            percent(r.of_copy_bandwidth)
        );
    }
    Ok(rows)
}
